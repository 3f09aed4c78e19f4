//! The position field (4-PoSy) of Instant Meshes (Jakob et al. 2015, Section 4): per vertex
//! a point `o` of a local square lattice of spacing `scale`, aligned with the orientation
//! field, smoothed so that neighbouring lattices agree, coarse to fine. Line vertices keep a
//! lattice line through themselves and corners are lattice points (TopGen Section 4.3).

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use glam::{Vec3, Vec3A};

use super::hierarchy::{Constraint, Hierarchy, Level};
use super::orientation::{compat_orientation, tangent};
use super::{lanes, par, sweep};

/// The point between two surface samples where their tangent planes meet best (Instant
/// Meshes, `middle_point`).
pub fn middle_point(p0: Vec3, n0: Vec3, p1: Vec3, n1: Vec3) -> Vec3 {
    let n0p0 = n0.dot(p0);
    let n0p1 = n0.dot(p1);
    let n1p0 = n1.dot(p0);
    let n1p1 = n1.dot(p1);
    let n0n1 = n0.dot(n1);
    let denom = 1.0 / (1.0 - n0n1 * n0n1 + 1e-4);
    let l0 = 2.0 * (n0p1 - n0p0 - n0n1 * (n1p0 - n1p1)) * denom;
    let l1 = 2.0 * (n1p0 - n1p1 - n0n1 * (n0p1 - n0p0)) * denom;
    0.5 * (p0 + p1) - 0.25 * (n0 * l0 + n1 * l1)
}

/// `x.round()` (half away from zero) without the libm call; the same value for every input:
/// `x - trunc(x)` is exact below 2^23, and larger floats are already integers.
fn round(x: f32) -> f32 {
    if x.abs() < 8_388_608.0 {
        let t = x as i32 as f32;
        if (x - t).abs() >= 0.5 {
            t + x.signum()
        } else {
            t
        }
    } else {
        x
    }
}

/// The lattice point of (o, q, n) nearest to p (Instant Meshes, `position_round_4`).
pub fn round_position(o: Vec3, q: Vec3, n: Vec3, p: Vec3, scale: f32) -> Vec3 {
    let t = n.cross(q);
    let d = p - o;
    o + q * (round(q.dot(d) / scale) * scale) + t * (round(t.dot(d) / scale) * scale)
}

/// One vertex's lattice: position p, normal n, orientation q, lattice origin o.
#[derive(Debug, Clone, Copy)]
pub struct Frame {
    /// Vertex position.
    pub p: Vec3,
    /// Unit normal.
    pub n: Vec3,
    /// Orientation (unit tangent).
    pub q: Vec3,
    /// A lattice point.
    pub o: Vec3,
}

/// The closest pair of lattice points of two vertices near their middle point, with their
/// integer lattice indices in each vertex's own frame (Instant Meshes,
/// `compat_position_extrinsic_index_4`). `b.q` must already be matched to `a.q`.
pub fn compat_position(a: &Frame, b: &Frame, scale: f32) -> (Vec3, Vec3, [i32; 2], [i32; 2]) {
    let ta = a.n.cross(a.q);
    let tb = b.n.cross(b.q);
    let mid = middle_point(a.p, a.n, b.p, b.n);
    let (pa, pb, ia, ib) = closest_lattice_points(
        a.o.into(),
        a.q.into(),
        ta.into(),
        b.o.into(),
        b.q.into(),
        tb.into(),
        mid.into(),
        scale,
    );
    (pa.into(), pb.into(), ia, ib)
}

