//! The TopGen network (paper Section 4.1 Geometry-Aware Encoder, Section 4.2 Dual-Query
//! Decoder, sizes of Section 5.1), the only module that knows burn (DESIGN.md).
//!
//! - [`ModelConfig`]: `paper()` and `small()` (the default) shapes of one code path.
//! - [`Model`]: a network on a [`ModelDevice`]; seeded random weights or a weight file
//!   ([`weights`]: header + config + burn record, loaded from bytes).
//! - [`predict`] / [`predict_async`]: plain data in ([`Ses`](crate::sample::Ses), anchors,
//!   [`Queries`](crate::query::Queries)), plain data out ([`Prediction`]), decoded in chunks.
//!
//! Input convention: the network reads the mesh in the unit-diagonal frame of
//! [`TriMesh::normalized`](crate::mesh::TriMesh::normalized) (centred, bounding-box diagonal 1),
//! the scale its Fourier features assume; inference (`pipeline`) and training (`train`) both
//! sample and query that frame.
//!
//! The CPU backend is burn's pure-Rust `flex`: it builds for wasm32 as well as natively,
//! is the backend burn 0.22 maintains (ndarray is deprecated there) and measured a little
//! faster than ndarray in wasm (TOOLCHAIN.md). The `wgpu` feature adds burn-wgpu (WebGPU
//! in the browser, Vulkan natively); the same network runs on either, the backend being
//! carried by the device.

mod backend;
mod config;
mod layers;
mod net;
mod predict;
pub mod weights;

pub use backend::{Backend, BackendKind, ModelDevice};
pub use config::ModelConfig;
pub use layers::{Attention, Block, DualCrossAttention, Mlp, PointEmbed};
pub use net::{Decoder, Encoder, Head, Network};
pub(crate) use predict::{chunk_tensors, points};
pub use predict::{predict, predict_async, Model, Prediction, DEFAULT_CHUNK};

#[cfg(test)]
mod tests;
