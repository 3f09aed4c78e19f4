//! The shape families of issue 6 item 1, each with its SDF, exact structure curves
//! (creases, fillet and bevel boundaries, rims, open boundaries), parametric cross-field
//! and, where it has one, parametric grid. Random parameters come from the caller's
//! generator, so a shape is fixed by the sample's seed.

use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, TAU};

use glam::{Vec2, Vec3};

use super::profile::{region_sdf, signed_area, Corner, Profile};
use super::shape::{axes_field, azimuth_field, circle, tangent, Shape};
use super::triangulate::triangulate;
use super::Family;
use crate::mesh::{weld, Aabb, TriMesh};
use crate::rng::Rng;

/// Points on circles and arcs of the exact curves, per full turn.
const CIRCLE_SEGMENTS: usize = 192;

/// Whether `family` has a parametric grid (the `Clean` tessellation).
pub(crate) fn has_grid(family: Family) -> bool {
    matches!(
        family,
        Family::Box
            | Family::BevelledBox
            | Family::FilletedBox
            | Family::ChamferedBox
            | Family::Cylinder
            | Family::Cone
            | Family::Capsule
            | Family::Revolved
            | Family::Torus
            | Family::Extrusion
            | Family::Gear
    )
}

/// A random shape of `family`; `grid_based` says whether it will be tessellated from its
/// grid (only then may it be open, like a tube).
pub(crate) fn build(family: Family, grid_based: bool, rng: &mut Rng) -> Shape {
    match family {
        Family::Box => rounded_box(EdgeProfile::Sharp, rng),
        Family::FilletedBox => rounded_box(EdgeProfile::Round, rng),
        Family::ChamferedBox => rounded_box(EdgeProfile::Facets(1), rng),
        Family::BevelledBox => rounded_box(EdgeProfile::Facets(2 + rng.below(2)), rng),
        Family::Cylinder => cylinder(grid_based, rng),
        Family::Cone => cone(rng),
        Family::Capsule => capsule(rng),
        Family::Revolved => revolved(rng),
        Family::Torus => torus(rng),
        Family::Extrusion => extrusion(rng),
        Family::Bracket => bracket(rng),
        Family::Gear => gear(rng),
        Family::SdfUnion => plate(rng),
        Family::Blob => blob(rng),
    }
}

fn uniform(rng: &mut Rng, lo: f32, hi: f32) -> f32 {
    lo + (hi - lo) * rng.next_f32()
}

// ---------------------------------------------------------------------------------------
// Boxes: the Minkowski sum of an inner box and a ball (round), a polytope (bevels) or a point.

/// The cross-section of a box's edges.
#[derive(Debug, Clone, Copy, PartialEq)]
enum EdgeProfile {
    /// Sharp edges.
    Sharp,
    /// Circular fillets.
    Round,
    /// `k` flat bevel facets (k = 1: a chamfer), dihedral 90/(k+1) degrees each.
    Facets(usize),
}

/// The bevel normals of a `k`-facet profile in a coordinate plane, the two axes included.
fn facet_normals(k: usize) -> Vec<Vec2> {
    (0..=k + 1)
        .map(|j| Vec2::from_angle(FRAC_PI_2 * j as f32 / (k + 1) as f32))
        .collect()
}

/// The vertices of a `k`-facet profile (tangent to the unit circle), from the x axis round.
fn facet_vertices(k: usize) -> Vec<Vec2> {
    let half = FRAC_PI_4 / (k + 1) as f32;
    (0..=k)
        .map(|j| Vec2::from_angle(half * (2 * j + 1) as f32) / half.cos())
        .collect()
}

/// The 3D normals (positive octant) of the facets of the unit "ball" of a `k`-facet bevel.
fn facet_normals_3d(k: usize) -> Vec<Vec3> {
    let mut out = vec![Vec3::X, Vec3::Y, Vec3::Z];
    for axis in 0..3 {
        let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
        for n in &facet_normals(k)[1..=k] {
            let mut v = Vec3::ZERO;
            v[i] = n.x;
            v[j] = n.y;
            out.push(v);
        }
    }
    out
}

