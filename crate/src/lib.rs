//! TopGen-rs: quad remeshing guided by structure lines and cross-fields, after the TopGen
//! paper (Sections 4-5). A triangle mesh goes in, a clean quad mesh comes out; the data
//! flow and the module layout are those of `DESIGN.md`. This crate is the library, the
//! `topgen` CLI (`src/bin/`) and, compiled to wasm32, the browser/node package (`wasm.rs`).

pub mod clock;
pub mod error;
pub mod field;
pub mod io;
pub mod lines;
pub mod mesh;
pub mod metrics;
#[cfg(feature = "model")]
pub mod model;
pub mod pipeline;
pub mod proxy;
pub mod query;
pub mod ready;
pub mod remesh;
pub mod rng;
pub mod sample;
pub mod synth;
#[cfg(all(feature = "train", not(target_arch = "wasm32")))]
pub mod train;

#[cfg(target_arch = "wasm32")]
pub mod wasm;

pub use error::{Error, Result};
pub use mesh::{PolyMesh, Topology, TriMesh};
pub use pipeline::{Options, Output};
