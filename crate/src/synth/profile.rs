//! Planar profiles of the extruded and revolved families: polylines whose vertices carry a
//! feature flag (a crease or a change of curvature, where a structure line starts), corner
//! rounding and chamfering, and signed distances to closed outlines.

use glam::Vec2;

/// A planar polyline; `feature[i]` marks vertex `i` as the foot of a structure line.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Profile {
    /// The vertices.
    pub points: Vec<Vec2>,
    /// One flag per vertex.
    pub feature: Vec<bool>,
    /// Whether the last vertex joins the first.
    pub closed: bool,
}

/// What becomes of a corner of a profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Corner {
    /// Kept sharp (a crease).
    Sharp,
    /// Replaced by a circular arc of this radius (two curvature changes, no crease).
    Round(f32),
    /// Cut by one straight segment starting this far from the corner (two creases).
    Chamfer(f32),
}

impl Profile {
    /// A polyline whose vertices are all features (every corner is a crease).
    pub fn polygon(points: Vec<Vec2>, closed: bool) -> Profile {
        let feature = vec![true; points.len()];
        Profile {
            points,
            feature,
            closed,
        }
    }

    /// A closed circle of `segments` vertices, without features (a smooth loop).
    pub fn circle(center: Vec2, radius: f32, segments: usize) -> Profile {
        let points = (0..segments)
            .map(|i| {
                let a = std::f32::consts::TAU * i as f32 / segments as f32;
                center + Vec2::new(a.cos(), a.sin()) * radius
            })
            .collect();
        Profile {
            points,
            feature: vec![false; segments],
            closed: true,
        }
    }

    /// Each vertex `i` replaced as `corner(i)` says (the end points of an open polyline are
    /// kept as they are); the tangent points of arcs and chamfers become features.
    pub fn soften(&self, corner: impl Fn(usize) -> Corner) -> Profile {
        let n = self.points.len();
        let mut out = Profile {
            closed: self.closed,
            ..Profile::default()
        };
        for i in 0..n {
            let end = !self.closed && (i == 0 || i + 1 == n);
            let v = self.points[i];
            let kind = if end { Corner::Sharp } else { corner(i) };
            let (prev, next) = (self.points[(i + n - 1) % n], self.points[(i + 1) % n]);
            let (e1, e2) = (
                (prev - v).normalize_or_zero(),
                (next - v).normalize_or_zero(),
            );
            let cos = e1.dot(e2).clamp(-1.0, 1.0);
            let phi = cos.acos();
            let room = 0.45 * (prev - v).length().min((next - v).length());
            let straight = !(1e-3..=std::f32::consts::PI - 1e-3).contains(&phi);
            match kind {
                Corner::Round(r) if !straight && r > 0.0 => {
                    let t = (r / (phi / 2.0).tan()).min(room);
                    let r = t * (phi / 2.0).tan();
                    let c = v + (e1 + e2).normalize() * (r / (phi / 2.0).sin());
                    let (p1, p2) = (v + e1 * t, v + e2 * t);
                    let (a1, a2) = (p1 - c, p2 - c);
                    let sweep = a1.angle_to(a2);
                    let steps = ((sweep.abs() / 0.2).ceil() as usize).max(2);
                    for s in 0..=steps {
                        let a = Vec2::from_angle(sweep * s as f32 / steps as f32).rotate(a1);
                        out.points.push(c + a);
                        out.feature.push(s == 0 || s == steps);
                    }
                }
                Corner::Chamfer(d) if !straight && d > 0.0 => {
                    let d = d.min(room);
                    out.points.extend([v + e1 * d, v + e2 * d]);
                    out.feature.extend([true, true]);
                }
                _ => {
                    out.points.push(v);
                    out.feature.push(self.feature[i]);
                }
            }
        }
        out
    }

    /// The segments of the polyline (with the closing one when closed).
    pub fn segments(&self) -> impl Iterator<Item = (Vec2, Vec2)> + '_ {
        let n = self.points.len();
        let count = if self.closed { n } else { n.saturating_sub(1) };
        (0..count).map(move |i| (self.points[i], self.points[(i + 1) % n]))
    }

    /// The polyline reflected across the y axis (x -> -x), in reverse order.
    pub fn mirrored(&self) -> Profile {
        Profile {
            points: self
                .points
                .iter()
                .rev()
                .map(|p| Vec2::new(-p.x, p.y))
                .collect(),
            feature: self.feature.iter().rev().copied().collect(),
            closed: self.closed,
        }
    }
}

/// Distance from `p` to segment `a`-`b`.
pub(crate) fn segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-20)).clamp(0.0, 1.0);
    (p - a - ab * t).length()
}

/// Signed distance to the region bounded by closed `loops` (even-odd: holes are loops
/// inside the outer one), negative inside.
pub(crate) fn region_sdf(loops: &[Profile], p: Vec2) -> f32 {
    let mut d = f32::MAX;
    let mut inside = false;
    for l in loops {
        for (a, b) in l.segments() {
            d = d.min(segment_distance(p, a, b));
            if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
                inside = !inside;
            }
        }
    }
    if inside {
        -d
    } else {
        d
    }
}

/// Twice the signed area of a closed polyline (positive when counter-clockwise).
pub(crate) fn signed_area(points: &[Vec2]) -> f32 {
    let n = points.len();
    (0..n)
        .map(|i| points[i].perp_dot(points[(i + 1) % n]))
        .sum()
}