/// The edges of the polytope {d >= 0, n . d <= 1 for all `normals`} that do not lie in a
/// coordinate plane (the corner creases of a bevelled box), as segments.
fn polytope_edges(normals: &[Vec3]) -> Vec<[Vec3; 2]> {
    let mut out: Vec<[Vec3; 2]> = Vec::new();
    for a in 0..normals.len() {
        for b in a + 1..normals.len() {
            let (na, nb) = (normals[a], normals[b]);
            let u = na.cross(nb);
            if u.length() < 1e-5 {
                continue;
            }
            let m = glam::Mat3::from_cols(na, nb, u).transpose();
            if m.determinant().abs() < 1e-9 {
                continue;
            }
            let x0 = m.inverse() * Vec3::new(1.0, 1.0, 0.0);
            let (mut lo, mut hi) = (f32::MIN, f32::MAX);
            let mut clip = |n: Vec3, limit: f32| {
                // n . (x0 + t u) <= limit
                let (s, r) = (n.dot(u), limit - n.dot(x0));
                if s.abs() < 1e-9 {
                    if r < -1e-6 {
                        lo = f32::MAX;
                    }
                } else if s > 0.0 {
                    hi = hi.min(r / s);
                } else {
                    lo = lo.max(r / s);
                }
            };
            for (c, n) in normals.iter().enumerate() {
                if c != a && c != b {
                    clip(*n, 1.0);
                }
            }
            for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
                clip(-axis, 0.0);
            }
            if hi - lo > 1e-4 {
                let seg = [x0 + u * lo, x0 + u * hi];
                let dup = out.iter().any(|s| {
                    (s[0].distance(seg[0]) < 1e-4 && s[1].distance(seg[1]) < 1e-4)
                        || (s[0].distance(seg[1]) < 1e-4 && s[1].distance(seg[0]) < 1e-4)
                });
                if !dup {
                    out.push(seg);
                }
            }
        }
    }
    out
}

/// The norm whose unit ball is the edge profile's ball, on the positive octant.
fn profile_norm(profile: EdgeProfile, normals: &[Vec3], d: Vec3) -> f32 {
    match profile {
        EdgeProfile::Sharp => d.max_element(),
        EdgeProfile::Round => d.length(),
        EdgeProfile::Facets(_) => normals.iter().map(|n| n.dot(d)).fold(0.0, f32::max),
    }
}

/// A box of random proportions whose edges have `profile`, radius 15-45% of its thinnest
/// side.
fn rounded_box(profile: EdgeProfile, rng: &mut Rng) -> Shape {
    let half = Vec3::new(
        uniform(rng, 0.3, 1.0),
        uniform(rng, 0.3, 1.0),
        uniform(rng, 0.3, 1.0),
    );
    let r = match profile {
        EdgeProfile::Sharp => 0.0,
        _ => half.min_element() * uniform(rng, 0.15, 0.45),
    };
    let inner = half - Vec3::splat(r);
    let normals = match profile {
        EdgeProfile::Facets(k) => facet_normals_3d(k),
        _ => Vec::new(),
    };
    let sdf_normals = normals.clone();
    let sdf = move |p: Vec3| {
        let q = p.abs() - inner;
        if q.max_element() <= 0.0 {
            q.max_element() - r
        } else {
            profile_norm(profile, &sdf_normals, q.max(Vec3::ZERO)) - r
        }
    };
    let curves = box_curves(profile, half, r, &normals);
    let grid_normals = normals;
    let grid = move |h: f32, stretch: f32| {
        let coords: [Vec<f32>; 3] = std::array::from_fn(|axis| {
            let h = if axis == 0 { h * stretch } else { h };
            box_coordinates(profile, half[axis], r, h)
        });
        let mut m = box_grid(&coords);
        if r > 0.0 {
            for p in &mut m.positions {
                let core = p.clamp(-inner, inner);
                let d = *p - core;
                let n = profile_norm(profile, &grid_normals, d.abs());
                if n > 0.0 {
                    *p = core + d * (r / n);
                }
            }
        }
        m
    };
    Shape {
        sdf: Box::new(sdf),
        field: Box::new(|_, n| axes_field(n)),
        curves,
        bounds: Aabb {
            min: -half,
            max: half,
        },
        grid: Some(Box::new(grid)),
        open: false,
    }
}

/// The grid coordinates along one axis of a box of half size `half` with edge radius `r`:
/// uniform on the flat part, and on the edge zones at the tangents of the profile's
/// vertices (so creases and fillet boundaries fall on grid lines), about `h` apart.
fn box_coordinates(profile: EdgeProfile, half: f32, r: f32, h: f32) -> Vec<f32> {
    let inner = half - r;
    let flat = ((2.0 * inner / h).round() as usize).max(1);
    let mut zone = vec![0.0f32];
    if r > 0.0 {
        let mut breaks: Vec<f32> = match profile {
            EdgeProfile::Facets(k) => facet_vertices(k)
                .iter()
                .map(|v| v.y.atan2(v.x))
                .filter(|a| *a < FRAC_PI_4 - 1e-4)
                .collect(),
            _ => Vec::new(),
        };
        breaks.push(FRAC_PI_4);
        let mut from = 0.0f32;
        for to in breaks {
            let steps = ((r * (to - from) / h).ceil() as usize).max(1);
            for s in 1..=steps {
                zone.push((from + (to - from) * s as f32 / steps as f32).tan());
            }
            from = to;
        }
    }
    let mut out: Vec<f32> = zone.iter().rev().map(|t| -(inner + r * t)).collect();
    for s in 1..flat {
        out.push(-inner + 2.0 * inner * s as f32 / flat as f32);
    }
    out.extend(zone.iter().map(|t| inner + r * t));
    out[0] = -half;
    let last = out.len() - 1;
    out[last] = half;
    out
}

