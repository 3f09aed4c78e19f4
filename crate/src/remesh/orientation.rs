//! The orientation field (4-RoSy) of Instant Meshes (Jakob et al. 2015, Section 3, the
//! extrinsic smoothness energy): one unit tangent per vertex standing for its cross, smoothed
//! by Gauss-Seidel averaging with the best-matching rotations of the neighbours, coarse to
//! fine on the [`Hierarchy`]. TopGen's twist (Section 4.3): line vertices are held to the
//! line tangent and every vertex is softly pulled towards the given cross-field.

use glam::{Vec3, Vec3A};

use super::hierarchy::{Constraint, Hierarchy, Level};
use super::{par, sweep};
use crate::rng::Rng;

/// The pair of representatives of the crosses (q0 at normal n0, q1 at normal n1) that are
/// closest to each other (Instant Meshes, `compat_orientation_extrinsic_4`).
#[inline]
pub fn compat_orientation(q0: Vec3, n0: Vec3, q1: Vec3, n1: Vec3) -> (Vec3, Vec3) {
    let (a, b) = compat_orientation_in::<Vec3A>(q0.into(), n0.into(), q1.into(), n1.into());
    (a.into(), b.into())
}

/// The vector operations of [`compat_orientation_in`] and [`tangent_in`], in glam's
/// three-float `Vec3` and its four-lane `Vec3A` alike: each lane of `Vec3A` does the IEEE
/// operation of `Vec3` in its order (glam's dot product adds x, y, then z; its cross
/// product multiplies the same pairs), so both give the same values bit for bit.
trait Axes: Copy + std::ops::Add<Output = Self> + std::ops::Sub<Output = Self> {
    /// The dot product.
    fn dot(self, other: Self) -> f32;
    /// The cross product.
    fn cross(self, other: Self) -> Self;
    /// The vector times `s`.
    fn scaled(self, s: f32) -> Self;
    /// Some unit vector orthogonal to this unit vector (glam's Pixar construction).
    fn any_orthonormal(self) -> Self;
}

/// [`Axes`] for one of glam's vector types, by its own methods.
macro_rules! axes_of {
    ($v:ty) => {
        impl Axes for $v {
            #[inline(always)]
            fn dot(self, other: Self) -> f32 {
                <$v>::dot(self, other)
            }
            #[inline(always)]
            fn cross(self, other: Self) -> Self {
                <$v>::cross(self, other)
            }
            #[inline(always)]
            fn scaled(self, s: f32) -> Self {
                self * s
            }
            #[inline(always)]
            fn any_orthonormal(self) -> Self {
                self.any_orthonormal_vector()
            }
        }
    };
}

axes_of!(Vec3);
axes_of!(Vec3A);

/// [`compat_orientation`] in `V` (the sweeps run it in four-lane vectors).
#[inline(always)]
fn compat_orientation_in<V: Axes>(q0: V, n0: V, q1: V, n1: V) -> (V, V) {
    let a = [q0, n0.cross(q0)];
    let b = [q1, n1.cross(q1)];
    let mut best = (0, 0, -1.0f32);
    for (i, ai) in a.iter().enumerate() {
        for (j, bj) in b.iter().enumerate() {
            let s = ai.dot(*bj).abs();
            if s > best.2 {
                best = (i, j, s);
            }
        }
    }
    let dp = a[best.0].dot(b[best.1]);
    (
        a[best.0],
        b[best.1].scaled(if dp < 0.0 { -1.0 } else { 1.0 }),
    )
}

/// A unit tangent at normal `n` from `v` (any vector), or any tangent when `v` is normal.
#[inline]
pub fn tangent(v: Vec3, n: Vec3) -> Vec3 {
    tangent_in::<Vec3A>(v.into(), n.into()).into()
}

/// [`tangent`] in `V`, normalised as glam's `Vec3::normalize` does it (times the
/// reciprocal of the length).
#[inline(always)]
fn tangent_in<V: Axes>(v: V, n: V) -> V {
    let t = v - n.scaled(n.dot(v));
    let length2 = t.dot(t);
    if length2 > 1e-20 {
        t.scaled(1.0 / length2.sqrt())
    } else {
        n.any_orthonormal()
    }
}

/// Applies a vertex constraint to an orientation.
fn constrain(q: Vec3, n: Vec3, c: Constraint) -> Vec3 {
    match c {
        Constraint::Line(t) => tangent(t, n),
        _ => tangent(q, n),
    }
}