/// [`compat_position`] from its parts: lattice origins `oa`, `ob`, axes (`qa`, `ta`) and
/// (`qb`, `tb`), and the middle point of the two vertices. In glam's four-lane vectors: each
/// lane does the IEEE operation of the three-float code (glam's dot product adds in the same
/// order), so the result is the same.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn closest_lattice_points(
    oa: Vec3A,
    qa: Vec3A,
    ta: Vec3A,
    ob: Vec3A,
    qb: Vec3A,
    tb: Vec3A,
    mid: Vec3A,
    scale: f32,
) -> (Vec3A, Vec3A, [i32; 2], [i32; 2]) {
    // Lattice coordinates (floor) of the middle point in each lattice.
    let inv = 1.0 / scale;
    let (da, db) = (mid - oa, mid - ob);
    let [a0, a1, b0, b1] = lanes::floor4([
        qa.dot(da) * inv,
        ta.dot(da) * inv,
        qb.dot(db) * inv,
        tb.dot(db) * inv,
    ]);
    let (ia, ib) = ([a0, a1], [b0, b1]);
    let base_a = oa + (qa * ia[0] as f32 + ta * ia[1] as f32) * scale;
    let base_b = ob + (qb * ib[0] as f32 + tb * ib[1] as f32) * scale;
    let (qa, ta, qb, tb) = (qa * scale, ta * scale, qb * scale, tb * scale);
    let best = lanes::nearest_corners(base_a - base_b, qa, ta, qb, tb);
    let (corner_a, corner_b) = (lanes::cell_corners(qa, ta), lanes::cell_corners(qb, tb));
    let (i, j) = ((best >> 2) as i32, (best & 3) as i32);
    let pa = base_a + corner_a[i as usize];
    let pb = base_b + corner_b[j as usize];
    (
        pa,
        pb,
        [ia[0] + (i & 1), ia[1] + (i >> 1)],
        [ib[0] + (j & 1), ib[1] + (j >> 1)],
    )
}

/// Applies a vertex constraint to a lattice origin.
fn constrain(o: Vec3, p: Vec3, n: Vec3, q: Vec3, c: Constraint) -> Vec3 {
    match c {
        Constraint::Corner => p,
        Constraint::Line(_) => {
            let b = n.cross(q);
            o - b * b.dot(o - p)
        }
        Constraint::Free => o,
    }
}

/// Levels whose vertices are closer than this fraction of the lattice spacing are much finer
/// than the lattice ([`Sweeps::Explore`]).
const DETAIL_FRACTION: f32 = 0.15;

/// Sweeps that exploring runs on the levels much finer than the lattice: they only carry the
/// coarser solution down (chosen on the `singularities` example: with one sweep the
/// irregular-vertex counts stayed as with all of them, summed over its table).
const DETAIL_SWEEPS: usize = 1;

/// How many Gauss-Seidel sweeps a solve runs on levels much finer than the lattice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Sweeps {
    /// All sweeps on every level.
    Full,
    /// Few sweeps on levels whose vertices are much closer than the lattice spacing (they
    /// only carry the coarser solution down): the layout search's cheap look at a spacing.
    Explore,
}

/// One level's share of [`Solver`]: per vertex the orientation, its second axis and the
/// spacing factor; per directed edge (in adjacency order) the neighbour's axes matched to
/// the vertex's own, the middle point of the two and the spacing factor of the pair.
struct LevelStencil {
    spacing: f32,
    q: Vec<Vec3>,
    f: Vec<f32>,
    nq: Vec<Vec3A>,
    nt: Vec<Vec3A>,
    mid: Vec<Vec3A>,
    pair: Vec<f32>,
}

/// The position field solver for one orientation field: what every solve shares whatever
/// the lattice spacing (the orientation and spacing factors on each level, the matched
/// neighbour axes and middle points of each edge) is computed once, so that the layout
/// search's solves at several spacings only do the Gauss-Seidel sweeps.
pub struct Solver<'a> {
    h: &'a Hierarchy,
    levels: Vec<LevelStencil>,
    /// Level 1's lattice points per spacing (bits), sweeps per level and [`Sweeps`]: the
    /// solves with and without line stations at one spacing share everything above the
    /// finest level (the stations fix finest-level vertices only).
    coarse: CoarseSolutions,
}

/// A solve left off because its caller no longer needs it ([`Solver::smooth`]'s `stop`).
struct Stopped;

/// The store of [`Solver`]'s coarse solutions, shared by the solves that run in parallel.
type CoarseSolutions = Mutex<HashMap<(u32, usize, Sweeps), Arc<Vec<Vec3>>>>;