/// The surface of the box spanned by `coords` (per axis, ascending): a grid of two
/// triangles per cell on each side, outward, welded.
fn box_grid(coords: &[Vec<f32>; 3]) -> TriMesh {
    let mut pos = Vec::new();
    let mut tris = Vec::new();
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [0, 1] {
            let c = if side == 0 {
                coords[axis][0]
            } else {
                coords[axis][coords[axis].len() - 1]
            };
            let base = pos.len() as u32;
            let (nu, nv) = (coords[u].len(), coords[v].len());
            for j in 0..nv {
                for i in 0..nu {
                    let mut p = Vec3::ZERO;
                    p[axis] = c;
                    p[u] = coords[u][i];
                    p[v] = coords[v][j];
                    pos.push(p);
                }
            }
            let id = |i: usize, j: usize| base + (j * nu + i) as u32;
            for j in 0..nv - 1 {
                for i in 0..nu - 1 {
                    let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
                    if side == 1 {
                        tris.extend([[a, b, c], [a, c, d]]);
                    } else {
                        tris.extend([[a, c, b], [a, d, c]]);
                    }
                }
            }
        }
    }
    welded(pos, tris, 1e-6)
}

fn welded(pos: Vec<Vec3>, tris: Vec<[u32; 3]>, tolerance: f32) -> TriMesh {
    let (positions, map) = weld(&pos, &tris, tolerance);
    TriMesh {
        positions,
        triangles: tris.iter().map(|t| t.map(|v| map[v as usize])).collect(),
    }
}

/// The exact structure curves of a box with edge `profile`: the lines along every edge at
/// the profile's vertices (creases or fillet boundaries) and the curves of the corners.
fn box_curves(profile: EdgeProfile, half: Vec3, r: f32, normals: &[Vec3]) -> Vec<Vec<Vec3>> {
    let inner = half - Vec3::splat(r);
    let vertices: Vec<Vec2> = match profile {
        EdgeProfile::Sharp => vec![Vec2::ONE],
        EdgeProfile::Round => vec![Vec2::X, Vec2::Y],
        EdgeProfile::Facets(k) => facet_vertices(k),
    };
    let mut curves = Vec::new();
    for k in 0..3 {
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        for (si, sj) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            for v in &vertices {
                let mut a = Vec3::ZERO;
                a[i] = si * (inner[i] + r * v.x);
                a[j] = sj * (inner[j] + r * v.y);
                let mut b = a;
                a[k] = -inner[k];
                b[k] = inner[k];
                curves.push(vec![a, b]);
            }
        }
    }
    let corner_pieces: Vec<Vec<Vec3>> = match profile {
        EdgeProfile::Sharp => Vec::new(),
        EdgeProfile::Round => (0..3)
            .map(|k| {
                let (i, j) = ((k + 1) % 3, (k + 2) % 3);
                let steps = CIRCLE_SEGMENTS / 4;
                (0..=steps)
                    .map(|s| {
                        let a = FRAC_PI_2 * s as f32 / steps as f32;
                        let mut p = Vec3::ZERO;
                        p[i] = a.cos();
                        p[j] = a.sin();
                        p
                    })
                    .collect()
            })
            .collect(),
        EdgeProfile::Facets(_) => polytope_edges(normals)
            .into_iter()
            .map(|s| s.to_vec())
            .collect(),
    };
    for corner in 0..8 {
        let s = Vec3::new(
            if corner & 1 == 0 { 1.0 } else { -1.0 },
            if corner & 2 == 0 { 1.0 } else { -1.0 },
            if corner & 4 == 0 { 1.0 } else { -1.0 },
        );
        for piece in &corner_pieces {
            curves.push(piece.iter().map(|d| s * (inner + *d * r)).collect());
        }
    }
    curves
}

// ---------------------------------------------------------------------------------------
// Surfaces of revolution around the z axis: a profile in the (radius, z) half plane.

/// A random corner treatment: sharp, or rounded or chamfered by up to `size`.
fn random_corner(rng: &mut Rng, size: f32) -> Corner {
    match rng.below(3) {
        0 => Corner::Sharp,
        1 => Corner::Round(size * uniform(rng, 0.3, 1.0)),
        _ => Corner::Chamfer(size * uniform(rng, 0.3, 1.0)),
    }
}

