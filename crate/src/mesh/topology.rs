//! Undirected edge topology of a [`TriMesh`]: unique edges with their incident faces
//! (one = boundary, two = manifold, more = non-manifold; all three are first-class, as
//! DESIGN.md asks), face -> edges, vertex -> faces, vertex -> edges and connected components.

use super::union_find::{find, union};
use super::TriMesh;

/// How many faces meet at an edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeKind {
    /// One incident face: an open boundary.
    Boundary,
    /// Two incident faces.
    Manifold,
    /// Three or more incident faces.
    NonManifold,
}

/// Every face corner `i` of face `f` as its edge's two vertices (smaller first), `f` and
/// `i`, in lexicographic order: bucketed by the smaller vertex ([`Rows::from_pairs`], a
/// counting sort that keeps the faces' order), then each vertex's few corners sorted by the
/// other vertex. The same order as sorting all corners, in linear time but for the small
/// buckets.
fn sorted_corners(mesh: &TriMesh, nv: usize) -> Vec<(u32, u32, u32, u8)> {
    let corner = |c: u32| {
        let (f, i) = (c as usize / 3, c as usize % 3);
        let t = mesh.triangles[f];
        let (a, b) = (t[i], t[(i + 1) % 3]);
        (a.min(b), a.max(b), f as u32, i as u8)
    };
    let count = 3 * mesh.triangles.len() as u32;
    let by_vertex = Rows::from_pairs(nv, (0..count).map(|c| (corner(c).0, c)));
    let mut corners = Vec::with_capacity(count as usize);
    for v in 0..nv {
        let start = corners.len();
        corners.extend(by_vertex.row(v).iter().map(|&c| corner(c)));
        corners[start..].sort_unstable();
    }
    corners
}

/// Compressed rows: `offsets[i]..offsets[i + 1]` indexes `items` for row `i`.
#[derive(Debug, Clone, Default, PartialEq)]
struct Rows {
    offsets: Vec<u32>,
    items: Vec<u32>,
}

impl Rows {
    /// Rows from (row, item) pairs; items keep the order in which they were given per row.
    fn from_pairs(rows: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> Rows {
        let mut counts = vec![0u32; rows + 1];
        for (r, _) in pairs.clone() {
            counts[r as usize + 1] += 1;
        }
        for i in 0..rows {
            counts[i + 1] += counts[i];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; counts[rows] as usize];
        for (r, it) in pairs {
            items[fill[r as usize] as usize] = it;
            fill[r as usize] += 1;
        }
        Rows {
            offsets: counts,
            items,
        }
    }

    fn row(&self, i: usize) -> &[u32] {
        &self.items[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }
}

/// Edge and incidence tables of a triangle mesh, built once in O(n log n).
///
/// Edges are numbered in the order of their sorted vertex pairs, so the numbering depends
/// only on the triangles. `face_edges[f][i]` is the edge from corner `i` to corner `i + 1`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Topology {
    /// Each undirected edge as its two vertices, smaller index first.
    pub edges: Vec<[u32; 2]>,
    /// For each face, its three edges (corner i to corner i + 1).
    pub face_edges: Vec<[u32; 3]>,
    /// For each face, the connected component it belongs to (faces joined by edges).
    pub face_component: Vec<u32>,
    /// Number of connected components.
    pub component_count: usize,
    edge_faces: Rows,
    vertex_faces: Rows,
    vertex_edges: Rows,
}

impl Topology {
    /// Builds the tables for `mesh`.
    pub fn new(mesh: &TriMesh) -> Topology {
        let nf = mesh.triangles.len();
        let nv = mesh.positions.len();
        let corners = sorted_corners(mesh, nv);
        let mut edges: Vec<[u32; 2]> = Vec::new();
        let mut face_edges = vec![[0u32; 3]; nf];
        let mut edge_of_corner = Vec::with_capacity(corners.len());
        for &(a, b, f, i) in &corners {
            if edges.last() != Some(&[a, b]) {
                edges.push([a, b]);
            }
            let e = (edges.len() - 1) as u32;
            face_edges[f as usize][i as usize] = e;
            edge_of_corner.push((e, f));
        }
        let edge_faces = Rows::from_pairs(edges.len(), edge_of_corner.iter().copied());
        let vertex_faces = Rows::from_pairs(
            nv,
            mesh.triangles
                .iter()
                .enumerate()
                .flat_map(|(f, t)| t.iter().map(move |&v| (v, f as u32))),
        );
        let vertex_edges = Rows::from_pairs(
            nv,
            edges
                .iter()
                .enumerate()
                .flat_map(|(e, &[a, b])| [(a, e as u32), (b, e as u32)]),
        );
        let (face_component, component_count) = components(nf, &edges, &edge_faces);
        Topology {
            edges,
            face_edges,
            face_component,
            component_count,
            edge_faces,
            vertex_faces,
            vertex_edges,
        }
    }

