//! Singularities of a cross-field (Knöppel et al. 2013, Section 5.2; Ray et al. 2008):
//! the index of an interior vertex is the field's rotation relative to Levi-Civita transport
//! around the vertex plus the angle defect, over 2π. With Δ_fg = θ_g − θ_f − ρ_fg reduced
//! to the 4-RoSy principal range [−π/4, π/4) (ρ the frame transport across the shared
//! edge), the loop around v in counter-clockwise order gives
//! index(v) = (Σ Δ + K_v) / 2π, K_v = 2π − Σ corner angles, a multiple of 1/4.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, TAU};

use super::{transports, CrossField};
use crate::mesh::{Topology, TriMesh};

/// A vertex where the cross-field is singular, with its index in quarter turns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Singularity {
    /// The vertex.
    pub vertex: u32,
    /// The index times 4 (+1 = index +1/4, a valence-3 corner; −1 = valence 5).
    pub quarters: i32,
}

impl Singularity {
    /// The index as a fraction (quarters / 4).
    pub fn index(&self) -> f32 {
        self.quarters as f32 / 4.0
    }
}

/// The index of every vertex in quarter turns. `None` for vertices without a closed loop
/// of consistently oriented manifold faces around them: boundary vertices, vertices on
/// non-manifold edges or orientation flips, vertices whose faces form several fans
/// (bowties) and isolated vertices. These are skipped rather than guessed.
pub fn vertex_indices(mesh: &TriMesh, topo: &Topology, field: &CrossField) -> Vec<Option<i32>> {
    let trans = transports(mesh, topo, &field.frames);
    (0..mesh.vertex_count())
        .map(|v| vertex_index(mesh, topo, field, &trans, v))
        .collect()
}

/// The vertices with a non-zero index, in vertex order (see [`vertex_indices`]).
pub fn singularities(mesh: &TriMesh, topo: &Topology, field: &CrossField) -> Vec<Singularity> {
    vertex_indices(mesh, topo, field)
        .into_iter()
        .enumerate()
        .filter_map(|(v, q)| match q {
            Some(q) if q != 0 => Some(Singularity {
                vertex: v as u32,
                quarters: q,
            }),
            _ => None,
        })
        .collect()
}

/// The index of vertex `v` in quarter turns, walking its faces counter-clockwise.
fn vertex_index(
    mesh: &TriMesh,
    topo: &Topology,
    field: &CrossField,
    trans: &[Option<super::Transport>],
    v: usize,
) -> Option<i32> {
    let faces = topo.vertex_faces(v);
    let start = *faces.first()? as usize;
    let mut f = start;
    let mut rotation = 0.0f64;
    let mut angle_sum = 0.0f64;
    let mut steps = 0;
    while steps < faces.len() {
        steps += 1;
        let t = mesh.triangles[f];
        let i = t.iter().position(|&x| x as usize == v)?;
        let [p, a, b] =
            [t[i], t[(i + 1) % 3], t[(i + 2) % 3]].map(|x| mesh.positions[x as usize].as_dvec3());
        let (da, db) = (a - p, b - p);
        angle_sum += da.cross(db).length().atan2(da.dot(db));
        // The counter-clockwise next face shares the edge from corner i + 2 back to v.
        let e = topo.face_edges[f][(i + 2) % 3] as usize;
        let tr = trans[e]?;
        let (g, rho) = if tr.f as usize == f {
            (tr.g as usize, tr.angle)
        } else {
            (tr.f as usize, -tr.angle)
        };
        let jump = field.angles[g] as f64 - field.angles[f] as f64 - rho;
        rotation += (jump + FRAC_PI_4).rem_euclid(FRAC_PI_2) - FRAC_PI_4;
        f = g;
        if f == start {
            break;
        }
    }
    if f != start || steps != faces.len() {
        return None;
    }
    let total = rotation + TAU - angle_sum;
    Some((total / FRAC_PI_2).round() as i32)
}