impl<'a> Solver<'a> {
    /// The solver on `h` for the finest-level orientation `q0`; the lattice spacing at
    /// finest-level vertex `i` is the solve's spacing times `factor[i]` ([`super::scale`]).
    pub fn new(h: &'a Hierarchy, q0: &[Vec3], factor: &[f32]) -> Solver<'a> {
        // Spacing factors of coarser levels: area-weighted geometric means of their children.
        let mut fs = vec![factor.to_vec()];
        for l in 0..h.levels.len() - 1 {
            let (lev, next) = (&h.levels[l], &h.levels[l + 1]);
            let mut acc = vec![0.0f32; next.len()];
            let mut wsum = vec![0.0f32; next.len()];
            for (i, &fi) in fs[l].iter().enumerate() {
                let c = lev.parent[i] as usize;
                let a = lev.area[i].max(1e-30);
                acc[c] += fi.ln() * a;
                wsum[c] += a;
            }
            fs.push(
                acc.iter()
                    .zip(&wsum)
                    .map(|(s, w)| if *w > 0.0 { (s / w).exp() } else { 1.0 })
                    .collect(),
            );
        }
        // Orientations of coarser levels: the finest field pushed up by its parents.
        let mut qs = vec![q0.to_vec()];
        for l in 0..h.levels.len() - 1 {
            let (lev, next) = (&h.levels[l], &h.levels[l + 1]);
            let mut acc = vec![Vec3::ZERO; next.len()];
            for (i, &qi) in qs[l].iter().enumerate() {
                let c = lev.parent[i] as usize;
                acc[c] = if acc[c] == Vec3::ZERO {
                    tangent(qi, next.n[c])
                } else {
                    let (a, b) = compat_orientation(acc[c], next.n[c], qi, lev.n[i]);
                    tangent(a + b, next.n[c])
                };
            }
            for (c, a) in acc.iter_mut().enumerate() {
                if let Constraint::Line(t) = next.constraint[c] {
                    *a = tangent(t, next.n[c]);
                }
            }
            qs.push(acc);
        }
        // The levels side by side (their edges too): the finest holds about half the edges.
        let levels = par::map_each(h.levels.len(), |l| {
            let (lev, q, f) = (&h.levels[l], &qs[l], &fs[l]);
            // The vertex of each directed edge (the adjacency is grouped by vertex).
            let owner: Vec<u32> = (0..lev.len())
                .flat_map(|i| std::iter::repeat_n(i as u32, lev.neighbours(i).len()))
                .collect();
            let edges = par::map(lev.adj.len(), |e| {
                let (i, j) = (owner[e] as usize, lev.adj[e] as usize);
                let (pi, ni, qi) = (lev.p[i], lev.n[i], q[i]);
                // A corner is a lattice point of every lattice around it.
                let (nj, qj) = if lev.constraint[j] == Constraint::Corner {
                    (ni, qi)
                } else {
                    (lev.n[j], compat_orientation(qi, ni, q[j], lev.n[j]).1)
                };
                let mid = middle_point(pi, ni, lev.p[j], nj);
                (qj, nj.cross(qj), mid, (f[i] * f[j]).sqrt())
            });
            let mut nq = Vec::with_capacity(edges.len());
            let mut nt = Vec::with_capacity(edges.len());
            let mut mid = Vec::with_capacity(edges.len());
            let mut pair = Vec::with_capacity(edges.len());
            for (a, b, c, d) in edges {
                nq.push(a.into());
                nt.push(b.into());
                mid.push(c.into());
                pair.push(d);
            }
            (lev.mean_edge(), nq, nt, mid, pair)
        });
        // Each level's orientations and factors move into its stencil.
        let levels = levels
            .into_iter()
            .zip(qs)
            .zip(fs)
            .map(|(((spacing, nq, nt, mid, pair), q), f)| LevelStencil {
                spacing,
                q,
                f,
                nq,
                nt,
                mid,
                pair,
            })
            .collect();
        Solver {
            h,
            levels,
            coarse: Mutex::default(),
        }
    }

    /// `mode`, or [`Sweeps::Full`] where exploring at lattice spacing `scale` would not skip
    /// a sweep (no level is that much finer than the lattice).
    pub fn effective(&self, mode: Sweeps, scale: f32) -> Sweeps {
        let fine = self
            .levels
            .iter()
            .any(|l| l.spacing < DETAIL_FRACTION * scale);
        if fine {
            mode
        } else {
            Sweeps::Full
        }
    }

    /// Smooths the position field on all levels (coarse to fine) at lattice spacing `scale`
    /// (`iterations` Gauss-Seidel sweeps per level, half of them on the finest, fewer on
    /// the levels much finer than the lattice with [`Sweeps::Explore`]); `fixed`
    /// holds finest-level vertices whose lattice point is given (line stations). Returns the
    /// finest level's lattice points, or `None` where `stop` says so before a sweep (the
    /// caller no longer needs them; nothing is stored then). The coarser levels' solution
    /// does not depend on `fixed`: it is solved once per spacing and sweeps and reused.
    pub fn smooth(
        &self,
        fixed: &[Option<Vec3>],
        scale: f32,
        iterations: usize,
        mode: Sweeps,
        stop: &dyn Fn() -> bool,
    ) -> Option<Vec<Vec3>> {
        let coarse = self.coarse_solution(scale, iterations, mode, stop).ok()?;
        self.solve_level(
            0,
            coarse.as_deref().map(|o| &o[..]),
            fixed,
            scale,
            iterations,
            mode,
            stop,
        )
        .ok()
    }

    /// The lattice points of level 1 after the sweeps on every level but the finest (`None`
    /// with a single level), from the store of earlier solves or solved and stored there.
    fn coarse_solution(
        &self,
        scale: f32,
        iterations: usize,
        mode: Sweeps,
        stop: &dyn Fn() -> bool,
    ) -> Result<Option<Arc<Vec<Vec3>>>, Stopped> {
        let coarsest = self.levels.len() - 1;
        if coarsest == 0 {
            return Ok(None);
        }
        // Where no coarse level is much finer than the lattice, exploring runs all their
        // sweeps: its coarse solution is the full solve's, and shared with it.
        let detail = self.levels[1..]
            .iter()
            .any(|l| l.spacing < DETAIL_FRACTION * scale);
        let mode = if detail { mode } else { Sweeps::Full };
        let key = (scale.to_bits(), iterations, mode);
        if let Some(hit) = self.coarse.lock().ok().and_then(|c| c.get(&key).cloned()) {
            return Ok(Some(hit));
        }
        let mut o = self.solve_level(coarsest, None, &[], scale, iterations, mode, stop)?;
        for l in (1..coarsest).rev() {
            o = self.solve_level(l, Some(&o), &[], scale, iterations, mode, stop)?;
        }
        let o = Arc::new(o);
        if let Ok(mut c) = self.coarse.lock() {
            c.insert(key, o.clone());
        }
        Ok(Some(o))
    }

    /// The lattice points of level `l`: carried down from the next coarser level's
    /// `coarser` (the vertex positions on the coarsest level), `fixed` ones set, then
    /// smoothed by the level's Gauss-Seidel sweeps ([`Stopped`] where `stop` says so before
    /// a sweep).
    #[allow(clippy::too_many_arguments)]
    fn solve_level(
        &self,
        l: usize,
        coarser: Option<&[Vec3]>,
        fixed: &[Option<Vec3>],
        scale: f32,
        iterations: usize,
        mode: Sweeps,
        stop: &dyn Fn() -> bool,
    ) -> Result<Vec<Vec3>, Stopped> {
        let lev = &self.h.levels[l];
        let st = &self.levels[l];
        let (q, f) = (&st.q, &st.f);
        let mut o: Vec<Vec3> = match coarser {
            Some(c) => (0..lev.len())
                .map(|i| {
                    let po = c[lev.parent[i] as usize];
                    let po = po - lev.n[i] * lev.n[i].dot(po - lev.p[i]);
                    let r = round_position(po, q[i], lev.n[i], lev.p[i], scale * f[i]);
                    constrain(r, lev.p[i], lev.n[i], q[i], lev.constraint[i])
                })
                .collect(),
            None => lev.p.clone(),
        };
        for (oi, f) in o.iter_mut().zip(fixed) {
            if let Some(f) = f {
                *oi = *f;
            }
        }
        // The coarse levels do the global work; the finest level only refines locally, and
        // so do levels much finer than the lattice.
        let mut sweeps = if l == 0 {
            iterations.div_ceil(2)
        } else {
            iterations
        };
        if mode == Sweeps::Explore && st.spacing < DETAIL_FRACTION * scale {
            sweeps = sweeps.min(DETAIL_SWEEPS);
        }
        // A sweep leaves each corner at its vertex, a lattice point of every lattice around
        // it (its neighbours read that position, not the corner's value).
        if sweeps > 0 {
            for (oi, (p, c)) in o.iter_mut().zip(lev.p.iter().zip(&lev.constraint)) {
                if *c == Constraint::Corner {
                    *oi = *p;
                }
            }
        }
        let update = Sweep {
            lev,
            st,
            fixed,
            scale,
        };
        for _ in 0..sweeps {
            if stop() {
                return Err(Stopped);
            }
            sweep::run(&update, lev, &mut o);
        }
        Ok(o)
    }
}

/// One level's Gauss-Seidel update of the lattice points (Instant Meshes' position
/// smoothing) at lattice spacing `scale`, with the `fixed` finest-level points kept.
struct Sweep<'s> {
    lev: &'s Level,
    st: &'s LevelStencil,
    fixed: &'s [Option<Vec3>],
    scale: f32,
}

