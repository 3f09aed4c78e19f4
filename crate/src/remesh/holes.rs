//! Holes smaller than a lattice cell (issue 4's contract: open boundaries are kept and
//! followed by quad edges): a lattice coarser than a hole of a scan lays its faces over the
//! hole, which closes it (the 10K-triangle bunny of pymeshlab's test data has five holes of
//! 8 to 38 edges, and every layout at 2,000 and 5,000 quads closed some of them). Each hole
//! that no boundary of the extraction comes near is opened again by leaving out the face
//! nearest to its centre: the hole becomes one quad-shaped boundary loop, as small as the
//! lattice allows.

use glam::Vec3;

use super::extract::Extracted;
use crate::mesh::union_find::{find, union};
use crate::mesh::{Topology, TriMesh};

/// The boundary loops of `mesh` (topology `topo`) as the vertices on each: the connected
/// sets of vertices joined by boundary edges (two loops pinched at a vertex count as one).
fn boundary_loops(mesh: &TriMesh, topo: &Topology) -> Vec<Vec<u32>> {
    let mut parent: Vec<u32> = (0..mesh.vertex_count() as u32).collect();
    let mut on_boundary = vec![false; mesh.vertex_count()];
    for (e, [a, b]) in topo.edges.iter().enumerate() {
        if topo.edge_faces(e).len() == 1 {
            union(&mut parent, *a, *b);
            on_boundary[*a as usize] = true;
            on_boundary[*b as usize] = true;
        }
    }
    let mut loops: Vec<Vec<u32>> = Vec::new();
    let mut index = vec![usize::MAX; mesh.vertex_count()];
    for v in 0..mesh.vertex_count() as u32 {
        if !on_boundary[v as usize] {
            continue;
        }
        let root = find(&mut parent, v) as usize;
        if index[root] == usize::MAX {
            index[root] = loops.len();
            loops.push(Vec::new());
        }
        loops[index[root]].push(v);
    }
    loops
}

/// The vertices of `e` on its boundary (on an edge of one face only).
fn extracted_boundary(e: &Extracted) -> Vec<Vec3> {
    let mut uses = std::collections::HashMap::new();
    for f in &e.faces {
        for k in 0..f.len() {
            let (a, b) = (f[k], f[(k + 1) % f.len()]);
            *uses.entry([a.min(b), a.max(b)]).or_insert(0u32) += 1;
        }
    }
    let mut on = vec![false; e.positions.len()];
    for ([a, b], n) in uses {
        if n == 1 {
            on[a as usize] = true;
            on[b as usize] = true;
        }
    }
    on.iter()
        .zip(&e.positions)
        .filter_map(|(on, p)| on.then_some(*p))
        .collect()
}

/// Leaves out of `e` (a lattice of spacing `spacing` over `mesh`, topology `topo`) the face
/// nearest to the centre of each hole of `mesh` that no boundary vertex of `e` comes within
/// a spacing of (nearer than the hole's own radius plus a spacing to its centre); one face
/// per hole, never the last one. Returns how many faces it left out.
pub fn reopen(e: &mut Extracted, mesh: &TriMesh, topo: &Topology, spacing: f32) -> usize {
    let loops = boundary_loops(mesh, topo);
    if loops.is_empty() {
        return 0;
    }
    let boundary = extracted_boundary(e);
    let centre_of = |f: &[u32]| {
        f.iter().map(|&v| e.positions[v as usize]).sum::<Vec3>() / f.len().max(1) as f32
    };
    let centres: Vec<Vec3> = e.faces.iter().map(|f| centre_of(f)).collect();
    let mut left_out = vec![false; e.faces.len()];
    for l in &loops {
        let centre = l.iter().map(|&v| mesh.positions[v as usize]).sum::<Vec3>() / l.len() as f32;
        let radius = l
            .iter()
            .map(|&v| mesh.positions[v as usize].distance(centre))
            .fold(0.0f32, f32::max);
        let reach = radius + spacing;
        if boundary.iter().any(|p| p.distance(centre) < reach) {
            continue;
        }
        let nearest = centres
            .iter()
            .enumerate()
            .filter(|(k, _)| !left_out[*k])
            .min_by(|(_, a), (_, b)| a.distance(centre).total_cmp(&b.distance(centre)));
        if let Some((k, _)) = nearest {
            left_out[k] = true;
        }
    }
    let count = left_out.iter().filter(|o| **o).count();
    if count == 0 || count == e.faces.len() {
        return 0;
    }
    let mut k = 0;
    e.faces.retain(|_| {
        let keep = !left_out[k];
        k += 1;
        keep
    });
    count
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;
    use crate::remesh::extract::Kind;

    #[test]
    fn a_hole_under_a_coarse_face_opens_that_face_once() {
        // The plane [-1, 1]² in 16 x 16 squares with the square [-0.125, 0]² cut out.
        let mut plane = shapes::plane(16);
        let cell = 7 * 16 + 7;
        plane.triangles.drain(2 * cell..2 * cell + 2);
        let topo = Topology::new(&plane);
        assert_eq!(boundary_loops(&plane, &topo).len(), 2);
        // A lattice of 4 x 4 quads over the plane, which covers the hole.
        let id = |i: u32, j: u32| j * 5 + i;
        let mut e = Extracted {
            positions: (0..25)
                .map(|v| Vec3::new((v % 5) as f32 * 0.5 - 1.0, (v / 5) as f32 * 0.5 - 1.0, 0.0))
                .collect(),
            normals: vec![Vec3::Z; 25],
            kinds: vec![Kind::Free; 25],
            faces: (0..16)
                .map(|k| {
                    let (i, j) = (k % 4, k / 4);
                    vec![id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]
                })
                .collect(),
        };
        // The face [-0.5, 0]² goes; the outer boundary, which the lattice follows, opens
        // nothing.
        assert_eq!(reopen(&mut e, &plane, &topo, 0.5), 1);
        assert_eq!(e.faces.len(), 15);
        assert!(!e
            .faces
            .contains(&vec![id(1, 1), id(2, 1), id(2, 2), id(1, 2)]));
        // The hole is now next to a boundary of the lattice: nothing more to open.
        assert_eq!(reopen(&mut e, &plane, &topo, 0.5), 0);
    }
}
