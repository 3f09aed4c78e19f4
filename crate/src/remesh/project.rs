//! Projection onto the input and tangential relaxation (Instant Meshes, Jakob et al. 2015,
//! Section 5.3, final smoothing; TopGen Section 4.3): free vertices move to the nearest point
//! of the input surface, line vertices to the nearest point of the structure lines, corners
//! stay on their input corner; relaxation is damped umbrella smoothing followed by that
//! projection, which makes it tangential.

use glam::{DVec3, Vec3};

use super::extract::Kind;
use super::par;
use crate::mesh::TriMesh;
use crate::metrics::{polygon_area_vector, quad_scaled_jacobian, surface_normal, Closest};

/// The surfaces vertices are projected onto.
pub struct Targets<'a> {
    /// The input mesh (for its normals).
    pub mesh: &'a TriMesh,
    /// Its vertex normals.
    pub normals: &'a [Vec3],
    /// The input surface.
    pub surface: &'a Closest,
    /// The structure lines (as degenerate triangles), if any.
    pub lines: Option<&'a Closest>,
}

fn project(p: Vec3, kind: Kind, t: &Targets) -> Vec3 {
    match kind {
        Kind::Corner => p,
        Kind::Line => t
            .lines
            .and_then(|l| l.query(p))
            .or_else(|| t.surface.query(p))
            .map_or(p, |h| h.point),
        Kind::Free => t.surface.query(p).map_or(p, |h| h.point),
    }
}

/// Moves every vertex onto its target (surface, line or corner), in parallel.
pub fn project_all(positions: &mut [Vec3], kinds: &[Kind], t: &Targets) {
    let projected = par::map(positions.len(), |v| project(positions[v], kinds[v], t));
    positions.copy_from_slice(&projected);
}

/// Projects all vertices, then runs `iterations` rounds of relaxation and projection over
/// the quad edges, then unfolds flipped quads.
pub fn relax(
    positions: &mut [Vec3],
    kinds: &[Kind],
    faces: &[[u32; 4]],
    t: &Targets,
    iterations: usize,
) {
    let n = positions.len();
    let mut nbrs: Vec<Vec<u32>> = vec![Vec::new(); n];
    for f in faces {
        for i in 0..4 {
            let (a, b) = (f[i], f[(i + 1) % 4]);
            nbrs[a as usize].push(b);
            nbrs[b as usize].push(a);
        }
    }
    for l in &mut nbrs {
        l.sort_unstable();
        l.dedup();
    }
    project_all(positions, kinds, t);
    for _ in 0..iterations {
        let next = par::map(n, |v| {
            let l = &nbrs[v];
            if kinds[v] == Kind::Corner || l.is_empty() {
                return positions[v];
            }
            let avg = l
                .iter()
                .map(|&u| positions[u as usize].as_dvec3())
                .sum::<DVec3>()
                / l.len() as f64;
            let p = (positions[v].as_dvec3() * 0.5 + avg * 0.5).as_vec3();
            project(p, kinds[v], t)
        });
        positions.copy_from_slice(&next);
    }
    untangle(positions, kinds, faces, &nbrs, t);
}

/// Quads whose normal points against the input surface or that have an inverted corner
/// (projection onto a rough or sharply curved surface can fold them): their vertices are moved to the average of their neighbours, without
/// projection, for at most ten rounds.
fn untangle(
    positions: &mut [Vec3],
    kinds: &[Kind],
    faces: &[[u32; 4]],
    nbrs: &[Vec<u32>],
    t: &Targets,
) {
    for _ in 0..10 {
        let mut moved = vec![false; positions.len()];
        let mut any = false;
        let flips = par::map(faces.len(), |k| {
            let f = &faces[k];
            let p = f.map(|v| positions[v as usize]);
            let c = (p[0] + p[1] + p[2] + p[3]) * 0.25;
            t.surface.query(c).is_some_and(|h| {
                let n = surface_normal(t.mesh, t.normals, &h);
                polygon_area_vector(positions, f).dot(n.as_dvec3()) < 0.0
                    || quad_scaled_jacobian(p, t.mesh.face_normal(h.face as usize)) < 0.0
            })
        });
        for (f, flipped) in faces.iter().zip(flips) {
            if flipped {
                any = true;
                for &v in f {
                    moved[v as usize] = kinds[v as usize] != Kind::Corner;
                }
            }
        }
        if !any {
            break;
        }
        for v in 0..positions.len() {
            if moved[v] && !nbrs[v].is_empty() {
                let avg = nbrs[v]
                    .iter()
                    .map(|&u| positions[u as usize].as_dvec3())
                    .sum::<DVec3>()
                    / nbrs[v].len() as f64;
                positions[v] = avg.as_vec3();
            }
        }
    }
}