/// Soft guidance per vertex of every level: a unit tangent (zero = none).
pub fn guidance_levels(h: &Hierarchy, fine: &[Vec3]) -> Vec<Vec<Vec3>> {
    let mut out = vec![fine.to_vec()];
    for l in 0..h.levels.len().saturating_sub(1) {
        let (lev, next) = (&h.levels[l], &h.levels[l + 1]);
        let mut acc = vec![Vec3::ZERO; next.len()];
        for (i, &g) in out[l].iter().enumerate() {
            if g == Vec3::ZERO {
                continue;
            }
            let c = lev.parent[i] as usize;
            acc[c] = if acc[c] == Vec3::ZERO {
                tangent(g, next.n[c])
            } else {
                let (a, b) = compat_orientation(acc[c], next.n[c], g, lev.n[i]);
                tangent(a + b, next.n[c])
            };
        }
        out.push(acc);
    }
    out
}

/// Smooths the orientation field on all levels (coarse to fine, `iterations` Gauss-Seidel
/// sweeps each) and returns the finest level's field. `guide` (from [`guidance_levels`]) pulls
/// with `pull` times the vertex degree.
pub fn smooth(
    h: &Hierarchy,
    guide: &[Vec<Vec3>],
    pull: f32,
    iterations: usize,
    seed: u64,
) -> Vec<Vec3> {
    let mut rng = Rng::new(seed);
    let coarsest = h.levels.len() - 1;
    let top = &h.levels[coarsest];
    let mut q: Vec<Vec3> = (0..top.len())
        .map(|i| {
            let g = guide[coarsest][i];
            let r = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5;
            constrain(
                if g == Vec3::ZERO { r } else { g },
                top.n[i],
                top.constraint[i],
            )
        })
        .collect();
    for l in (0..=coarsest).rev() {
        let lev = &h.levels[l];
        if l < coarsest {
            q = (0..lev.len())
                .map(|i| {
                    let pq = q[lev.parent[i] as usize];
                    constrain(pq, lev.n[i], lev.constraint[i])
                })
                .collect();
        }
        // The coarse levels do the global work; the finest level only refines locally.
        let sweeps = if l == 0 {
            iterations.div_ceil(2)
        } else {
            iterations
        };
        let update = Sweep {
            lev,
            guide: &guide[l],
            pull,
        };
        for _ in 0..sweeps {
            sweep::run(&update, lev, &mut q);
        }
    }
    q
}

/// One level's Gauss-Seidel update of the crosses ([`smooth`]): line vertices are held,
/// every other vertex is pulled towards its guidance `guide` (zero = none) with `pull`
/// times its degree.
struct Sweep<'s> {
    lev: &'s Level,
    guide: &'s [Vec3],
    pull: f32,
}

/// One vertex's update in progress: the running average of its cross and the
/// best-matching representatives of its neighbours' so far (in four-lane vectors, as
/// [`compat_orientation_in`]).
struct Turn {
    i: usize,
    n: Vec3A,
    sum: Vec3A,
    weight: f32,
}

impl sweep::Update for Sweep<'_> {
    type State = Turn;
    type Value = Vec3;

    #[inline(always)]
    fn active(&self, i: usize) -> bool {
        !matches!(self.lev.constraint[i], Constraint::Line(_))
    }

    #[inline(always)]
    fn begin(&self, q: &[Vec3], i: usize) -> Turn {
        Turn {
            i,
            n: self.lev.n[i].into(),
            sum: q[i].into(),
            weight: 0.0,
        }
    }

    /// Takes in the neighbour; a corner's cross means nothing (several sheets meet there).
    #[inline(always)]
    fn step(&self, q: &[Vec3], t: &mut Turn, e: usize) {
        let j = self.lev.adj[e] as usize;
        if self.lev.constraint[j] == Constraint::Corner {
            return;
        }
        let (a, b) = compat_orientation_in(t.sum, t.n, q[j].into(), self.lev.n[j].into());
        t.sum = tangent_in(a * t.weight + b, t.n);
        t.weight += 1.0;
    }

    /// Writes the vertex's new cross, pulled towards its guidance.
    #[inline(always)]
    fn finish(&self, q: &mut [Vec3], t: Turn) {
        let (g, pull) = (self.guide[t.i], self.pull);
        let mut sum = t.sum;
        if g != Vec3::ZERO && pull > 0.0 {
            let w = pull * t.weight.max(1.0);
            let (a, b) = compat_orientation_in(sum, t.n, g.into(), t.n);
            sum = a * t.weight + b * w;
        }
        q[t.i] = tangent_in(sum, t.n).into();
    }
}

