//! Training of the TopGen network (paper Sections 4.2 and 5.1), native only, behind the
//! `train` feature: labelled meshes made ready for the network ([`Example`]), the paper's
//! losses, AdamW with warm-up and cosine decay on burn's autodiff over the CPU backend
//! ([`Trainer`]), resumable checkpoints, the scores `topgen eval-model` reports
//! ([`eval`]), and the fit of the line refiner ([`line_fit`]).

mod config;
pub mod eval;
mod example;
pub mod line_fit;
mod loss;
mod trainer;

pub use config::TrainConfig;
pub use example::{Draw, Example};
pub use loss::Losses;
pub use trainer::{Checkpoint, StepReport, TrainState, Trainer};

#[cfg(test)]
mod tests;
