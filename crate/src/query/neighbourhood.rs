//! Mesh-aligned queries and their topology-aware neighbourhoods (TopGen Section 4.2).
//!
//! Every element (query or neighbour) is 6 floats: position x, y, z then unit normal
//! nx, ny, nz. Vertices carry area-weighted vertex normals, edge midpoints the normalised
//! sum of their faces' area vectors, barycenters their face normal.

use glam::Vec3;

use super::shape::{
    edge_descriptor, face_candidates, face_descriptor, signed_dihedrals, SHAPE_FEATURES,
};
use crate::error::{Error, Result};
use crate::mesh::{Topology, TriMesh};
use crate::sample::check_topology;

/// Floats per element: position (3) then normal (3).
pub const FEATURES: usize = 6;

/// Neighbourhood sizes of TopGen Section 4.2's N_e and N_f. An edge with k faces has
/// 3 + 3k neighbours (its two vertices and midpoint, then per face the opposite vertex and
/// the two other edge midpoints), a face one neighbour per face sharing an edge with it;
/// elements beyond the capacity are dropped (the last incident faces first) and counted in
/// [`QuerySet::truncated`].
#[derive(Debug, Clone, PartialEq)]
pub struct QueryConfig {
    /// Neighbours kept per edge query (K_e); the default 15 holds edges of up to 4 faces.
    pub edge_capacity: usize,
    /// Neighbours kept per face query (K_f); the default 6 holds any manifold face plus
    /// up to three extra faces on non-manifold edges.
    pub face_capacity: usize,
}

impl Default for QueryConfig {
    fn default() -> Self {
        QueryConfig {
            edge_capacity: 15,
            face_capacity: 6,
        }
    }
}

/// Queries of one kind (TopGen Section 4.2) with padded neighbourhoods, as row-major flat arrays:
/// `queries` is `[count, FEATURES]`, `neighbours` is `[count, capacity, FEATURES]` (zeros
/// where padded), `mask` is `[count, capacity]` (true for a real neighbour), `shape` is
/// `[count, SHAPE_FEATURES]` and, for face queries, `candidates` is `[count, 2 · CANDIDATES]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct QuerySet {
    /// Number of queries.
    pub count: usize,
    /// Neighbour slots per query.
    pub capacity: usize,
    /// The query elements, `[count, FEATURES]`.
    pub queries: Vec<f32>,
    /// The neighbourhoods, `[count, capacity, FEATURES]`.
    pub neighbours: Vec<f32>,
    /// Which neighbour slots are real, `[count, capacity]`.
    pub mask: Vec<bool>,
    /// The local shape descriptor of each query (`query::shape`), `[count, SHAPE_FEATURES]`.
    pub shape: Vec<f32>,
    /// Face queries only (empty for edges): the candidate crosses of each face
    /// (`query::shape::face_candidates`, 4-RoSy values in the face's frame), `[count, 2 ·
    /// CANDIDATES]`, that the face head weighs into its cross.
    pub candidates: Vec<f32>,
    /// Number of queries whose neighbourhood did not fit in `capacity`.
    pub truncated: usize,
}

impl QuerySet {
    fn with_capacity(count: usize, capacity: usize) -> QuerySet {
        QuerySet {
            count: 0,
            capacity,
            queries: Vec::with_capacity(count * FEATURES),
            neighbours: Vec::with_capacity(count * capacity * FEATURES),
            mask: Vec::with_capacity(count * capacity),
            shape: Vec::with_capacity(count * SHAPE_FEATURES),
            candidates: Vec::new(),
            truncated: 0,
        }
    }

    /// Appends one query, its shape descriptor and its neighbours, truncating and padding
    /// to `capacity`.
    fn push(&mut self, query: [Vec3; 2], shape: [f32; SHAPE_FEATURES], neighbours: &[[Vec3; 2]]) {
        self.count += 1;
        self.queries.extend(element(query));
        self.shape.extend(shape);
        let kept = neighbours.len().min(self.capacity);
        if kept < neighbours.len() {
            self.truncated += 1;
        }
        for n in &neighbours[..kept] {
            self.neighbours.extend(element(*n));
        }
        let pad = self.capacity - kept;
        self.neighbours
            .extend(std::iter::repeat_n(0.0, pad * FEATURES));
        self.mask.extend(std::iter::repeat_n(true, kept));
        self.mask.extend(std::iter::repeat_n(false, pad));
    }
}