/// One vertex's update in progress: the running mean of the closest lattice points of the
/// vertex and each neighbour so far (in four-lane vectors, as [`closest_lattice_points`]).
struct RunningMean {
    i: usize,
    p: Vec3A,
    n: Vec3A,
    q: Vec3A,
    t: Vec3A,
    sum: Vec3A,
    weight: f32,
}

impl sweep::Update for Sweep<'_> {
    type State = RunningMean;
    type Value = Vec3;

    #[inline(always)]
    fn active(&self, i: usize) -> bool {
        self.lev.constraint[i] != Constraint::Corner
            && !self.fixed.get(i).is_some_and(|f| f.is_some())
    }

    #[inline(always)]
    fn begin(&self, o: &[Vec3], i: usize) -> RunningMean {
        let (p, n, q) = (self.lev.p[i], self.lev.n[i], self.st.q[i]);
        RunningMean {
            i,
            p: p.into(),
            n: n.into(),
            q: q.into(),
            t: n.cross(q).into(),
            sum: o[i].into(),
            weight: 0.0,
        }
    }

    #[inline(always)]
    fn step(&self, o: &[Vec3], u: &mut RunningMean, e: usize) {
        let (lev, st) = (self.lev, self.st);
        let j = lev.adj[e] as usize;
        let oj = if lev.constraint[j] == Constraint::Corner {
            lev.p[j]
        } else {
            o[j]
        }
        .into();
        let (va, vb, _, _) = closest_lattice_points(
            u.sum,
            u.q,
            u.t,
            oj,
            st.nq[e],
            st.nt[e],
            st.mid[e],
            self.scale * st.pair[e],
        );
        u.sum = (va * u.weight + vb) / (u.weight + 1.0);
        u.weight += 1.0;
        u.sum -= u.n * u.n.dot(u.sum - u.p);
    }

    /// Writes the vertex's new lattice point, rounded to its own lattice and constrained;
    /// nothing without neighbours.
    #[inline(always)]
    fn finish(&self, o: &mut [Vec3], u: RunningMean) {
        if u.weight > 0.0 {
            let i = u.i;
            let (sum, q, n, p) = (u.sum.into(), u.q.into(), u.n.into(), u.p.into());
            let r = round_position(sum, q, n, p, self.scale * self.st.f[i]);
            o[i] = constrain(r, p, n, q, self.lev.constraint[i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn the_lanes_give_the_three_float_lattice_points_bit_for_bit() {
        // The three-float code the sweeps ran before they ran in lanes.
        #[allow(clippy::too_many_arguments)]
        fn closest3(
            oa: Vec3,
            qa: Vec3,
            ta: Vec3,
            ob: Vec3,
            qb: Vec3,
            tb: Vec3,
            mid: Vec3,
            scale: f32,
        ) -> (Vec3, Vec3) {
            let inv = 1.0 / scale;
            let (da, db) = (mid - oa, mid - ob);
            let [a0, a1, b0, b1] =
                [qa.dot(da), ta.dot(da), qb.dot(db), tb.dot(db)].map(|x| lanes::floor_i32(x * inv));
            let base_a = oa + (qa * a0 as f32 + ta * a1 as f32) * scale;
            let base_b = ob + (qb * b0 as f32 + tb * b1 as f32) * scale;
            let (qa, ta, qb, tb) = (qa * scale, ta * scale, qb * scale, tb * scale);
            let (ca, cb) = ([Vec3::ZERO, qa, ta, qa + ta], [Vec3::ZERO, qb, tb, qb + tb]);
            let mut best = (f32::INFINITY, 0, 0);
            for (i, a) in ca.iter().enumerate() {
                for (j, b) in cb.iter().enumerate() {
                    let v = (base_a - base_b + *a - *b).length_squared();
                    if v < best.0 {
                        best = (v, i, j);
                    }
                }
            }
            (base_a + ca[best.1], base_b + cb[best.2])
        }
        let bits = |v: Vec3| v.to_array().map(f32::to_bits);
        let mut rng = Rng::new(4);
        let mut vec = || Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 4.0 - 2.0;
        for _ in 0..20_000 {
            let (oa, qa, ta, ob, qb, tb, mid) = (vec(), vec(), vec(), vec(), vec(), vec(), vec());
            let scale = 0.05 + vec().x.abs();
            let (pa, pb, _, _) = closest_lattice_points(
                oa.into(),
                qa.into(),
                ta.into(),
                ob.into(),
                qb.into(),
                tb.into(),
                mid.into(),
                scale,
            );
            let (ra, rb) = closest3(oa, qa, ta, ob, qb, tb, mid, scale);
            assert_eq!((bits(pa.into()), bits(pb.into())), (bits(ra), bits(rb)));
        }
    }

    #[test]
    fn a_stopped_solve_gives_nothing_and_leaves_no_trace() {
        use crate::mesh::{shapes, Topology};
        use crate::remesh::orientation;
        let m = shapes::sphere(3);
        let topo = Topology::new(&m);
        let n = m.vertex_count();
        let cons = vec![Constraint::Free; n];
        let h = Hierarchy::new(
            m.positions.clone(),
            m.vertex_normals(),
            vec![1.0; n],
            cons,
            &topo.edges,
        );
        let guide = orientation::guidance_levels(&h, &vec![Vec3::ZERO; n]);
        let q = orientation::smooth(&h, &guide, 0.0, 6, 1);
        let solver = Solver::new(&h, &q, &vec![1.0; n]);
        assert!(solver.smooth(&[], 0.1, 6, Sweeps::Full, &|| true).is_none());
        // Stopped after a few sweeps, in the middle of the coarse levels.
        let calls = std::sync::atomic::AtomicUsize::new(0);
        let after_five = || calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed) >= 5;
        assert!(solver
            .smooth(&[], 0.1, 6, Sweeps::Full, &after_five)
            .is_none());
        assert!(calls.load(std::sync::atomic::Ordering::Relaxed) > 5);
        let after = solver.smooth(&[], 0.1, 6, Sweeps::Full, &|| false);
        let fresh = Solver::new(&h, &q, &vec![1.0; n]).smooth(&[], 0.1, 6, Sweeps::Full, &|| false);
        assert!(after.is_some());
        assert_eq!(after, fresh);
    }

    #[test]
    fn floor_and_round_match_std() {
        let mut x = -70.0f32;
        while x < 70.0 {
            for v in [x, x + 0.5, -x - 0.5, x.next_up(), (x + 0.5).next_down()] {
                assert_eq!(lanes::floor_i32(v), v.floor() as i32, "{v}");
                assert_eq!(round(v), v.round(), "{v}");
            }
            x += 0.37;
        }
        for v in [
            0.0,
            -0.0,
            0.49999997,
            -0.49999997,
            1e10,
            -1e10,
            f32::INFINITY,
        ] {
            assert_eq!(lanes::floor_i32(v), v.floor() as i32, "{v}");
            assert_eq!(round(v), v.round(), "{v}");
        }
        assert_eq!(lanes::floor_i32(f32::NAN), 0);
        assert!(round(f32::NAN).is_nan());
    }
}