/// The surface of revolution of `profile` (x = radius >= 0, y = z), which runs from the axis
/// up to the axis (a closed solid) or between two rims (an open tube) or is a closed loop
/// off the axis (a torus-like solid).
fn revolution(profile: Profile, open: bool) -> Shape {
    let solid = if profile.closed {
        vec![profile.clone()]
    } else {
        let mut outline = profile.clone();
        let m = profile.mirrored();
        outline.points.extend(m.points);
        outline.feature.extend(m.feature);
        outline.closed = true;
        vec![outline]
    };
    let extent = profile
        .points
        .iter()
        .fold((0.0f32, f32::MAX, f32::MIN), |(r, lo, hi), p| {
            (r.max(p.x), lo.min(p.y), hi.max(p.y))
        });
    let mut curves = Vec::new();
    for (p, f) in profile.points.iter().zip(&profile.feature) {
        if *f && p.x > 1e-4 {
            curves.push(circle(p.x, p.y, CIRCLE_SEGMENTS));
        }
    }
    let grid_profile = profile.clone();
    Shape {
        sdf: Box::new(move |p: Vec3| region_sdf(&solid, Vec2::new(p.truncate().length(), p.z))),
        field: Box::new(azimuth_field),
        curves,
        bounds: Aabb {
            min: Vec3::new(-extent.0, -extent.0, extent.1),
            max: Vec3::new(extent.0, extent.0, extent.2),
        },
        grid: Some(Box::new(move |h, stretch| {
            revolution_grid(&grid_profile, h, h * stretch)
        })),
        open,
    }
}

/// The grid of a surface of revolution: the profile resampled about `h_profile` apart,
/// `2 pi r / h_around` segments around; profile ends on the axis become poles (fans).
fn revolution_grid(profile: &Profile, h_profile: f32, h_around: f32) -> TriMesh {
    let mut pts: Vec<Vec2> = Vec::new();
    for (a, b) in profile.segments() {
        let steps = (((b - a).length() / h_profile).ceil() as usize).max(1);
        for s in 0..steps {
            pts.push(a.lerp(b, s as f32 / steps as f32));
        }
    }
    if !profile.closed {
        pts.push(profile.points[profile.points.len() - 1]);
    }
    let rmax = pts.iter().map(|p| p.x).fold(0.0, f32::max);
    let m = ((TAU * rmax / h_around).round() as usize).max(8);
    let mut pos = Vec::new();
    let mut ring = Vec::with_capacity(pts.len());
    for p in &pts {
        if p.x < 1e-6 {
            ring.push(vec![pos.len() as u32; m]);
            pos.push(Vec3::new(0.0, 0.0, p.y));
        } else {
            let base = pos.len() as u32;
            ring.push((0..m as u32).map(|j| base + j).collect());
            for j in 0..m {
                let a = TAU * j as f32 / m as f32;
                pos.push(Vec3::new(p.x * a.cos(), p.x * a.sin(), p.y));
            }
        }
    }
    let rows = if profile.closed {
        pts.len()
    } else {
        pts.len() - 1
    };
    let mut tris = Vec::new();
    for i in 0..rows {
        let (r0, r1) = (&ring[i], &ring[(i + 1) % pts.len()]);
        for j in 0..m {
            let k = (j + 1) % m;
            let (a, b, c, d) = (r0[j], r0[k], r1[k], r1[j]);
            for t in [[a, b, c], [a, c, d]] {
                if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
                    tris.push(t);
                }
            }
        }
    }
    TriMesh {
        positions: pos,
        triangles: tris,
    }
}

/// A cylinder of random proportions with sharp, round or chamfered rims; a quarter of the
/// grid-based ones are open tubes (two open boundaries).
fn cylinder(grid_based: bool, rng: &mut Rng) -> Shape {
    let (r, h) = (uniform(rng, 0.3, 1.0), uniform(rng, 0.3, 1.2));
    if grid_based && rng.next_f32() < 0.25 {
        let tube = Profile::polygon(vec![Vec2::new(r, -h), Vec2::new(r, h)], false);
        return revolution(tube, true);
    }
    let corner = random_corner(rng, 0.3 * r.min(h));
    let p = Profile::polygon(
        vec![
            Vec2::new(0.0, -h),
            Vec2::new(r, -h),
            Vec2::new(r, h),
            Vec2::new(0.0, h),
        ],
        false,
    )
    .soften(|_| corner);
    revolution(p, false)
}

/// A cone, with an apex or truncated, its base rim sharp or rounded.
fn cone(rng: &mut Rng) -> Shape {
    let (r, h) = (uniform(rng, 0.4, 1.0), uniform(rng, 0.4, 1.2));
    let mut pts = vec![Vec2::new(0.0, -h), Vec2::new(r, -h)];
    if rng.next_f32() < 0.6 {
        pts.push(Vec2::new(r * uniform(rng, 0.1, 0.7), h));
    }
    pts.push(Vec2::new(0.0, h));
    let corner = if rng.next_f32() < 0.5 {
        Corner::Sharp
    } else {
        Corner::Round(0.15 * r.min(h))
    };
    revolution(Profile::polygon(pts, false).soften(|_| corner), false)
}