/// The orientation field for guidance `guide`: smoothed from the guidance without its
/// pull when that field has no more singularities than the guidance itself (triangles of
/// non-zero index by `indices`, e.g. [`super::scale::triangle_indices`], on the finest
/// level), else smoothed with the pull ([`smooth`]). The guidance's work is the field's
/// structure: how many singularities it has and where they go, and which way the field
/// starts on the coarsest level. Pulled towards everywhere, a guidance that bends where
/// the structure lines already fix the field (a predicted cross-field that curves across
/// the flat, line-bounded sides of a box) keeps curl that no lattice can follow: every
/// bend becomes a dislocation of the position field (TopGen Section 4.3; on a
/// 100K-triangle box with the network's field, 201 defects at the finest layout against
/// none without the pull). Where only the pull keeps singularities away (a torus, whose
/// guidance has none), the pulled field is taken. With `pull_likely` (where the caller
/// expects that: a closed piece without lines whose Euler characteristic is zero) the
/// pulled field is smoothed at the same time as the free one natively ([`par::speculate`];
/// the 14 comparison meshes' torus: 55 ms less of 390 for its remesh stage); the field is
/// the same either way.
pub fn guided(
    h: &Hierarchy,
    guide: &[Vec<Vec3>],
    pull: f32,
    iterations: usize,
    seed: u64,
    pull_likely: bool,
    indices: impl Fn(&[Vec3]) -> Vec<i32> + Sync,
) -> Vec<Vec3> {
    let finest = guide.first().map_or(&[][..], |g| &g[..]);
    if pull <= 0.0 || finest.is_empty() || finest.contains(&Vec3::ZERO) {
        return smooth(h, guide, pull, iterations, seed);
    }
    let count = |q: &[Vec3]| indices(q).iter().filter(|i| **i != 0).count();
    // The free field, and whether it has more singularities than the guidance.
    let free = || {
        let free = smooth(h, guide, 0.0, iterations, seed);
        let more = count(&free) > count(finest);
        (free, more)
    };
    let pulled = || smooth(h, guide, pull, iterations, seed);
    let ((free, _), pulled) = if pull_likely {
        par::speculate(free, |(_, more)| *more, pulled)
    } else {
        let (free, more) = free();
        ((free, more), more.then(pulled))
    };
    pulled.unwrap_or(free)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{shapes, Topology};
    use crate::rng::Rng;

    #[test]
    fn the_lanes_give_the_three_float_results_bit_for_bit() {
        let bits = |v: Vec3| v.to_array().map(f32::to_bits);
        let mut rng = Rng::new(99);
        let mut vec = || Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0 - 1.0;
        for _ in 0..20_000 {
            let (q0, q1, v) = (vec(), vec(), vec());
            let (n0, n1) = (vec().normalize(), vec().normalize());
            let (a, b) = compat_orientation(q0, n0, q1, n1);
            let (ra, rb) = compat_orientation_in::<Vec3>(q0, n0, q1, n1);
            assert_eq!((bits(a), bits(b)), (bits(ra), bits(rb)));
            assert_eq!(bits(tangent(v, n0)), bits(tangent_in::<Vec3>(v, n0)));
            assert_eq!(bits(tangent(n0, n0)), bits(tangent_in::<Vec3>(n0, n0)));
            // The three-float code is glam's own: the same normalisation.
            let t = v - n0 * n0.dot(v);
            if t.length_squared() > 1e-20 {
                assert_eq!(bits(tangent_in::<Vec3>(v, n0)), bits(t.normalize()));
            }
        }
    }

    #[test]
    fn plane_field_aligns_with_boundary() {
        let m0 = shapes::plane(16);
        let mut pos = m0.positions.clone();
        let mut tris = m0.triangles.clone();
        let mut ls = std::collections::HashSet::new();
        crate::remesh::refine::refine(&mut pos, &mut tris, &mut ls, 0.08);
        let m = crate::mesh::TriMesh {
            positions: pos,
            triangles: tris,
        };
        let t = Topology::new(&m);
        let n = m.vertex_normals();
        let mut nb: Vec<Vec<u32>> = vec![Vec::new(); m.vertex_count()];
        for e in 0..t.edge_count() {
            if t.edge_faces(e).len() == 1 {
                let [a, b] = t.edges[e];
                nb[a as usize].push(b);
                nb[b as usize].push(a);
            }
        }
        let cons: Vec<Constraint> = (0..m.vertex_count())
            .map(|v| match nb[v][..] {
                [a, b] => {
                    let d = m.positions[a as usize] - m.positions[b as usize];
                    if d.x.abs() > 1e-6 && d.y.abs() > 1e-6 {
                        Constraint::Corner
                    } else {
                        Constraint::Line(d.normalize())
                    }
                }
                [] => Constraint::Free,
                _ => Constraint::Corner,
            })
            .collect();
        let area = vec![1.0; m.vertex_count()];
        let h = Hierarchy::new(m.positions.clone(), n, area, cons, &t.edges);
        assert!(h.levels.len() >= 5, "the hierarchy must keep halving");
        let g = guidance_levels(&h, &vec![Vec3::ZERO; m.vertex_count()]);
        let q = smooth(&h, &g, 0.0, 6, 1);
        let worst = q
            .iter()
            .map(|v| {
                let a = v.y.atan2(v.x).to_degrees().rem_euclid(90.0);
                a.min(90.0 - a)
            })
            .fold(0.0f32, f32::max);
        assert!(worst < 1.0, "worst deviation {worst} degrees");
    }
}
