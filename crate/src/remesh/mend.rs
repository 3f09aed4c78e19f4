//! Mending a few flipped quads of a field layout (issue 4's contract: no flipped faces):
//! where a lattice folds over a thin rim (the Stanford bunny's ears at 2,000 quads), each
//! flipped quad is collapsed along its shorter diagonal, which keeps the mesh pure-quad and
//! its Euler characteristic (one face, one vertex and two edges fewer), and the doublets this
//! leaves (two quads sharing two edges at a vertex of valence two) are merged into one quad.
//! The merged vertex goes to the input surface nearest to the diagonal's midpoint. The
//! remesher keeps the result only where it then keeps the whole contract.

use std::collections::HashSet;

use glam::Vec3;

use crate::mesh::PolyMesh;
use crate::metrics::Closest;

/// Rounds of collapses: a collapse can leave a neighbouring quad flipped (the Stanford
/// bunny at 2,000 quads: 2 flipped quads, then 3, 1, 1 and none after the fourth round;
/// pymeshlab's cow at 5,000 with adaptive density: 23, 22, 16, 13, 11, 7, 5, 6, 5, 3, 2, 1
/// and none after the twelfth).
const ROUNDS: usize = 24;

/// `mesh` (all quads) with the quads that `marked` marks collapsed along a diagonal, then
/// its doublets merged; `surface` answers nearest points on the input. After each round
/// `flipped` marks the result's flipped quads for the next, up to [`ROUNDS`] rounds. `None`
/// where a marked quad cannot be collapsed without making an edge or vertex non-manifold
/// (both diagonals' ends joined by an edge, or sharing a neighbour besides the quad's other
/// two corners), where the mesh falls apart, or where quads are still flipped after the
/// last round.
pub fn collapse_flipped(
    mesh: &PolyMesh,
    marked: Vec<bool>,
    surface: &Closest,
    flipped: impl Fn(&PolyMesh) -> Vec<bool>,
) -> Option<PolyMesh> {
    let mut mesh = mesh.clone();
    let mut marked = marked;
    for _ in 0..ROUNDS {
        if !marked.contains(&true) {
            return Some(mesh);
        }
        mesh = collapse_round(&mesh, &marked, surface)?;
        marked = flipped(&mesh);
    }
    (!marked.contains(&true)).then_some(mesh)
}

/// One round of [`collapse_flipped`]: every marked quad none of whose corners an earlier
/// collapse of the round moved.
fn collapse_round(mesh: &PolyMesh, marked: &[bool], surface: &Closest) -> Option<PolyMesh> {
    let mut positions = mesh.positions.clone();
    // Every face a quad, each `None` once collapsed.
    let mut faces: Vec<Option<[u32; 4]>> = mesh
        .faces()
        .map(|f| <[u32; 4]>::try_from(f).ok().map(Some))
        .collect::<Option<_>>()?;
    let mut neighbours = vec![HashSet::new(); positions.len()];
    for f in faces.iter().flatten() {
        for k in 0..4 {
            let (a, b) = (f[k], f[(k + 1) % 4]);
            neighbours[a as usize].insert(b);
            neighbours[b as usize].insert(a);
        }
    }
    // Each vertex's replacement after the round's collapses (itself where none).
    let mut into: Vec<u32> = (0..positions.len() as u32).collect();
    let mut touched = vec![false; positions.len()];
    for (k, marked) in marked.iter().enumerate() {
        let Some(f) = faces[k].filter(|_| *marked) else {
            continue;
        };
        if f.iter().any(|&v| touched[v as usize]) {
            continue;
        }
        let length = |a: u32, b: u32| positions[a as usize].distance(positions[b as usize]);
        let diagonals = if length(f[0], f[2]) <= length(f[1], f[3]) {
            [(0, 2), (1, 3)]
        } else {
            [(1, 3), (0, 2)]
        };
        // Neighbours as the round's earlier collapses left them.
        let around = |v: u32| -> HashSet<u32> {
            neighbours[v as usize]
                .iter()
                .map(|&u| into[u as usize])
                .collect()
        };
        let (keep, gone) = diagonals.into_iter().find_map(|(i, j)| {
            let (a, c) = (f[i], f[j]);
            let others: HashSet<u32> = [f[(i + 1) % 4], f[(i + 3) % 4]].into();
            let (na, nc) = (around(a), around(c));
            let shared: HashSet<u32> = na.intersection(&nc).copied().collect();
            (!na.contains(&c) && shared == others).then_some((a, c))
        })?;
        let middle = (positions[keep as usize] + positions[gone as usize]) * 0.5;
        positions[keep as usize] = surface.query(middle).map_or(middle, |h| h.point);
        into[gone as usize] = keep;
        faces[k] = None;
        for &v in &f {
            touched[v as usize] = true;
        }
    }
    let faces: Vec<[u32; 4]> = faces
        .into_iter()
        .flatten()
        .map(|f| f.map(|v| into[v as usize]))
        .collect();
    let faces = merge_doublets(faces)?;
    compact(&positions, &faces)
}