/// A capsule: a cylinder with hemispherical ends (the seams are curvature changes).
fn capsule(rng: &mut Rng) -> Shape {
    let (r, h) = (uniform(rng, 0.3, 0.7), uniform(rng, 0.2, 1.0));
    let steps = CIRCLE_SEGMENTS / 8;
    let mut p = Profile::default();
    for s in 0..=steps {
        let a = -FRAC_PI_2 + FRAC_PI_2 * s as f32 / steps as f32;
        p.points.push(Vec2::new(r * a.cos(), -h + r * a.sin()));
        p.feature.push(s == steps);
    }
    for s in 0..=steps {
        let a = FRAC_PI_2 * s as f32 / steps as f32;
        p.points.push(Vec2::new(r * a.cos(), h + r * a.sin()));
        p.feature.push(s == 0);
    }
    p.points[0].x = 0.0;
    let last = p.points.len() - 1;
    p.points[last].x = 0.0;
    revolution(p, false)
}

/// A random profile revolved: a flat base, two to four random radii up the side, a flat
/// top, each corner sharp, rounded or chamfered.
fn revolved(rng: &mut Rng) -> Shape {
    let h = uniform(rng, 0.5, 1.2);
    let n = 2 + rng.below(3);
    let mut pts = vec![Vec2::new(0.0, -h)];
    for i in 0..n {
        let z = -h + 2.0 * h * i as f32 / (n - 1) as f32;
        pts.push(Vec2::new(uniform(rng, 0.25, 1.0), z));
    }
    pts.push(Vec2::new(0.0, h));
    let corners: Vec<Corner> = (0..pts.len()).map(|_| random_corner(rng, 0.12)).collect();
    revolution(Profile::polygon(pts, false).soften(|i| corners[i]), false)
}

/// A torus: smooth, no structure lines.
fn torus(rng: &mut Rng) -> Shape {
    let big = uniform(rng, 0.6, 1.0);
    let small = big * uniform(rng, 0.15, 0.45);
    let mut loop_ = Profile::circle(Vec2::new(big, 0.0), small, CIRCLE_SEGMENTS / 2);
    loop_.closed = true;
    let mut s = revolution(loop_, false);
    s.sdf = Box::new(move |p: Vec3| Vec2::new(p.truncate().length() - big, p.z).length() - small);
    s
}

// ---------------------------------------------------------------------------------------
// Extrusions along z: outlines with holes, a half height.

/// The cross-field of an extrusion: along the nearest outline segment (the wall's
/// horizontal direction, and on the caps the direction of the nearest wall).
fn outline_field(loops: &[Profile], p: Vec3, n: Vec3) -> Vec3 {
    let q = p.truncate();
    let mut best = (f32::MAX, Vec2::X);
    for l in loops {
        for (a, b) in l.segments() {
            let d = super::profile::segment_distance(q, a, b);
            if d < best.0 {
                best = (d, (b - a).normalize_or_zero());
            }
        }
    }
    tangent(best.1.extend(0.0), n).unwrap_or_else(|| axes_field(n))
}

