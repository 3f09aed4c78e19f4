//! Principal-curvature directions per face, for the curvature-aligned cross-field option
//! on organic shapes (TopGen Section 4.3 uses the field to follow the shape; the
//! curvature-aligned smooth field is Knöppel et al. 2013, Section 6, "principal curvature
//! alignment"). The shape operator of each face is fitted, in the face frame, to the change
//! of the (area-weighted) vertex normals along its three edges (Rusinkiewicz 2004, least
//! squares on the 2×2 symmetric operator).

use super::{Complex, Frame};
use crate::mesh::TriMesh;

/// The principal-direction target of one face: the 4-RoSy value e^{4iφ} of the principal
/// frame and how much to trust it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvatureTarget {
    /// e^{4iφ}, φ = a principal direction's angle in the face frame (both principal
    /// directions give the same cross).
    pub rosy: Complex,
    /// Confidence in [0, 1]: high where the two principal curvatures differ a lot
    /// relative to their size (cylinder-like), near zero at umbilics (sphere, plane).
    pub confidence: f64,
}

/// Confidences below this are set to zero, so nearly umbilic regions (where the
/// direction is noise) do not pull the field at all.
const MIN_CONFIDENCE: f64 = 1e-2;

/// The principal-direction target of every face of `mesh`, with `frames` from
/// [`super::frames`]. `diagonal` is the bounding-box diagonal: an anisotropy |k1 − k2| of
/// about 1/diagonal or less counts as flat and fades the confidence out. Degenerate faces
/// get confidence 0.
pub fn curvature_targets(mesh: &TriMesh, frames: &[Frame], diagonal: f64) -> Vec<CurvatureTarget> {
    let normals = mesh.vertex_normals();
    let diagonal = if diagonal > 0.0 { diagonal } else { 1.0 };
    mesh.triangles
        .iter()
        .zip(frames)
        .map(|(t, fr)| {
            let p = t.map(|v| mesh.positions[v as usize].as_dvec3());
            let n = t.map(|v| normals[v as usize].as_dvec3());
            // Normal equations of min Σ |S x_i − y_i|², S = [[a, b], [b, c]].
            let mut m = [[0.0f64; 3]; 3];
            let mut r = [0.0f64; 3];
            for i in 0..3 {
                let j = (i + 1) % 3;
                let x = fr.to_local(p[j] - p[i]);
                let y = fr.to_local(n[j] - n[i]);
                // S x = (a x1 + b x2, b x1 + c x2): rows of the design matrix.
                let rows = [([x.re, x.im, 0.0], y.re), ([0.0, x.re, x.im], y.im)];
                for (row, rhs) in rows {
                    for a in 0..3 {
                        r[a] += row[a] * rhs;
                        for b in 0..3 {
                            m[a][b] += row[a] * row[b];
                        }
                    }
                }
            }
            let Some([a, b, c]) = solve3(m, r) else {
                return CurvatureTarget {
                    rosy: Complex::ONE,
                    confidence: 0.0,
                };
            };
            // The eigenvector angle φ of S satisfies e^{2iφ} ∝ (a − c) + 2ib.
            let w = Complex::new(a - c, 2.0 * b);
            let aniso = w.abs();
            let Some(u) = w.normalized(1e-12 / diagonal) else {
                return CurvatureTarget {
                    rosy: Complex::ONE,
                    confidence: 0.0,
                };
            };
            let ratio = aniso / aniso.max((a + c).abs());
            let confidence = ratio * ratio * (1.0 - (-aniso * diagonal).exp());
            CurvatureTarget {
                rosy: u * u,
                confidence: if confidence.is_finite() && confidence >= MIN_CONFIDENCE {
                    confidence
                } else {
                    0.0
                },
            }
        })
        .collect()
}

/// Solves the symmetric 3×3 system `m x = r` by Cramer's rule; `None` when it is singular
/// relative to its scale.
fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&m);
    let scale = m.iter().flatten().map(|x| x.abs()).fold(0.0, f64::max);
    if !d.is_finite() || d.abs() <= 1e-12 * scale * scale * scale || scale == 0.0 {
        return None;
    }
    let mut x = [0.0; 3];
    for (k, xk) in x.iter_mut().enumerate() {
        let mut mk = m;
        for i in 0..3 {
            mk[i][k] = r[i];
        }
        *xk = det(&mk) / d;
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{frames, rosy_angle, rosy_distance};
    use crate::mesh::shapes;

    #[test]
    fn cylinder_principal_directions_follow_the_axis() {
        let m = shapes::cylinder(48, 12, 2.0, false);
        let fr = frames(&m);
        let t = curvature_targets(&m, &fr, 3.0);
        // Rim vertices see faces on one side only, so their normals tilt: skip their faces.
        for (f, ct) in t.iter().enumerate() {
            if m.corners(f).iter().any(|p| p.z.abs() > 0.9) {
                continue;
            }
            assert!(ct.confidence > 0.5, "face {f}: {}", ct.confidence);
            let axis = fr[f].angle_of(glam::Vec3::Z);
            let err = rosy_distance(rosy_angle(ct.rosy), axis);
            assert!(
                err < 3f64.to_radians(),
                "face {f}: {}° {ct:?}",
                err.to_degrees()
            );
        }
    }

    #[test]
    fn sphere_and_plane_have_no_confident_direction() {
        for m in [shapes::sphere(3), shapes::plane(6)] {
            let fr = frames(&m);
            let mean: f64 = curvature_targets(&m, &fr, 2.0)
                .iter()
                .map(|c| c.confidence)
                .sum::<f64>()
                / m.triangle_count() as f64;
            assert!(mean < 0.05, "{mean}");
        }
    }
}
