//! Cross-fields (TopGen Section 4.3 and the `field::solve` stage of DESIGN.md): per-face
//! frames and Levi-Civita transport, the 4-RoSy angle and polyvector representations, the
//! smooth-field solver after Knöppel et al. 2013, singularity indices, the distance to the
//! salient edges for the loss weight of eq. 11, and principal-curvature targets.

mod complex;
mod curvature;
mod distance;
mod frame;
mod polyvector;
mod singularity;
mod solve;

pub use complex::Complex;
pub use curvature::{curvature_targets, CurvatureTarget};
pub use distance::{distance_to_lines, loss_weights, RHO_FEATURE};
pub use frame::{frames, transports, Frame, Transport};
pub use polyvector::{angle_rosy, rosy_angle, rosy_distance, Polyvector};
pub use singularity::{singularities, vertex_indices, Singularity};
pub use solve::{constrained_edges, solve_field, CrossField, FieldOptions, FieldTarget};

#[cfg(test)]
mod tests;
