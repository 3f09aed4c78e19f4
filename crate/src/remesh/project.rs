//! Projection onto the input and tangential relaxation (Instant Meshes, Jakob et al. 2015,
//! Section 5.3, final smoothing; TopGen Section 4.3): free vertices move to the nearest point
//! of the input surface, line vertices to the nearest point of the structure lines, corners
//! stay on their input corner; relaxation is damped umbrella smoothing followed by that
//! projection, which makes it tangential.

use glam::{DVec3, Vec3};

use super::extract::Kind;
use super::par;
use crate::mesh::{PolyMesh, TriMesh};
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

/// Rounds of [`project_unless_flipped`] that move vertices back.
const GUARD_ROUNDS: usize = 4;

/// `mesh` with its vertices moved onto their targets ([`project_all`], `kinds` per vertex)
/// except the corners of the faces that the move flips (`flipped` marks a mesh's flipped
/// faces): those go back to where they were in `mesh`, round after round (a vertex moved
/// back can flip a neighbouring face) up to [`GUARD_ROUNDS`] times, or until a round moves
/// none back. Faces flipped in `mesh` itself stay flipped.
pub fn project_unless_flipped(
    mesh: &PolyMesh,
    kinds: &[Kind],
    t: &Targets,
    flipped: impl Fn(&PolyMesh) -> Vec<bool>,
) -> PolyMesh {
    let mut out = mesh.clone();
    project_all(&mut out.positions, kinds, t);
    for _ in 0..GUARD_ROUNDS {
        let marked = flipped(&out);
        let mut back = vec![false; out.positions.len()];
        for (f, m) in out.faces().zip(&marked) {
            if *m {
                for &v in f {
                    back[v as usize] = out.positions[v as usize] != mesh.positions[v as usize];
                }
            }
        }
        if !back.contains(&true) {
            break;
        }
        for (v, b) in back.iter().enumerate() {
            if *b {
                out.positions[v] = mesh.positions[v];
            }
        }
    }
    out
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    #[test]
    fn projection_leaves_the_corners_of_faces_it_flips_where_they_were() {
        let cube = shapes::cube(2);
        let normals = cube.vertex_normals();
        let surface = Closest::new(&cube);
        let targets = Targets {
            mesh: &cube,
            normals: &normals,
            surface: &surface,
            lines: None,
        };
        // The cube's quads blown up by a tenth: every vertex off the surface.
        let mut quads = shapes::cube_quads(2).unwrap();
        for p in &mut quads.positions {
            *p *= 1.1;
        }
        let kinds = vec![Kind::Free; quads.vertex_count()];
        let on_cube = |p: Vec3| (p.abs().max_element() - 1.0).abs() < 1e-5;
        // Nothing flips: every vertex goes onto the cube.
        let all = project_unless_flipped(&quads, &kinds, &targets, |q| vec![false; q.face_count()]);
        assert!(all.positions.iter().all(|p| on_cube(*p)));
        // The first face counts as flipped wherever it is: its corners go back, once (the
        // second round finds nothing left to move back), and the other vertices stay on the
        // cube.
        let rounds = std::cell::Cell::new(0);
        let first = quads.face(0).to_vec();
        let out = project_unless_flipped(&quads, &kinds, &targets, |q| {
            rounds.set(rounds.get() + 1);
            (0..q.face_count()).map(|f| f == 0).collect()
        });
        assert_eq!(rounds.get(), 2);
        for (v, p) in out.positions.iter().enumerate() {
            if first.contains(&(v as u32)) {
                assert_eq!(*p, quads.positions[v]);
            } else {
                assert!(on_cube(*p), "vertex {v} at {p}");
            }
        }
    }
}