    /// Number of unique edges.
    pub fn edge_count(&self) -> usize {
        self.edges.len()
    }

    /// Faces incident to edge `e`, in increasing order.
    pub fn edge_faces(&self, e: usize) -> &[u32] {
        self.edge_faces.row(e)
    }

    /// Faces around vertex `v`, in increasing order.
    pub fn vertex_faces(&self, v: usize) -> &[u32] {
        self.vertex_faces.row(v)
    }

    /// Edges at vertex `v`, in increasing order.
    pub fn vertex_edges(&self, v: usize) -> &[u32] {
        self.vertex_edges.row(v)
    }

    /// Whether edge `e` is a boundary, manifold or non-manifold edge.
    pub fn edge_kind(&self, e: usize) -> EdgeKind {
        match self.edge_faces(e).len() {
            0 | 1 => EdgeKind::Boundary,
            2 => EdgeKind::Manifold,
            _ => EdgeKind::NonManifold,
        }
    }

    /// The edge joining vertices `a` and `b`, if there is one.
    pub fn find_edge(&self, a: u32, b: u32) -> Option<u32> {
        let key = [a.min(b), a.max(b)];
        self.vertex_edges(key[0] as usize)
            .iter()
            .copied()
            .find(|&e| self.edges[e as usize] == key)
    }

    /// The vertex of `mesh`'s face `f` that is not on edge `e` (`None` if `e` is not on `f`).
    pub fn opposite_vertex(&self, mesh: &TriMesh, f: usize, e: usize) -> Option<u32> {
        let i = self.face_edges[f].iter().position(|&x| x as usize == e)?;
        Some(mesh.triangles[f][(i + 2) % 3])
    }

    /// Angle between the normals of the faces at each edge, in radians (0 = flat, PI/2 = a
    /// cube's edge). Boundary and non-manifold edges get PI, so any crease threshold counts
    /// them as sharp (the salient set of TopGen Section 4.1 includes them).
    pub fn dihedral_angles(&self, mesh: &TriMesh) -> Vec<f32> {
        let normals: Vec<_> = (0..mesh.triangles.len())
            .map(|f| mesh.face_area_vector(f).normalize_or_zero())
            .collect();
        (0..self.edges.len())
            .map(|e| match self.edge_faces(e) {
                [a, b] => normals[*a as usize]
                    .dot(normals[*b as usize])
                    .clamp(-1.0, 1.0)
                    .acos() as f32,
                _ => std::f32::consts::PI,
            })
            .collect()
    }

    /// Whether the two faces of manifold edge `e` of `mesh` run it in opposite directions
    /// (their orientations agree across it); `false` for boundary and non-manifold edges.
    pub fn is_oriented(&self, mesh: &TriMesh, e: usize) -> bool {
        let &[f, g] = self.edge_faces(e) else {
            return false;
        };
        let a = self.edges[e][0];
        // Whether face `f` runs the edge from `a`: its corner before the edge is `a`.
        let runs_from_a = |f: u32| {
            self.face_edges[f as usize]
                .iter()
                .position(|&x| x as usize == e)
                .is_some_and(|i| mesh.triangles[f as usize][i] == a)
        };
        runs_from_a(f) != runs_from_a(g)
    }