/// `faces` with every doublet merged: a vertex in exactly two quads that share both its
/// edges, `[v, p1, p2, p3]` and `[v, p3, q2, p1]`, becomes the one quad `[p1, p2, p3, q2]`,
/// until none is left. `None` where the two quads have the same four corners.
fn merge_doublets(faces: Vec<[u32; 4]>) -> Option<Vec<[u32; 4]>> {
    let mut faces: Vec<Option<[u32; 4]>> = faces.into_iter().map(Some).collect();
    loop {
        let count = faces
            .iter()
            .flatten()
            .flatten()
            .max()
            .map_or(0, |m| *m as usize + 1);
        let mut around: Vec<Vec<usize>> = vec![Vec::new(); count];
        for (k, f) in faces.iter().enumerate() {
            for &v in f.iter().flatten() {
                around[v as usize].push(k);
            }
        }
        let mut merged = false;
        for (v, fs) in around.iter().enumerate() {
            let &[x, y] = &fs[..] else {
                continue;
            };
            let (Some(first), Some(second)) = (faces[x], faces[y]) else {
                continue;
            };
            let from = |f: [u32; 4]| {
                let at = f.iter().position(|&u| u as usize == v)?;
                Some([0, 1, 2, 3].map(|i| f[(at + i) % 4]))
            };
            let (Some(p), Some(q)) = (from(first), from(second)) else {
                continue;
            };
            if p[1] != q[3] || p[3] != q[1] {
                continue;
            }
            if p[2] == q[2] {
                return None;
            }
            faces[x] = Some([p[1], p[2], p[3], q[2]]);
            faces[y] = None;
            merged = true;
            break;
        }
        if !merged {
            return Some(faces.into_iter().flatten().collect());
        }
    }
}

/// The quads with the vertices that no face uses any more left out (the others keep their
/// order); `None` without faces.
fn compact(positions: &[Vec3], faces: &[[u32; 4]]) -> Option<PolyMesh> {
    if faces.is_empty() {
        return None;
    }
    let mut index = vec![u32::MAX; positions.len()];
    for f in faces {
        for &v in f {
            index[v as usize] = 0;
        }
    }
    let mut kept = Vec::new();
    for (v, i) in index.iter_mut().enumerate() {
        if *i == 0 {
            *i = kept.len() as u32;
            kept.push(positions[v]);
        }
    }
    let faces: Vec<Vec<u32>> = faces
        .iter()
        .map(|f| f.iter().map(|&v| index[v as usize]).collect())
        .collect();
    PolyMesh::new(kept, &faces).ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{shapes, Topology};
    use crate::metrics;
    use crate::remesh::poly_euler;

    #[test]
    fn a_quad_folded_past_its_diagonal_is_collapsed_and_the_cube_stays_closed() {
        let input = shapes::cube(4);
        let topo = Topology::new(&input);
        let closest = Closest::new(&input);
        let mut quads = shapes::cube_quads(4).unwrap();
        // The top side's grid vertex at (-0.5, -0.5) moved past the far corner (0, 0) of
        // its quad [-0.5, 0]²: that quad now faces down.
        let v = quads
            .positions
            .iter()
            .position(|p| p.distance(Vec3::new(-0.5, -0.5, 1.0)) < 1e-6)
            .unwrap();
        quads.positions[v] = Vec3::new(0.25, 0.25, 1.0);
        let flipped = |q: &PolyMesh| metrics::flipped_face_mask(&input, &topo, q, &closest);
        let marked = flipped(&quads);
        assert_eq!(marked.iter().filter(|f| **f).count(), 1);
        let mended = collapse_flipped(&quads, marked, &closest, flipped).expect("a mended cube");
        assert_eq!(mended.face_count(), quads.face_count() - 1);
        assert_eq!(mended.vertex_count(), quads.vertex_count() - 1);
        assert_eq!(mended.quad_count(), mended.face_count());
        assert_eq!(poly_euler(&mended), 2);
        let c = metrics::corruption(&input, &mended, &closest);
        assert!(!c.is_corrupted(), "{c:?}");
    }

    #[test]
    fn a_doublet_becomes_one_quad() {
        // Vertex 0 inside the quad 1-2-3-4, in two quads that share its edges to 1 and 3.
        let faces = vec![[0, 1, 2, 3], [0, 3, 4, 1], [5, 6, 7, 8]];
        assert_eq!(
            merge_doublets(faces),
            Some(vec![[1, 2, 3, 4], [5, 6, 7, 8]])
        );
        // Two quads on the same four corners close up into nothing: no mesh.
        assert_eq!(merge_doublets(vec![[0, 1, 2, 3], [0, 3, 2, 1]]), None);
    }
}
