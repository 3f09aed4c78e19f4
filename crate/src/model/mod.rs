//! The TopGen network (paper Section 4.1 Geometry-Aware Encoder, Section 4.2 Dual-Query
//! Decoder, sizes of Section 5.1), the only module that knows burn (DESIGN.md).
//!
//! - [`ModelConfig`]: `paper()` and `small()` (the default) shapes of one code path.
//! - [`Model`]: a network on a [`ModelDevice`]; seeded random weights or a weight file
//!   ([`weights`]: header + config + burn record, loaded from bytes).
//! - [`predict`] / [`predict_async`]: plain data in ([`Ses`](crate::sample::Ses), anchors,
//!   [`Queries`](crate::query::Queries)), plain data out ([`Prediction`]), decoded in chunks.
//!   Inference projects Z once per mesh ([`Latent`]) and every distinct element of a chunk's
//!   neighbourhoods once ([`QueryTokens`]); training's plain per-slot form
//!   ([`QueryTokens::plain`]) runs the same layers. On the CPU backend the decoder runs on
//!   host slices (`cpu::HostDecoder`, the same function, a block of queries through every
//!   layer at a time).
//!
//! The CPU backend is burn's pure-Rust `flex`: it builds for wasm32 as well as natively,
//! is the backend burn 0.22 maintains (ndarray is deprecated there) and measured a little
//! faster than ndarray in wasm (TOOLCHAIN.md). The `wgpu` feature adds burn-wgpu (WebGPU
//! in the browser, Vulkan natively); the same network runs on either, the backend being
//! carried by the device.

mod backend;
pub mod compact;
mod config;
mod cpu;
mod layers;
mod net;
mod predict;
pub mod weights;

pub use backend::{Backend, BackendKind, ModelDevice};
pub use config::ModelConfig;
pub use layers::{Attention, Block, DualCrossAttention, KeysValues, Mlp, PointEmbed};
pub use net::{Decoder, Encoder, Head, Latent, Network, QueryTokens};
pub use predict::{
    points, predict, predict_async, predict_part_async, Model, Prediction, QueryPart, DEFAULT_CHUNK,
};

#[cfg(test)]
mod tests;
