//! What the two edge-collapse simplifiers share (the synthetic "decimated" tessellation in
//! `synth` and the remesher's fallback density in `remesh::density`): quadric error metrics
//! (Garland and Heckbert 1997), the sum of squared distances to a set of planes as one
//! symmetric 4x4 form, and the vertex ring that the link condition reads.

use glam::{DMat3, DVec3};

/// A symmetric 4x4 quadric as its 3x3 block, its linear part and its constant.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Quadric {
    a: DMat3,
    b: DVec3,
    c: f64,
}

impl Quadric {
    /// The squared distance to the plane through `p` with unit normal `n`, times `w`.
    pub(crate) fn plane(n: DVec3, p: DVec3, w: f64) -> Quadric {
        let d = -n.dot(p);
        Quadric {
            a: DMat3::from_cols(n * n.x, n * n.y, n * n.z) * w,
            b: n * d * w,
            c: d * d * w,
        }
    }

    /// The sum of both quadrics (the planes of both).
    pub(crate) fn add(&self, o: &Quadric) -> Quadric {
        Quadric {
            a: self.a + o.a,
            b: self.b + o.b,
            c: self.c + o.c,
        }
    }

    /// The weighted sum of squared distances of `x` to the planes (never negative: rounding
    /// can take the form a little below 0).
    pub(crate) fn error(&self, x: DVec3) -> f64 {
        (x.dot(self.a * x) + 2.0 * self.b.dot(x) + self.c).max(0.0)
    }

    /// The best position for a collapse of `p`-`q`: the quadric's minimum when it is well
    /// conditioned and near the edge, else the best of the ends and the midpoint.
    pub(crate) fn best(&self, p: DVec3, q: DVec3) -> (DVec3, f64) {
        let mut candidates = vec![p, q, (p + q) * 0.5];
        if self.a.determinant().abs() > 1e-12 {
            let x = self.a.inverse() * -self.b;
            if x.is_finite() && x.distance(0.5 * (p + q)) < p.distance(q) {
                candidates.push(x);
            }
        }
        candidates
            .into_iter()
            .map(|x| (x, self.error(x)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((p, 0.0))
    }
}

/// The vertices sharing a face with `v`, ascending (`faces_of[v]`: the faces around `v`),
/// into `out` (cleared first).
pub(crate) fn ring(faces_of: &[Vec<u32>], tris: &[[u32; 3]], v: usize, out: &mut Vec<u32>) {
    out.clear();
    out.extend(
        faces_of[v]
            .iter()
            .flat_map(|&f| tris[f as usize])
            .filter(|&w| w as usize != v),
    );
    out.sort_unstable();
    out.dedup();
}
