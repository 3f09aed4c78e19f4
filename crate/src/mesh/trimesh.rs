//! The indexed triangle mesh (`TriMesh`): f32 positions in glam vectors, u32 triangles.

use glam::{DVec3, Vec3};

use crate::error::{Error, Result};

/// An axis-aligned bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: Vec3,
    /// Largest corner.
    pub max: Vec3,
}

impl Aabb {
    /// The box around `points`; `None` when there are none.
    pub fn of(points: &[Vec3]) -> Option<Aabb> {
        let first = *points.first()?;
        let (min, max) = points
            .iter()
            .fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        Some(Aabb { min, max })
    }

    /// Length of the diagonal.
    pub fn diagonal(&self) -> f32 {
        (self.max - self.min).length()
    }

    /// Centre of the box.
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
}

/// An indexed triangle mesh. Invariants (checked by [`TriMesh::new`]): every index is in
/// range and every coordinate is finite. It may be open, non-manifold or in several pieces.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriMesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Triangles as three vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// A mesh from positions and triangles, after checking indices and coordinates.
    pub fn new(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Result<TriMesh> {
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(Error::InvalidMesh(format!(
                "vertex {i} has a non-finite coordinate (NaN or infinity)"
            )));
        }
        let n = positions.len();
        if let Some((f, t)) = triangles
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&i| i as usize >= n))
        {
            return Err(Error::InvalidMesh(format!(
                "triangle {f} refers to vertex {:?} but there are only {n} vertices",
                t.iter().copied().max().unwrap_or(0)
            )));
        }
        Ok(TriMesh {
            positions,
            triangles,
        })
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The three corner positions of triangle `f`.
    pub fn corners(&self, f: usize) -> [Vec3; 3] {
        let [a, b, c] = self.triangles[f];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Unnormalised normal of triangle `f` (twice its area times the unit normal), in f64.
    pub fn face_area_vector(&self, f: usize) -> DVec3 {
        let [a, b, c] = self.corners(f).map(|p| p.as_dvec3());
        (b - a).cross(c - a)
    }

    /// Unit normal of triangle `f`; zero for a degenerate triangle.
    pub fn face_normal(&self, f: usize) -> Vec3 {
        self.face_area_vector(f).normalize_or_zero().as_vec3()
    }

    /// Area of triangle `f`.
    pub fn face_area(&self, f: usize) -> f64 {
        0.5 * self.face_area_vector(f).length()
    }

    /// Barycenter of triangle `f`.
    pub fn face_center(&self, f: usize) -> Vec3 {
        let [a, b, c] = self.corners(f);
        (a + b + c) / 3.0
    }

    /// Bounding box of the vertices; `None` for a mesh without vertices.
    pub fn aabb(&self) -> Option<Aabb> {
        Aabb::of(&self.positions)
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        (0..self.triangles.len()).map(|f| self.face_area(f)).sum()
    }

    /// Area-weighted vertex normals (unit; zero for isolated vertices).
    pub fn vertex_normals(&self) -> Vec<Vec3> {
        let mut acc = vec![DVec3::ZERO; self.positions.len()];
        for (f, t) in self.triangles.iter().enumerate() {
            let n = self.face_area_vector(f);
            for &v in t {
                acc[v as usize] += n;
            }
        }
        acc.into_iter()
            .map(|n| n.normalize_or_zero().as_vec3())
            .collect()
    }

    /// This mesh moved into the unit-diagonal frame of DESIGN.md's metrics: centred at the
    /// origin, bounding-box diagonal 1. Returns the mesh, the centre and the scale applied.
    pub fn normalized(&self) -> (TriMesh, Vec3, f32) {
        let Some(b) = self.aabb() else {
            return (self.clone(), Vec3::ZERO, 1.0);
        };
        let d = b.diagonal();
        let scale = if d > 0.0 { 1.0 / d } else { 1.0 };
        let c = b.center();
        let positions = self.positions.iter().map(|p| (*p - c) * scale).collect();
        (
            TriMesh {
                positions,
                triangles: self.triangles.clone(),
            },
            c,
            scale,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_out_of_range_index_and_nan() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        assert!(TriMesh::new(p.clone(), vec![[0, 1, 3]]).is_err());
        let mut q = p.clone();
        q[1].x = f32::NAN;
        let e = TriMesh::new(q, vec![[0, 1, 2]]).unwrap_err();
        assert!(e.to_string().contains("non-finite"));
        let m = TriMesh::new(p, vec![[0, 1, 2]]).unwrap();
        assert!((m.area() - 0.5).abs() < 1e-12);
        assert_eq!(m.face_normal(0), Vec3::Z);
    }

    #[test]
    fn normalized_has_unit_diagonal() {
        let m = crate::mesh::shapes::cube(2);
        let (n, _, _) = m.normalized();
        assert!((n.aabb().unwrap().diagonal() - 1.0).abs() < 1e-6);
    }
}