fn element([p, n]: [Vec3; 2]) -> [f32; FEATURES] {
    [p.x, p.y, p.z, n.x, n.y, n.z]
}

/// All edge and face queries of a mesh (TopGen Section 4.2).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Queries {
    /// One query per edge of the topology, in edge order.
    pub edges: QuerySet,
    /// One query per face, in face order.
    pub faces: QuerySet,
}

/// Builds the queries of TopGen Section 4.2 for any subset of edges or faces, so a
/// million-face mesh can be decoded in chunks with bounded memory (DESIGN.md, "Performance
/// shape"). Holds the mesh, its topology and the per-vertex, per-edge and per-face normals
/// computed once.
#[derive(Debug, Clone)]
pub struct QueryBuilder<'a> {
    mesh: &'a TriMesh,
    topo: &'a Topology,
    config: QueryConfig,
    vertex_normals: Vec<Vec3>,
    edge_normals: Vec<Vec3>,
    face_normals: Vec<Vec3>,
    dihedrals: Vec<f32>,
}

impl<'a> QueryBuilder<'a> {
    /// A builder for `mesh` and its `topo`; errors when they do not match or a capacity
    /// is zero.
    pub fn new(mesh: &'a TriMesh, topo: &'a Topology, config: &QueryConfig) -> Result<Self> {
        check_topology(mesh, topo)?;
        if config.edge_capacity == 0 || config.face_capacity == 0 {
            return Err(Error::InvalidOption(
                "query neighbourhood capacities must be positive".into(),
            ));
        }
        let area: Vec<_> = (0..mesh.triangles.len())
            .map(|f| mesh.face_area_vector(f))
            .collect();
        let edge_normals = (0..topo.edge_count())
            .map(|e| {
                topo.edge_faces(e)
                    .iter()
                    .map(|&f| area[f as usize])
                    .sum::<glam::DVec3>()
                    .normalize_or_zero()
                    .as_vec3()
            })
            .collect();
        let face_normals: Vec<Vec3> = area
            .iter()
            .map(|a| a.normalize_or_zero().as_vec3())
            .collect();
        Ok(QueryBuilder {
            mesh,
            topo,
            config: config.clone(),
            vertex_normals: mesh.vertex_normals(),
            edge_normals,
            dihedrals: signed_dihedrals(mesh, topo, &face_normals),
            face_normals,
        })
    }

    fn vertex(&self, v: u32) -> [Vec3; 2] {
        [
            self.mesh.positions[v as usize],
            self.vertex_normals[v as usize],
        ]
    }

    fn midpoint(&self, e: u32) -> [Vec3; 2] {
        let [a, b] = self.topo.edges[e as usize].map(|v| self.mesh.positions[v as usize]);
        [(a + b) * 0.5, self.edge_normals[e as usize]]
    }

    fn barycenter(&self, f: u32) -> [Vec3; 2] {
        [
            self.mesh.face_center(f as usize),
            self.face_normals[f as usize],
        ]
    }

    /// Edge queries for `edges` (edge indices, in the given order): each query is the edge
    /// midpoint; its neighbourhood N_e is the edge's two vertices (smaller index first) and
    /// midpoint, then for each incident face in increasing order its opposite vertex and its
    /// two other edge midpoints in corner order. Errors on an index out of range.
    pub fn edges(&self, edges: &[u32]) -> Result<QuerySet> {
        let ne = self.topo.edge_count();
        if let Some(&bad) = edges.iter().find(|&&e| e as usize >= ne) {
            return Err(Error::InvalidOption(format!(
                "edge {bad} is out of range: the mesh has {ne} edges"
            )));
        }
        let mut out = QuerySet::with_capacity(edges.len(), self.config.edge_capacity);
        let mut hood = Vec::with_capacity(self.config.edge_capacity + 3);
        for &e in edges {
            hood.clear();
            let [a, b] = self.topo.edges[e as usize];
            hood.extend([self.vertex(a), self.vertex(b), self.midpoint(e)]);
            for &f in self.topo.edge_faces(e as usize) {
                let fe = self.topo.face_edges[f as usize];
                let i = fe.iter().position(|&x| x == e).unwrap_or(0);
                let opposite = self.mesh.triangles[f as usize][(i + 2) % 3];
                hood.extend([
                    self.vertex(opposite),
                    self.midpoint(fe[(i + 2) % 3]),
                    self.midpoint(fe[(i + 1) % 3]),
                ]);
            }
            let shape = edge_descriptor(self.topo, &self.dihedrals, e as usize);
            out.push(self.midpoint(e), shape, &hood);
        }
        Ok(out)
    }

