//! The polygon mesh the remesher writes: faces of any degree in compressed rows (the
//! remesher's contract is all quads; n-gons are allowed for other producers and for export).

use glam::Vec3;

use crate::error::{Error, Result};

/// A polygon mesh with faces of any degree (at least 3), counter-clockwise from outside.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PolyMesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    face_offsets: Vec<u32>,
    face_vertices: Vec<u32>,
}

impl PolyMesh {
    /// A polygon mesh from faces given as vertex lists, after checking degrees and indices.
    pub fn new(positions: Vec<Vec3>, faces: &[Vec<u32>]) -> Result<PolyMesh> {
        let mut m = PolyMesh {
            positions,
            face_offsets: vec![0],
            face_vertices: Vec::new(),
        };
        for f in faces {
            m.push_face(f)?;
        }
        Ok(m)
    }

    /// Appends a face, checking its degree and indices.
    pub fn push_face(&mut self, face: &[u32]) -> Result<()> {
        if face.len() < 3 {
            return Err(Error::InvalidMesh(format!(
                "a face needs at least 3 vertices, got {}",
                face.len()
            )));
        }
        if let Some(&v) = face.iter().find(|&&v| v as usize >= self.positions.len()) {
            return Err(Error::InvalidMesh(format!(
                "face refers to vertex {v} but there are only {} vertices",
                self.positions.len()
            )));
        }
        if self.face_offsets.is_empty() {
            self.face_offsets.push(0);
        }
        self.face_vertices.extend_from_slice(face);
        self.face_offsets.push(self.face_vertices.len() as u32);
        Ok(())
    }

    /// Number of faces.
    pub fn face_count(&self) -> usize {
        self.face_offsets.len().saturating_sub(1)
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// The vertices of face `f`.
    pub fn face(&self, f: usize) -> &[u32] {
        &self.face_vertices[self.face_offsets[f] as usize..self.face_offsets[f + 1] as usize]
    }

    /// Iterator over all faces.
    pub fn faces(&self) -> impl Iterator<Item = &[u32]> + '_ {
        (0..self.face_count()).map(move |f| self.face(f))
    }

    /// Number of faces with exactly four vertices.
    pub fn quad_count(&self) -> usize {
        self.faces().filter(|f| f.len() == 4).count()
    }

    /// Fan triangulation of every face (quads split along their shorter diagonal), for
    /// rendering, GLB export and distance metrics.
    pub fn triangulate(&self) -> Vec<[u32; 3]> {
        let mut out = Vec::with_capacity(self.face_vertices.len());
        for f in self.faces() {
            if f.len() == 4 {
                let p = |i: usize| self.positions[f[i] as usize];
                if p(0).distance_squared(p(2)) <= p(1).distance_squared(p(3)) {
                    out.push([f[0], f[1], f[2]]);
                    out.push([f[0], f[2], f[3]]);
                } else {
                    out.push([f[0], f[1], f[3]]);
                    out.push([f[1], f[2], f[3]]);
                }
            } else {
                for i in 1..f.len() - 1 {
                    out.push([f[0], f[i], f[i + 1]]);
                }
            }
        }
        out
    }

    /// Unique undirected edges (smaller vertex first), sorted.
    pub fn edges(&self) -> Vec<[u32; 2]> {
        let mut e = self.edge_uses();
        e.dedup();
        e
    }

    /// Per vertex: its valence (the unique edges at it) and whether it is on the boundary
    /// (an edge at it used by one face only), the two numbers of the irregular-vertex
    /// count I (DESIGN.md).
    pub fn valences(&self) -> Vec<(usize, bool)> {
        let mut out = vec![(0usize, false); self.vertex_count()];
        for run in self.edge_uses().chunk_by(|a, b| a == b) {
            for v in run[0] {
                out[v as usize].0 += 1;
                out[v as usize].1 |= run.len() == 1;
            }
        }
        out
    }

    /// Every face side as an undirected edge (smaller vertex first), sorted: an edge
    /// appears once per face that uses it (once on a boundary, twice inside a manifold).
    pub fn edge_uses(&self) -> Vec<[u32; 2]> {
        let mut e: Vec<[u32; 2]> = self
            .faces()
            .flat_map(|f| {
                (0..f.len()).map(move |i| {
                    let (a, b) = (f[i], f[(i + 1) % f.len()]);
                    [a.min(b), a.max(b)]
                })
            })
            .collect();
        e.sort_unstable();
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quad_counts_edges_and_triangulation() {
        let p = vec![
            Vec3::ZERO,
            Vec3::X,
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::Y,
            Vec3::new(2.0, 0.0, 0.0),
        ];
        let m = PolyMesh::new(p, &[vec![0, 1, 2, 3], vec![1, 4, 2]]).unwrap();
        assert_eq!(m.face_count(), 2);
        assert_eq!(m.quad_count(), 1);
        assert_eq!(m.edges().len(), 6);
        assert_eq!(m.triangulate().len(), 3);
        assert!(PolyMesh::new(vec![Vec3::ZERO], &[vec![0, 0]]).is_err());
        assert!(PolyMesh::new(vec![Vec3::ZERO], &[vec![0, 1, 2]]).is_err());
    }
}