/// An extrusion of `loops` (outer counter-clockwise, holes inside) between z = -h and h:
/// structure curves are the cap rims, split at feature vertices, and the vertical lines at
/// them.
fn extruded(loops: Vec<Profile>, h: f32) -> Shape {
    let mut curves = Vec::new();
    for l in &loops {
        let n = l.points.len();
        let feats: Vec<usize> = (0..n).filter(|&i| l.feature[i]).collect();
        for z in [-h, h] {
            let at = |i: usize| l.points[i % n].extend(z);
            if feats.is_empty() {
                curves.push((0..=n).map(at).collect());
            } else {
                for w in 0..feats.len() {
                    let (a, b) = (feats[w], feats[(w + 1) % feats.len()]);
                    let b = if b <= a { b + n } else { b };
                    curves.push((a..=b).map(at).collect());
                }
            }
        }
        for &i in &feats {
            curves.push(vec![l.points[i].extend(-h), l.points[i].extend(h)]);
        }
    }
    let (lo, hi) = loops[0]
        .points
        .iter()
        .fold((Vec2::MAX, Vec2::MIN), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    let sdf_loops = loops.clone();
    let grid_loops: Vec<Vec<Vec2>> = loops.iter().map(|l| l.points.clone()).collect();
    Shape {
        sdf: Box::new(move |p: Vec3| {
            let w = Vec2::new(region_sdf(&sdf_loops, p.truncate()), p.z.abs() - h);
            w.max_element().min(0.0) + w.max(Vec2::ZERO).length()
        }),
        field: Box::new(move |p, n| outline_field(&loops, p, n)),
        curves,
        bounds: Aabb {
            min: lo.extend(-h),
            max: hi.extend(h),
        },
        grid: Some(Box::new(move |spacing, stretch| {
            extrusion_grid(&grid_loops, h, spacing * stretch)
        })),
        open: false,
    }
}

/// The grid of an extrusion of `loops` between z = -h and h: walls of one quad per outline
/// segment across and `2 h / spacing` along z, caps triangulated from the outline's own
/// vertices (long thin triangles, as CAD exports make them).
fn extrusion_grid(loops: &[Vec<Vec2>], h: f32, spacing: f32) -> TriMesh {
    let nz = ((2.0 * h / spacing).round() as usize).max(1);
    let id = |g: usize, j: usize| (g * (nz + 1) + j) as u32;
    let mut positions = Vec::new();
    for p in loops.iter().flatten() {
        for j in 0..=nz {
            positions.push(p.extend(-h + 2.0 * h * j as f32 / nz as f32));
        }
    }
    let mut triangles = Vec::new();
    let mut base = 0;
    for l in loops {
        let n = l.len();
        for i in 0..n {
            let (g, k) = (base + i, base + (i + 1) % n);
            for j in 0..nz {
                let (a, b, c, d) = (id(g, j), id(k, j), id(k, j + 1), id(g, j + 1));
                triangles.extend([[a, b, c], [a, c, d]]);
            }
        }
        base += n;
    }
    for [a, b, c] in triangulate(loops) {
        triangles.push([id(a, nz), id(b, nz), id(c, nz)]);
        triangles.push([id(a, 0), id(c, 0), id(b, 0)]);
    }
    TriMesh {
        positions,
        triangles,
    }
}

/// A star-shaped random polygon (5 to 9 corners, each sharp, rounded or chamfered) with up
/// to two round or polygonal holes, extruded.
fn extrusion(rng: &mut Rng) -> Shape {
    let n = 5 + rng.below(5);
    let pts: Vec<Vec2> = (0..n)
        .map(|i| {
            let a = TAU * (i as f32 + uniform(rng, -0.25, 0.25)) / n as f32;
            Vec2::from_angle(a) * uniform(rng, 0.6, 1.0)
        })
        .collect();
    let corners: Vec<Corner> = (0..n).map(|_| random_corner(rng, 0.12)).collect();
    let outer = Profile::polygon(pts, true).soften(|i| corners[i]);
    let mut loops = vec![outer];
    for _ in 0..rng.below(3) {
        let c = Vec2::new(uniform(rng, -0.3, 0.3), uniform(rng, -0.3, 0.3));
        let room = -region_sdf(&loops, c);
        if room < 0.15 {
            continue;
        }
        let r = room * uniform(rng, 0.3, 0.6);
        let hole = if rng.next_f32() < 0.5 {
            Profile::circle(c, r, CIRCLE_SEGMENTS / 2)
        } else {
            let k = 3 + rng.below(4);
            let pts = (0..k)
                .map(|i| c + Vec2::from_angle(TAU * i as f32 / k as f32) * r)
                .collect();
            Profile::polygon(pts, true)
        };
        loops.push(reversed(hole));
    }
    extruded(loops, uniform(rng, 0.1, 0.6))
}

/// `p` in the opposite direction (holes run clockwise).
fn reversed(mut p: Profile) -> Profile {
    if signed_area(&p.points) > 0.0 {
        p.points.reverse();
        p.feature.reverse();
    }
    p
}

/// An L bracket: two arms, a filleted inner corner, outer corners sharp or rounded, and a
/// hole drilled through the thickness of each arm (an SDF difference; its rims are circles).
fn bracket(rng: &mut Rng) -> Shape {
    let (a, b, t) = (
        uniform(rng, 0.8, 1.6),
        uniform(rng, 0.8, 1.6),
        uniform(rng, 0.15, 0.3),
    );
    let pts = vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(a, 0.0),
        Vec2::new(a, t),
        Vec2::new(t, t),
        Vec2::new(t, b),
        Vec2::new(0.0, b),
    ];
    let inner = uniform(rng, 0.05, 0.2);
    let outer = random_corner(rng, 0.1);
    let outline = Profile::polygon(pts, true).soften(|i| match i {
        3 => Corner::Round(inner),
        1 | 2 | 4 | 5 => outer,
        _ => Corner::Sharp,
    });
    let w = uniform(rng, 0.3, 0.8);
    let base = extruded(vec![outline], w);
    // Hole centres half way along each arm's free length; axis across the arm's thickness.
    let holes: Vec<(Vec3, usize, f32)> = [
        (Vec3::new(0.5 * (a + t + inner), 0.0, 0.0), 1, a - t - inner),
        (Vec3::new(0.0, 0.5 * (b + t + inner), 0.0), 0, b - t - inner),
    ]
    .into_iter()
    .filter(|(_, _, free)| *free > 0.3)
    .map(|(c, axis, free)| (c, axis, (0.3 * free).min(0.6 * w)))
    .collect();
    let mut curves = base.curves;
    for (c, axis, r) in &holes {
        let (u, v) = if *axis == 1 {
            (Vec3::X, Vec3::Z)
        } else {
            (Vec3::Y, Vec3::Z)
        };
        for level in [0.0, t] {
            let mut centre = *c;
            centre[*axis] = level;
            curves.push(
                (0..=CIRCLE_SEGMENTS)
                    .map(|i| {
                        let ang = TAU * (i % CIRCLE_SEGMENTS) as f32 / CIRCLE_SEGMENTS as f32;
                        centre + (u * ang.cos() + v * ang.sin()) * *r
                    })
                    .collect(),
            );
        }
    }
    let radial = |p: Vec3, c: Vec3, axis: usize| {
        let mut d = p - c;
        d[axis] = 0.0;
        d
    };
    let (base_sdf, base_field) = (base.sdf, base.field);
    let sdf_holes = holes.clone();
    let sdf = move |p: Vec3| {
        sdf_holes.iter().fold(base_sdf(p), |d, (c, axis, r)| {
            d.max(r - radial(p, *c, *axis).length())
        })
    };
    let field = move |p: Vec3, n: Vec3| {
        for (c, axis, r) in &holes {
            let d = radial(p, *c, *axis);
            if d.length() < 1.8 * r {
                let mut along = Vec3::ZERO;
                along[*axis] = 1.0;
                if let Some(t) = tangent(along.cross(d).normalize_or_zero(), n) {
                    return t;
                }
            }
        }
        base_field(p, n)
    };
    let shift = Vec3::new(0.5 * a, 0.5 * b, 0.0);
    Shape {
        sdf: Box::new(move |p| sdf(p + shift)),
        field: Box::new(move |p, n| field(p + shift, n)),
        curves: curves
            .into_iter()
            .map(|c| c.into_iter().map(|p| p - shift).collect())
            .collect(),
        bounds: Aabb {
            min: base.bounds.min - shift,
            max: base.bounds.max - shift,
        },
        grid: None,
        open: false,
    }
}