    /// Face queries for `faces` (face indices, in the given order): each query is the face
    /// barycenter; its neighbourhood N_f is the barycenters of the other faces on its three
    /// edges, in edge (corner) order then increasing face index, each face once. Boundary
    /// faces have fewer neighbours. Each query also gets its face's candidate crosses.
    /// Errors on an index out of range.
    pub fn faces(&self, faces: &[u32]) -> Result<QuerySet> {
        let nf = self.mesh.triangles.len();
        if let Some(&bad) = faces.iter().find(|&&f| f as usize >= nf) {
            return Err(Error::InvalidOption(format!(
                "face {bad} is out of range: the mesh has {nf} faces"
            )));
        }
        let mut out = QuerySet::with_capacity(faces.len(), self.config.face_capacity);
        let mut adjacent: Vec<u32> = Vec::with_capacity(self.config.face_capacity + 3);
        let mut hood = Vec::with_capacity(self.config.face_capacity + 3);
        for &f in faces {
            adjacent.clear();
            for &e in &self.topo.face_edges[f as usize] {
                for &g in self.topo.edge_faces(e as usize) {
                    if g != f && !adjacent.contains(&g) {
                        adjacent.push(g);
                    }
                }
            }
            hood.clear();
            hood.extend(adjacent.iter().map(|&g| self.barycenter(g)));
            let shape = face_descriptor(self.mesh, self.topo, &self.dihedrals, f as usize);
            out.push(self.barycenter(f), shape, &hood);
            out.candidates.extend(face_candidates(
                self.mesh,
                self.topo,
                &self.dihedrals,
                f as usize,
            ));
        }
        Ok(out)
    }
}

/// Every edge query and every face query of `mesh` in one pass each (TopGen Section 4.2).
/// Memory is about 4 · 6 · (E · (1 + K_e) + F · (1 + K_f)) bytes (~700 MB at 1M faces with
/// the defaults); use [`QueryBuilder`] on chunks of indices to bound it.
pub fn build(mesh: &TriMesh, topo: &Topology, config: &QueryConfig) -> Result<Queries> {
    let faces: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
    build_for(mesh, topo, config, &faces)
}

/// Every edge query of `mesh` and no face query: for the network's proxy of a dense mesh,
/// whose face field is not used ([`crate::proxy`]), so only its line probabilities are
/// decoded.
pub fn build_edges(mesh: &TriMesh, topo: &Topology, config: &QueryConfig) -> Result<Queries> {
    build_for(mesh, topo, config, &[])
}

