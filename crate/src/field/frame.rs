//! Per-face orthonormal frames and the discrete Levi-Civita transport between them
//! (DESIGN.md, "Representations"; Knöppel et al. 2013, Section 5.1, face-based transport).
//!
//! The frame of face f is e1 = its first edge (corner 0 to corner 1) normalized,
//! n = its unit normal, e2 = n × e1. A tangent vector of the face is the complex number
//! (v·e1) + i (v·e2); a 4-RoSy cross is one angle θ in that frame (directions θ + kπ/2).

use glam::{DVec3, Vec3};

use super::Complex;
use crate::mesh::{Topology, TriMesh};

/// The orthonormal frame (e1, e2, n) of one face, in f64.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// First tangent axis: the face's first edge direction.
    pub e1: DVec3,
    /// Second tangent axis: n × e1.
    pub e2: DVec3,
    /// Unit normal.
    pub n: DVec3,
}

impl Frame {
    /// The frame of `mesh`'s face `f`. Degenerate faces still get an orthonormal frame:
    /// a zero normal falls back to the z axis, a zero first edge to another edge or to any
    /// tangent axis, so nothing downstream divides by zero.
    pub fn of_face(mesh: &TriMesh, f: usize) -> Frame {
        let [a, b, c] = mesh.corners(f).map(|p| p.as_dvec3());
        let n = (b - a).cross(c - a).try_normalize().unwrap_or(DVec3::Z);
        let e1 = [b - a, c - b, a - c]
            .into_iter()
            .find_map(|d| (d - n * d.dot(n)).try_normalize())
            .unwrap_or_else(|| n.any_orthonormal_vector());
        Frame {
            e1,
            e2: n.cross(e1),
            n,
        }
    }

    /// The tangential part of world vector `v` as a complex number in this frame.
    pub fn to_local(&self, v: DVec3) -> Complex {
        Complex::new(v.dot(self.e1), v.dot(self.e2))
    }

    /// The world-space tangent vector of complex number `z` in this frame.
    pub fn to_world(&self, z: Complex) -> DVec3 {
        self.e1 * z.re + self.e2 * z.im
    }

    /// The angle of world direction `v` projected into this face (0 when it is normal to it).
    pub fn angle_of(&self, v: Vec3) -> f64 {
        self.to_local(v.as_dvec3()).arg()
    }

    /// The unit world direction at angle `theta` in this face.
    pub fn direction(&self, theta: f64) -> Vec3 {
        self.to_world(Complex::from_angle(theta)).as_vec3()
    }
}

/// The frames of all faces of `mesh`.
pub fn frames(mesh: &TriMesh) -> Vec<Frame> {
    (0..mesh.triangle_count())
        .map(|f| Frame::of_face(mesh, f))
        .collect()
}

/// The Levi-Civita transport across one interior edge: a direction at angle θ in face `f`
/// unfolds (rotation about the shared edge) to angle θ + `angle` in face `g`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transport {
    /// The face the angle is measured from (the edge's lower face index).
    pub f: u32,
    /// The face it is carried to.
    pub g: u32,
    /// The frame rotation from `f` to `g`, in radians.
    pub angle: f64,
}

/// The transport across every edge, indexed by topology edge id: `Some` for manifold
/// edges whose two faces are consistently oriented (the edge runs in opposite directions in
/// them), `None` for boundary and non-manifold edges and for orientation flips, where
/// unfolding is a reflection and no rotation carries one frame onto the other.
pub fn transports(mesh: &TriMesh, topo: &Topology, frames: &[Frame]) -> Vec<Option<Transport>> {
    (0..topo.edge_count())
        .map(|e| {
            if !topo.is_oriented(mesh, e) {
                return None;
            }
            let [f, g] = [topo.edge_faces(e)[0], topo.edge_faces(e)[1]];
            let [a, b] = topo.edges[e];
            let d = (mesh.positions[b as usize] - mesh.positions[a as usize]).as_dvec3();
            let angle = frames[g as usize].to_local(d).arg() - frames[f as usize].to_local(d).arg();
            Some(Transport { f, g, angle })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    #[test]
    fn frames_are_orthonormal_even_when_degenerate() {
        let p = vec![Vec3::ZERO, Vec3::ZERO, Vec3::X, Vec3::new(2.0, 0.0, 0.0)];
        let m = TriMesh::new(p, vec![[0, 1, 2], [0, 2, 3], [1, 1, 1]]).unwrap();
        for fr in frames(&m) {
            assert!((fr.e1.length() - 1.0).abs() < 1e-12);
            assert!((fr.e2.length() - 1.0).abs() < 1e-12);
            assert!(fr.e1.dot(fr.e2).abs() < 1e-12 && fr.e1.dot(fr.n).abs() < 1e-12);
        }
    }

    #[test]
    fn angle_and_direction_round_trip() {
        let m = shapes::sphere(1);
        let fr = Frame::of_face(&m, 3);
        for k in 0..8 {
            let t = -3.0 + k as f64 * 0.8;
            let d = fr.direction(t);
            let back = fr.angle_of(d);
            assert!(Complex::from_angle(back - t).re > 1.0 - 1e-10);
        }
    }

    #[test]
    fn transport_preserves_the_angle_to_the_shared_edge() {
        let m = shapes::cube(2);
        let t = Topology::new(&m);
        let fr = frames(&m);
        let tr = transports(&m, &t, &fr);
        assert!(tr.iter().all(|x| x.is_some()));
        for (e, x) in tr.iter().enumerate() {
            let x = x.unwrap();
            let [a, b] = t.edges[e];
            let d = (m.positions[b as usize] - m.positions[a as usize]).normalize();
            let (ff, fg) = (fr[x.f as usize], fr[x.g as usize]);
            let theta = 0.3;
            let v_f = ff.direction(theta).as_dvec3();
            let v_g = fg.direction(theta + x.angle).as_dvec3();
            let d = d.as_dvec3();
            assert!((v_f.dot(d) - v_g.dot(d)).abs() < 1e-6);
            // Same side of the edge too: unfolding is a rotation, not a reflection.
            let side_f = v_f.dot(ff.n.cross(d));
            let side_g = v_g.dot(fg.n.cross(d));
            assert!((side_f - side_g).abs() < 1e-6);
        }
    }
}
