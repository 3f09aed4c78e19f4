//! A procedural shape with known structure: its signed distance function, its exact
//! structure curves, its parametric cross-field and, where it has one, its parametric grid
//! (issue 6 item 1). Shapes live in a canonical frame; a random [`Pose`] places them.

use glam::{Quat, Vec3};

use crate::mesh::{Aabb, TriMesh};
use crate::rng::Rng;

/// Signed distance (negative inside) at a point of the canonical frame. Exact or a
/// Lipschitz bound; only its zero set and its sign must be exact.
pub(crate) type Sdf = Box<dyn Fn(Vec3) -> f32>;
/// The cross-field: a unit tangent direction at a point with a given unit surface normal
/// (one of the four directions of the cross), both in the canonical frame.
pub(crate) type CrossField = Box<dyn Fn(Vec3, Vec3) -> Vec3>;
/// The parametric grid at target edge length `h`, `stretch` times longer along one of the
/// grid directions (1 = isotropic), in the canonical frame.
pub(crate) type Grid = Box<dyn Fn(f32, f32) -> TriMesh>;

/// A shape of a family, in its canonical frame.
pub(crate) struct Shape {
    /// The signed distance function.
    pub sdf: Sdf,
    /// The parametric cross-field.
    pub field: CrossField,
    /// The exact structure curves as polylines; curves that meet share end points.
    pub curves: Vec<Vec<Vec3>>,
    /// A box around the surface.
    pub bounds: Aabb,
    /// The parametric grid, when the family has one.
    pub grid: Option<Grid>,
    /// Whether the surface has an open boundary (only grids can be open).
    pub open: bool,
}

impl Shape {
    /// The gradient of the SDF by central differences with step `eps` (unnormalised).
    pub fn gradient(&self, p: Vec3, eps: f32) -> Vec3 {
        let d = |e: Vec3| (self.sdf)(p + e) - (self.sdf)(p - e);
        Vec3::new(d(Vec3::X * eps), d(Vec3::Y * eps), d(Vec3::Z * eps)) / (2.0 * eps)
    }

    /// `p` moved onto the zero set along the SDF gradient (a few Newton steps).
    pub fn project(&self, mut p: Vec3, eps: f32) -> Vec3 {
        for _ in 0..4 {
            let g = self.gradient(p, eps);
            let g2 = g.length_squared();
            if g2 < 1e-12 {
                break;
            }
            let d = (self.sdf)(p);
            p -= g * (d / g2);
            if d.abs() < 1e-6 * eps {
                break;
            }
        }
        p
    }
}

/// A rigid motion with a uniform scale: world = rotation * (scale * canonical) + offset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pose {
    rotation: Quat,
    scale: f32,
    offset: Vec3,
}

impl Pose {
    /// A uniformly random rotation, a log-uniform scale in [0.3, 3] and an offset in
    /// [-2, 2]^3.
    pub fn random(rng: &mut Rng) -> Pose {
        // Shoemake's uniform random unit quaternion.
        let (u1, u2, u3) = (rng.next_f32(), rng.next_f32(), rng.next_f32());
        let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
        let t = std::f32::consts::TAU;
        let rotation = Quat::from_xyzw(
            a * (t * u2).sin(),
            a * (t * u2).cos(),
            b * (t * u3).sin(),
            b * (t * u3).cos(),
        )
        .normalize();
        let scale = (0.3f32.ln() + (10f32).ln() * rng.next_f32()).exp();
        let offset = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 4.0 - 2.0;
        Pose {
            rotation,
            scale,
            offset,
        }
    }

    /// The scale factor.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// A canonical point in the world.
    pub fn apply(&self, p: Vec3) -> Vec3 {
        self.rotation * (p * self.scale) + self.offset
    }

    /// A world point in the canonical frame.
    pub fn invert(&self, q: Vec3) -> Vec3 {
        self.rotation.inverse() * (q - self.offset) / self.scale
    }

    /// A canonical direction in the world.
    pub fn rotate(&self, v: Vec3) -> Vec3 {
        self.rotation * v
    }

    /// A world direction in the canonical frame.
    pub fn unrotate(&self, v: Vec3) -> Vec3 {
        self.rotation.inverse() * v
    }

    /// The box around the corners of canonical box `b` in the world.
    pub fn bounds(&self, b: &Aabb) -> Aabb {
        let corners: Vec<Vec3> = (0..8)
            .map(|i| {
                self.apply(Vec3::new(
                    if i & 1 == 0 { b.min.x } else { b.max.x },
                    if i & 2 == 0 { b.min.y } else { b.max.y },
                    if i & 4 == 0 { b.min.z } else { b.max.z },
                ))
            })
            .collect();
        Aabb::of(&corners).unwrap_or(*b)
    }
}

/// `dir` projected onto the plane of unit normal `n` and normalised; `None` when `dir` is
/// (nearly) along `n`.
pub(crate) fn tangent(dir: Vec3, n: Vec3) -> Option<Vec3> {
    let t = dir - n * dir.dot(n);
    let l = t.length();
    (l > 1e-4).then(|| t / l)
}

/// The cross-field of a box-like shape: the coordinate axis most perpendicular to `n`,
/// projected onto the tangent plane (the cross of the axes on every face, fillet and bevel).
pub(crate) fn axes_field(n: Vec3) -> Vec3 {
    let a = n.abs();
    let axis = if a.x <= a.y && a.x <= a.z {
        Vec3::X
    } else if a.y <= a.z {
        Vec3::Y
    } else {
        Vec3::Z
    };
    tangent(axis, n).unwrap_or_else(|| n.any_orthonormal_vector())
}

/// The cross-field of a surface of revolution around the z axis through the origin: the
/// azimuthal direction (its partner is the meridian); the axes on the axis itself.
pub(crate) fn azimuth_field(p: Vec3, n: Vec3) -> Vec3 {
    let t = Vec3::new(-p.y, p.x, 0.0);
    if t.length() < 1e-5 {
        return axes_field(n);
    }
    tangent(t.normalize(), n).unwrap_or_else(|| axes_field(n))
}

/// A closed circle of radius `r` around the z axis at height `z`, `segments` long (the first
/// point repeated at the end).
pub(crate) fn circle(r: f32, z: f32, segments: usize) -> Vec<Vec3> {
    (0..=segments)
        .map(|i| {
            let a = std::f32::consts::TAU * (i % segments) as f32 / segments as f32;
            Vec3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}