/// Every edge query of `mesh` and the face queries of `faces`.
fn build_for(
    mesh: &TriMesh,
    topo: &Topology,
    config: &QueryConfig,
    faces: &[u32],
) -> Result<Queries> {
    let b = QueryBuilder::new(mesh, topo, config)?;
    let edges: Vec<u32> = (0..topo.edge_count() as u32).collect();
    Ok(Queries {
        edges: b.edges(&edges)?,
        faces: b.faces(faces)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    fn point(set: &[f32], row: usize) -> Vec3 {
        Vec3::from_slice(&set[row * FEATURES..row * FEATURES + 3])
    }

    fn real(set: &QuerySet, q: usize) -> usize {
        set.mask[q * set.capacity..(q + 1) * set.capacity]
            .iter()
            .filter(|m| **m)
            .count()
    }

    #[test]
    fn edge_queries_alone_are_the_edge_queries_of_the_whole_build() {
        let m = shapes::cube(3);
        let t = Topology::new(&m);
        let config = QueryConfig::default();
        let (all, edges) = (
            build(&m, &t, &config).unwrap(),
            build_edges(&m, &t, &config).unwrap(),
        );
        assert_eq!(edges.edges, all.edges);
        assert_eq!(
            (edges.faces.count, all.faces.count),
            (0, m.triangle_count())
        );
        assert!(edges.faces.candidates.is_empty());
    }

    #[test]
    fn cube_queries_and_neighbourhoods() {
        let m = shapes::cube(2);
        let t = Topology::new(&m);
        let q = build(&m, &t, &QueryConfig::default()).unwrap();
        let (e, f) = (&q.edges, &q.faces);
        assert_eq!((e.count, f.count), (t.edge_count(), m.triangle_count()));
        assert_eq!(e.queries.len(), e.count * FEATURES);
        assert_eq!(e.neighbours.len(), e.count * 15 * FEATURES);
        assert_eq!(e.mask.len(), e.count * 15);
        assert_eq!(f.neighbours.len(), f.count * 6 * FEATURES);
        assert_eq!((e.truncated, f.truncated), (0, 0));
        for i in 0..e.count {
            assert_eq!(real(e, i), 9);
            let [a, b] = t.edges[i].map(|v| m.positions[v as usize]);
            assert_eq!(point(&e.queries, i), (a + b) * 0.5);
            let hood = &e.neighbours[i * 15 * FEATURES..];
            assert_eq!(point(hood, 0), a);
            assert_eq!(point(hood, 2), point(&e.queries, i));
            // Padding is zero and masked out.
            assert!(hood[9 * FEATURES..15 * FEATURES].iter().all(|x| *x == 0.0));
            // Every neighbour lies on one of the two incident faces.
            for k in 0..9 {
                let p = point(hood, k);
                assert!(t.edge_faces(i).iter().any(|&g| {
                    let n = m.face_normal(g as usize);
                    (p - m.corners(g as usize)[0]).dot(n).abs() < 1e-5
                }));
            }
        }
        for i in 0..f.count {
            assert_eq!(real(f, i), 3);
            assert_eq!(point(&f.queries, i), m.face_center(i));
            let n = Vec3::from_slice(&f.queries[i * FEATURES + 3..]);
            assert!((n - m.face_normal(i)).length() < 1e-6);
            for k in 0..3 {
                let p = point(&f.neighbours[i * 6 * FEATURES..], k);
                assert!(p.distance(m.face_center(i)) < 1.0);
                assert_ne!(p, m.face_center(i));
            }
        }
    }

    #[test]
    fn boundary_edges_and_faces_are_masked() {
        let m = shapes::plane(3);
        let t = Topology::new(&m);
        let q = build(&m, &t, &QueryConfig::default()).unwrap();
        let boundary = (0..t.edge_count()).filter(|&e| t.edge_faces(e).len() == 1);
        for e in boundary {
            assert_eq!(real(&q.edges, e), 6);
        }
        let corner_faces = (0..m.triangle_count())
            .filter(|&f| real(&q.faces, f) == 1)
            .count();
        assert_eq!(corner_faces, 2);
        assert!((0..m.triangle_count()).all(|f| real(&q.faces, f) >= 1));
        // Plane normals are +z everywhere.
        assert!(q.faces.queries.chunks(FEATURES).all(|r| r[5] == 1.0));
    }

    #[test]
    fn non_manifold_edge_gets_all_its_faces_or_is_truncated() {
        let m = shapes::cube_with_fin(2);
        let t = Topology::new(&m);
        let fin = (0..t.edge_count())
            .find(|&e| t.edge_faces(e).len() == 3)
            .unwrap();
        let q = build(&m, &t, &QueryConfig::default()).unwrap();
        assert_eq!(real(&q.edges, fin), 12);
        assert_eq!(q.edges.truncated, 0);
        let fin_face = m.triangle_count() - 1;
        assert_eq!(real(&q.faces, fin_face), 2);
        let small = QueryConfig {
            edge_capacity: 9,
            face_capacity: 3,
        };
        let q = build(&m, &t, &small).unwrap();
        assert_eq!(real(&q.edges, fin), 9);
        assert_eq!(q.edges.truncated, 1);
        // The two cube faces on the fin's edge each see 4 faces, one too many for 3 slots.
        assert_eq!(q.faces.truncated, 2);
    }

    #[test]
    fn chunks_equal_the_whole_and_errors_are_values() {
        let m = shapes::torus(1.0, 0.3, 12, 8);
        let t = Topology::new(&m);
        let all = build(&m, &t, &QueryConfig::default()).unwrap();
        let b = QueryBuilder::new(&m, &t, &QueryConfig::default()).unwrap();
        let chunk = b.edges(&[5, 6, 7]).unwrap();
        let row = 15 * FEATURES;
        assert_eq!(chunk.neighbours, all.edges.neighbours[5 * row..8 * row]);
        assert!(b.edges(&[t.edge_count() as u32]).is_err());
        assert!(b.faces(&[m.triangle_count() as u32]).is_err());
        let zero = QueryConfig {
            edge_capacity: 0,
            ..QueryConfig::default()
        };
        assert!(QueryBuilder::new(&m, &t, &zero).is_err());
        assert!(QueryBuilder::new(&shapes::cube(1), &t, &QueryConfig::default()).is_err());
    }
}