/// A spur gear: 8 to 20 trapezoid teeth (sharp or with rounded tips) around a round bore.
fn gear(rng: &mut Rng) -> Shape {
    let teeth = 8 + rng.below(13);
    let ro = uniform(rng, 0.7, 1.0);
    let rr = ro * uniform(rng, 0.78, 0.88);
    let period = TAU / teeth as f32;
    let mut pts = Vec::new();
    for i in 0..teeth {
        let a = period * i as f32;
        for (f, r) in [(0.0, rr), (0.3, rr), (0.45, ro), (0.75, ro), (0.9, rr)] {
            pts.push(Vec2::from_angle(a + f * period) * r);
        }
    }
    let tip = if rng.next_f32() < 0.5 {
        Corner::Sharp
    } else {
        Corner::Round(0.15 * (ro - rr))
    };
    let outer = Profile::polygon(pts, true).soften(|i| match i % 5 {
        2 | 3 => tip,
        _ => Corner::Sharp,
    });
    let bore = reversed(Profile::circle(
        Vec2::ZERO,
        rr * uniform(rng, 0.2, 0.45),
        CIRCLE_SEGMENTS / 2,
    ));
    extruded(vec![outer, bore], uniform(rng, 0.1, 0.35))
}

// ---------------------------------------------------------------------------------------
// Constructive shapes: unions and differences of primitives, sharp or smooth.

