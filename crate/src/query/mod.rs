//! The decoder's queries (TopGen Section 4.2): one edge query per mesh edge at its midpoint
//! and one face query per face at its barycenter, each with its topology-aware
//! neighbourhood (N_e, N_f) and a local shape descriptor, as fixed-size padded, masked flat arrays ready to become
//! tensors, and the balanced subsampling of edge queries used for training.

mod neighbourhood;
pub mod shape;
mod training;

pub use neighbourhood::{
    build, build_edges, Queries, QueryBuilder, QueryConfig, QuerySet, FEATURES,
};
pub use shape::{CANDIDATES, SHAPE_FEATURES};
pub use training::{training_edges, TrainingSample};