    /// Counts of boundary and non-manifold edges.
    pub fn edge_kind_counts(&self) -> (usize, usize) {
        (0..self.edges.len()).fold((0, 0), |(b, n), e| match self.edge_kind(e) {
            EdgeKind::Boundary => (b + 1, n),
            EdgeKind::NonManifold => (b, n + 1),
            EdgeKind::Manifold => (b, n),
        })
    }
}

/// Connected components of faces joined through shared edges (union-find); component ids
/// are numbered in order of their smallest face.
fn components(nf: usize, edges: &[[u32; 2]], edge_faces: &Rows) -> (Vec<u32>, usize) {
    let mut parent: Vec<u32> = (0..nf as u32).collect();
    for e in 0..edges.len() {
        let fs = edge_faces.row(e);
        for w in fs.windows(2) {
            union(&mut parent, w[0], w[1]);
        }
    }
    let mut id = vec![u32::MAX; nf];
    let mut out = vec![0u32; nf];
    let mut count = 0u32;
    for (f, slot) in out.iter_mut().enumerate() {
        let r = find(&mut parent, f as u32) as usize;
        if id[r] == u32::MAX {
            id[r] = count;
            count += 1;
        }
        *slot = id[r];
    }
    (out, count as usize)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;
    use glam::Vec3;

    #[test]
    fn closed_cube_is_manifold_with_euler_two() {
        let m = shapes::cube(3);
        let t = Topology::new(&m);
        assert_eq!(t.edge_kind_counts(), (0, 0));
        let chi = m.vertex_count() as i64 - t.edge_count() as i64 + m.triangle_count() as i64;
        assert_eq!(chi, 2);
        let sharp = t
            .dihedral_angles(&m)
            .iter()
            .filter(|a| (**a - std::f32::consts::FRAC_PI_2).abs() < 1e-5)
            .count();
        assert_eq!(sharp, 12 * 3);
        assert_eq!(t.component_count, 1);
        for f in 0..m.triangle_count() {
            for (i, &e) in t.face_edges[f].iter().enumerate() {
                let [a, b] = t.edges[e as usize];
                let (p, q) = (m.triangles[f][i], m.triangles[f][(i + 1) % 3]);
                assert_eq!([a, b], [p.min(q), p.max(q)]);
                assert!(t.edge_faces(e as usize).contains(&(f as u32)));
            }
        }
    }

    #[test]
    fn non_manifold_boundary_and_components() {
        // Three triangles on edge (0,1), plus a separate triangle.
        let p = vec![
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            Vec3::Z,
            -Vec3::Y,
            Vec3::splat(5.0),
            Vec3::new(6.0, 5.0, 5.0),
            Vec3::new(5.0, 6.0, 5.0),
        ];
        let m = TriMesh::new(p, vec![[0, 1, 2], [1, 0, 3], [0, 1, 4], [5, 6, 7]]).unwrap();
        let t = Topology::new(&m);
        let e = t.find_edge(1, 0).unwrap() as usize;
        assert_eq!(t.edge_kind(e), EdgeKind::NonManifold);
        assert_eq!(t.edge_faces(e), &[0, 1, 2]);
        assert_eq!(t.component_count, 2);
        assert_eq!(t.face_component, vec![0, 0, 0, 1]);
        assert_eq!(t.edge_kind_counts(), (9, 1));
        assert_eq!(t.vertex_faces(0), &[0, 1, 2]);
        assert_eq!(t.opposite_vertex(&m, 1, e), Some(3));
        assert!(t.find_edge(2, 3).is_none());
    }
}
