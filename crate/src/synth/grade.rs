//! Automatic quality checks of a sample, summarised as a grade 1 (best) to 3, in the spirit
//! of the paper's Section 3 levels (which grade structure lines and edge flow by hand):
//! whether the mesh is as closed as the shape, and how well the labelled edges match the
//! exact curves (coverage of the curves, and precision of the labels).

use glam::Vec3;

use super::labels::{curve_distance, vertex_spacing};
use super::shape::Shape;
use super::SynthOptions;
use crate::mesh::{EdgeKind, Topology, TriMesh};

/// How far (relative to the local spacing) a labelled edge may be from its curve.
const TOLERANCE: f32 = 0.6;

/// The measurements behind a grade.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Checks {
    /// Fraction of the curves' length within 0.6 of the local spacing (longest edge at either end)
    /// of a labelled edge, boundary edges included.
    pub coverage: f32,
    /// Fraction of labelled interior edges whose midpoint is within 0.6 of the local spacing of a
    /// curve.
    pub precision: f32,
    /// Closed manifold where the shape is closed (no boundary, no non-manifold edges).
    pub closed_as_expected: bool,
    /// The face count lies within the options' range.
    pub size_ok: bool,
}

impl Checks {
    /// Grade 1: as closed as the shape, sized right, coverage and precision >= 0.95;
    /// grade 2: as closed as the shape and both >= 0.8; grade 3 otherwise.
    pub fn grade(&self) -> u8 {
        let mesh_ok = self.closed_as_expected;
        if mesh_ok && self.size_ok && self.coverage >= 0.95 && self.precision >= 0.95 {
            1
        } else if mesh_ok && self.coverage >= 0.8 && self.precision >= 0.8 {
            2
        } else {
            3
        }
    }
}

/// The checks of a sample's mesh and labels against its exact curves.
pub(crate) fn checks(
    mesh: &TriMesh,
    topo: &Topology,
    labels: &[bool],
    curves: &[Vec<Vec3>],
    shape: &Shape,
    options: &SynthOptions,
) -> Checks {
    let spacing = vertex_spacing(mesh, topo);
    // Labelled edges with their tolerance: the local spacing (longest edge at either end).
    let labelled: Vec<([Vec3; 2], f32, bool)> = topo
        .edges
        .iter()
        .zip(labels)
        .enumerate()
        .filter(|(_, (_, l))| **l)
        .map(|(e, (&[a, b], _))| {
            (
                [mesh.positions[a as usize], mesh.positions[b as usize]],
                spacing[a as usize].max(spacing[b as usize]),
                topo.edge_kind(e) == EdgeKind::Boundary,
            )
        })
        .collect();
    // Curves are checked at points half a median spacing apart.
    let mut sorted = spacing.clone();
    sorted.sort_by(f32::total_cmp);
    let step = 0.5 * sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
    let (mut covered, mut total) = (0.0f32, 0.0f32);
    for c in curves {
        for w in c.windows(2) {
            let l = w[0].distance(w[1]);
            let steps = ((l / step.max(1e-12)).ceil() as usize).clamp(1, 256);
            for s in 0..steps {
                let q = w[0].lerp(w[1], (s as f32 + 0.5) / steps as f32);
                total += l / steps as f32;
                if labelled
                    .iter()
                    .any(|(s, tol, _)| curve_distance(q, &s[..]).0 <= TOLERANCE * tol)
                {
                    covered += l / steps as f32;
                }
            }
        }
    }
    let interior: Vec<&([Vec3; 2], f32, bool)> = labelled.iter().filter(|l| !l.2).collect();
    let precise = interior
        .iter()
        .filter(|(s, tol, _)| {
            let m = (s[0] + s[1]) * 0.5;
            curves
                .iter()
                .any(|c| curve_distance(m, c).0 <= TOLERANCE * tol)
        })
        .count();
    let (boundary, non_manifold) = topo.edge_kind_counts();
    let faces = mesh.triangle_count();
    Checks {
        coverage: if total > 0.0 { covered / total } else { 1.0 },
        precision: if interior.is_empty() {
            1.0
        } else {
            precise as f32 / interior.len() as f32
        },
        closed_as_expected: non_manifold == 0 && (shape.open || boundary == 0),
        size_ok: faces * 2 >= options.min_faces && faces <= options.max_faces * 3 / 2,
    }
}