/// Polynomial smooth minimum of blend width `k` (exactly `min` where |a - b| >= k).
fn smin(a: f32, b: f32, k: f32) -> f32 {
    if k <= 0.0 {
        return a.min(b);
    }
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// A rectangular plate with cylindrical bosses on top (sharp or smoothly blended unions)
/// and holes drilled through (differences). Bosses and holes keep clear of each other and
/// of the plate's edges, so every structure curve is an exact circle or line.
fn plate(rng: &mut Rng) -> Shape {
    let half = Vec3::new(
        uniform(rng, 0.6, 1.0),
        uniform(rng, 0.6, 1.0),
        uniform(rng, 0.12, 0.3),
    );
    let blend = if rng.next_f32() < 0.5 {
        0.0
    } else {
        uniform(rng, 0.03, 0.08)
    };
    let mut features: Vec<(Vec2, f32, bool)> = Vec::new();
    for _ in 0..1 + rng.below(4) {
        let r = uniform(rng, 0.08, 0.22);
        let margin = r + blend + 0.08;
        if half.x <= margin || half.y <= margin {
            continue;
        }
        let c = Vec2::new(
            uniform(rng, -half.x + margin, half.x - margin),
            uniform(rng, -half.y + margin, half.y - margin),
        );
        if features
            .iter()
            .all(|(o, s, _)| o.distance(c) > r + s + 2.0 * blend + 0.1)
        {
            features.push((c, r, rng.next_f32() < 0.6));
        }
    }
    let heights: Vec<f32> = features.iter().map(|_| uniform(rng, 0.15, 0.5)).collect();
    let mut curves = box_curves(EdgeProfile::Sharp, half, 0.0, &[]);
    let place = |c: Vec2, r: f32, z: f32| -> Vec<Vec3> {
        circle(r, z, CIRCLE_SEGMENTS)
            .into_iter()
            .map(|p| p + c.extend(0.0))
            .collect()
    };
    let mut top = half.z;
    for ((c, r, boss), height) in features.iter().zip(&heights) {
        if *boss {
            curves.push(place(*c, *r, half.z + height));
            if blend > 0.0 {
                curves.push(place(*c, r + blend, half.z));
                curves.push(place(*c, *r, half.z + blend));
            } else {
                curves.push(place(*c, *r, half.z));
            }
            top = top.max(half.z + height);
        } else {
            curves.push(place(*c, *r, half.z));
            curves.push(place(*c, *r, -half.z));
        }
    }
    let parts = features.clone();
    let sdf = move |p: Vec3| {
        let q = p.abs() - half;
        let mut d = q.max(Vec3::ZERO).length() + q.max_element().min(0.0);
        for ((c, r, boss), height) in parts.iter().zip(&heights) {
            let radial = (p.truncate() - *c).length() - r;
            if *boss {
                let w = Vec2::new(
                    radial,
                    (p.z - 0.5 * (half.z + height)).abs() - 0.5 * (half.z + height),
                );
                let cyl = w.max_element().min(0.0) + w.max(Vec2::ZERO).length();
                d = smin(d, cyl, blend);
            } else {
                d = d.max(-radial);
            }
        }
        d
    };
    let field_parts = features;
    let field = move |p: Vec3, n: Vec3| {
        for (c, r, _) in &field_parts {
            let rel = p.truncate() - *c;
            if rel.length() < r + 2.0 * blend + 0.1 {
                return tangent(rel.perp().normalize_or_zero().extend(0.0), n)
                    .unwrap_or_else(|| axes_field(n));
            }
        }
        axes_field(n)
    };
    Shape {
        sdf: Box::new(sdf),
        field: Box::new(field),
        curves,
        bounds: Aabb {
            min: -half,
            max: Vec3::new(half.x, half.y, top),
        },
        grid: None,
        open: false,
    }
}

/// A smooth union of three to six ellipsoids: organic, no structure lines; its field is the
/// azimuth around the long axis of the nearest ellipsoid.
fn blob(rng: &mut Rng) -> Shape {
    let count = 3 + rng.below(4);
    let parts: Vec<(Vec3, Vec3)> = (0..count)
        .map(|_| {
            (
                Vec3::new(
                    uniform(rng, -0.5, 0.5),
                    uniform(rng, -0.5, 0.5),
                    uniform(rng, -0.5, 0.5),
                ),
                Vec3::new(
                    uniform(rng, 0.25, 0.6),
                    uniform(rng, 0.25, 0.6),
                    uniform(rng, 0.25, 0.6),
                ),
            )
        })
        .collect();
    let k = uniform(rng, 0.15, 0.35);
    let ellipsoid = |p: Vec3, (c, r): (Vec3, Vec3)| {
        let q = p - c;
        let k0 = (q / r).length();
        let k1 = (q / (r * r)).length();
        if k1 < 1e-9 {
            -r.min_element()
        } else {
            k0 * (k0 - 1.0) / k1
        }
    };
    let sdf_parts = parts.clone();
    let sdf = move |p: Vec3| {
        sdf_parts
            .iter()
            .map(|e| ellipsoid(p, *e))
            .fold(
                f32::MAX,
                |a, b| if a == f32::MAX { b } else { smin(a, b, k) },
            )
    };
    let field_parts = parts.clone();
    let field = move |p: Vec3, n: Vec3| {
        let (c, r) = field_parts
            .iter()
            .copied()
            .min_by(|a, b| ellipsoid(p, *a).total_cmp(&ellipsoid(p, *b)))
            .unwrap_or((Vec3::ZERO, Vec3::ONE));
        let axis = if r.x >= r.y && r.x >= r.z {
            Vec3::X
        } else if r.y >= r.z {
            Vec3::Y
        } else {
            Vec3::Z
        };
        let t = axis.cross(p - c);
        if t.length() < 1e-5 {
            return axes_field(n);
        }
        tangent(t.normalize(), n).unwrap_or_else(|| axes_field(n))
    };
    let (lo, hi) = parts
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(lo, hi), (c, r)| {
            (lo.min(*c - *r - k), hi.max(*c + *r + k))
        });
    Shape {
        sdf: Box::new(sdf),
        field: Box::new(field),
        curves: Vec::new(),
        bounds: Aabb { min: lo, max: hi },
        grid: None,
        open: false,
    }
}
