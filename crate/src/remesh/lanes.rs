//! The position field's search for the nearest pair of lattice corners (Instant Meshes,
//! `compat_position_extrinsic_index_4`: 4 × 4 candidate pairs) in four-lane vectors: SSE2 on
//! x86-64 (part of its baseline), simd128 on wasm32 (on for the whole build), the scalar
//! scan elsewhere. Every lane does the IEEE operation of the scalar code, in the same
//! order, so the chosen pair is the scalar search's on every input (`lanes_match_the_scan`).
//! The sweeps of the position solve spend most of their time here.

use glam::Vec3A;

/// The index `4 i + j` of the first of the smallest squared distances
/// `|d + ca[i] - cb[j]|²` below infinity (0 when none is: all infinite or NaN), where `d`
/// is the offset between the two lattices' base points and `ca = [0, qa, ta, qa + ta]`,
/// `cb = [0, qb, tb, qb + tb]` their cell corners ([`cell_corners`]), in glam's four-lane
/// vectors. A distance counts as infinite when it is infinite or NaN. The corners come as
/// their axes so that they stay in registers (read back from memory right after they are
/// stored, they stalled the sweeps).
#[inline(always)]
pub fn nearest_corners(d: Vec3A, qa: Vec3A, ta: Vec3A, qb: Vec3A, tb: Vec3A) -> usize {
    imp::nearest_corners(d, qa, ta, qb, tb)
}

/// The corners of the lattice cell with axes `q`, `t`: `[0, q, t, q + t]` (in glam's
/// `Vec3` or `Vec3A`, whose default is zero).
#[inline(always)]
pub fn cell_corners<V: Copy + Default + std::ops::Add<Output = V>>(q: V, t: V) -> [V; 4] {
    [V::default(), q, t, q + t]
}

/// `x.floor() as i32` without the libm call that `floor` becomes on baseline x86-64 (no
/// SSE4.1); the same value for every input (saturating, NaN to 0).
#[inline(always)]
pub fn floor_i32(x: f32) -> i32 {
    let t = x as i32;
    // Without a branch: the comparison goes either way at random in the sweeps.
    t.saturating_sub(((t as f32) > x) as i32)
}

/// [`floor_i32`] of four values.
#[inline(always)]
pub fn floor4(v: [f32; 4]) -> [i32; 4] {
    imp::floor4(v).unwrap_or_else(|| v.map(floor_i32))
}

/// The scalar search that the lane implementations match: the 16 distances in (i, j) order,
/// a distance kept only when strictly smaller than the best so far.
#[cfg(any(test, not(any(target_arch = "x86_64", target_arch = "wasm32"))))]
fn nearest_corners_scan(d: Vec3A, qa: Vec3A, ta: Vec3A, qb: Vec3A, tb: Vec3A) -> usize {
    let (ca, cb) = (cell_corners(qa, ta), cell_corners(qb, tb));
    let mut best = (f32::INFINITY, 0);
    for (i, a) in ca.iter().enumerate() {
        let da = d + *a;
        for (j, b) in cb.iter().enumerate() {
            let v = (da - *b).length_squared();
            if v < best.0 {
                best = (v, 4 * i + j);
            }
        }
    }
    best.1
}

/// Four f32 lanes: each operation is the IEEE one per lane.
#[cfg(any(target_arch = "x86_64", target_arch = "wasm32"))]
trait Lanes: Copy {
    /// `[a, b, c, d]`.
    fn new(a: f32, b: f32, c: f32, d: f32) -> Self;
    /// All four lanes `x`.
    fn splat(x: f32) -> Self;
    fn add(self, o: Self) -> Self;
    fn sub(self, o: Self) -> Self;
    fn mul(self, o: Self) -> Self;
    /// `o < self ? o : self` per lane (so `∞.pmin(v)` is ∞ where `v` is NaN).
    fn pmin(self, o: Self) -> Self;
    /// Lanes `[1, 0, 3, 2]`.
    fn swap_pairs(self) -> Self;
    /// Lanes `[2, 3, 0, 1]`.
    fn swap_halves(self) -> Self;
    /// Bit `k` set where lane `k` equals lane `k` of `o`.
    fn eq_mask(self, o: Self) -> u32;
}

/// [`nearest_corners`] in lanes `L`: one row of four distances per corner of `ca`, each
/// distance `∞` unless below it, the minimum of all 16, and the first lane equal to it.
#[cfg(any(target_arch = "x86_64", target_arch = "wasm32"))]
#[inline(always)]
fn nearest_corners_in<L: Lanes>(d: Vec3A, qa: Vec3A, ta: Vec3A, qb: Vec3A, tb: Vec3A) -> usize {
    let (qta, qtb) = (qa + ta, qb + tb);
    let inf = L::splat(f32::INFINITY);
    let bx = L::new(0.0, qb.x, tb.x, qtb.x);
    let by = L::new(0.0, qb.y, tb.y, qtb.y);
    let bz = L::new(0.0, qb.z, tb.z, qtb.z);
    let row = |a: Vec3A| {
        let da = d + a;
        let x = L::splat(da.x).sub(bx);
        let y = L::splat(da.y).sub(by);
        let z = L::splat(da.z).sub(bz);
        inf.pmin(x.mul(x).add(y.mul(y)).add(z.mul(z)))
    };
    let rows = [row(Vec3A::ZERO), row(qa), row(ta), row(qta)];
    let m = rows[0].pmin(rows[1]).pmin(rows[2].pmin(rows[3]));
    let m = m.pmin(m.swap_pairs());
    let m = m.pmin(m.swap_halves());
    let mut mask = 0;
    for (k, r) in rows.iter().enumerate() {
        mask |= r.eq_mask(m) << (4 * k);
    }
    mask.trailing_zeros() as usize
}

#[cfg(target_arch = "x86_64")]
mod imp {
    use super::Lanes;
    use glam::Vec3A;
    use std::arch::x86_64::*;

    // SAFETY (every `unsafe` block below): SSE2 is part of the x86-64 baseline; the
    // intrinsics only compute, and the load and store are unaligned ones of four-element
    // arrays.
    #[allow(unused_unsafe)]
    impl Lanes for __m128 {
        #[inline(always)]
        fn new(a: f32, b: f32, c: f32, d: f32) -> Self {
            unsafe { _mm_setr_ps(a, b, c, d) }
        }
        #[inline(always)]
        fn splat(x: f32) -> Self {
            unsafe { _mm_set1_ps(x) }
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            unsafe { _mm_add_ps(self, o) }
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            unsafe { _mm_sub_ps(self, o) }
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            unsafe { _mm_mul_ps(self, o) }
        }
        /// `minps(a, b)` is `a < b ? a : b`.
        #[inline(always)]
        fn pmin(self, o: Self) -> Self {
            unsafe { _mm_min_ps(o, self) }
        }
        #[inline(always)]
        fn swap_pairs(self) -> Self {
            unsafe { _mm_shuffle_ps(self, self, 0b10_11_00_01) }
        }
        #[inline(always)]
        fn swap_halves(self) -> Self {
            unsafe { _mm_shuffle_ps(self, self, 0b01_00_11_10) }
        }
        #[inline(always)]
        fn eq_mask(self, o: Self) -> u32 {
            unsafe { _mm_movemask_ps(_mm_cmpeq_ps(self, o)) as u32 }
        }
    }

    /// [`super::nearest_corners`] with SSE2.
    #[inline(always)]
    pub fn nearest_corners(d: Vec3A, qa: Vec3A, ta: Vec3A, qb: Vec3A, tb: Vec3A) -> usize {
        super::nearest_corners_in::<__m128>(d, qa, ta, qb, tb)
    }

    /// [`super::floor_i32`] of four values, `None` where a truncation is `i32::MIN` (out of
    /// range, NaN, or exactly −2³¹): there the scalar code saturates differently.
    #[inline(always)]
    #[allow(unused_unsafe)]
    pub fn floor4(v: [f32; 4]) -> Option<[i32; 4]> {
        unsafe {
            let x = _mm_loadu_ps(v.as_ptr());
            let t = _mm_cvttps_epi32(x);
            if _mm_movemask_epi8(_mm_cmpeq_epi32(t, _mm_set1_epi32(i32::MIN))) != 0 {
                return None;
            }
            // −1 in the lanes whose truncation lies above the value.
            let above = _mm_castps_si128(_mm_cmpgt_ps(_mm_cvtepi32_ps(t), x));
            let mut out = [0i32; 4];
            _mm_storeu_si128(out.as_mut_ptr().cast(), _mm_add_epi32(t, above));
            Some(out)
        }
    }
}

#[cfg(target_arch = "wasm32")]
mod imp {
    use super::Lanes;
    use glam::Vec3A;
    use std::arch::wasm32::*;

    impl Lanes for v128 {
        #[inline(always)]
        fn new(a: f32, b: f32, c: f32, d: f32) -> Self {
            f32x4(a, b, c, d)
        }
        #[inline(always)]
        fn splat(x: f32) -> Self {
            f32x4_splat(x)
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            f32x4_add(self, o)
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            f32x4_sub(self, o)
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            f32x4_mul(self, o)
        }
        /// `f32x4_pmin(a, b)` is `b < a ? b : a`.
        #[inline(always)]
        fn pmin(self, o: Self) -> Self {
            f32x4_pmin(self, o)
        }
        #[inline(always)]
        fn swap_pairs(self) -> Self {
            i32x4_shuffle::<1, 0, 3, 2>(self, self)
        }
        #[inline(always)]
        fn swap_halves(self) -> Self {
            i32x4_shuffle::<2, 3, 0, 1>(self, self)
        }
        #[inline(always)]
        fn eq_mask(self, o: Self) -> u32 {
            i32x4_bitmask(f32x4_eq(self, o)) as u32
        }
    }

    /// [`super::nearest_corners`] with simd128.
    #[inline(always)]
    pub fn nearest_corners(d: Vec3A, qa: Vec3A, ta: Vec3A, qb: Vec3A, tb: Vec3A) -> usize {
        super::nearest_corners_in::<v128>(d, qa, ta, qb, tb)
    }

    /// [`super::floor_i32`] of four values, `None` where a truncation is `i32::MIN` (there
    /// the scalar code's subtraction saturates). `i32x4_trunc_sat_f32x4` is Rust's `as`.
    #[inline(always)]
    pub fn floor4(v: [f32; 4]) -> Option<[i32; 4]> {
        let x = f32x4(v[0], v[1], v[2], v[3]);
        let t = i32x4_trunc_sat_f32x4(x);
        if i32x4_bitmask(i32x4_eq(t, i32x4_splat(i32::MIN))) != 0 {
            return None;
        }
        // −1 in the lanes whose truncation lies above the value.
        let r = i32x4_add(t, f32x4_gt(f32x4_convert_i32x4(t), x));
        Some([
            i32x4_extract_lane::<0>(r),
            i32x4_extract_lane::<1>(r),
            i32x4_extract_lane::<2>(r),
            i32x4_extract_lane::<3>(r),
        ])
    }
}

#[cfg(not(any(target_arch = "x86_64", target_arch = "wasm32")))]
mod imp {
    pub(super) use super::nearest_corners_scan as nearest_corners;

    /// No lanes here: the scalar floors.
    pub fn floor4(_: [f32; 4]) -> Option<[i32; 4]> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::rng::Rng;

    #[test]
    fn lanes_match_the_scan() {
        let mut rng = Rng::new(12345);
        for round in 0..200_000 {
            // Coarse values (ties are common), ordinary ones, huge ones (overflow to
            // infinity), tiny ones, and NaN.
            let mut value = || {
                let u = rng.next_f32() * 2.0 - 1.0;
                match rng.below(16) {
                    0..=4 => (u * 4.0).round() * 0.25,
                    5..=10 => u,
                    11 => u * 1e20,
                    12 => u * 1e-20,
                    13 => f32::INFINITY,
                    14 if round % 3 == 0 => f32::NAN,
                    _ => u * 3.0,
                }
            };
            let mut vec = || Vec3A::new(value(), value(), value());
            let d = vec();
            let (qa, ta, qb, tb) = (vec(), vec(), vec(), vec());
            assert_eq!(
                nearest_corners(d, qa, ta, qb, tb),
                nearest_corners_scan(d, qa, ta, qb, tb),
                "{d:?} {qa:?} {ta:?} {qb:?} {tb:?}"
            );
        }
        let nan = Vec3A::splat(f32::NAN);
        assert_eq!(nearest_corners(nan, nan, nan, nan, nan), 0);
    }

    #[test]
    fn floor4_matches_floor_i32() {
        let special = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            -1.0,
            2_147_483_520.0,
            2_147_483_648.0,
            -2_147_483_648.0,
            -2_147_483_904.0,
            1e20,
            -1e20,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        let mut rng = Rng::new(777);
        for _ in 0..200_000 {
            let mut value = || {
                let u = rng.next_f32() * 2.0 - 1.0;
                match rng.below(8) {
                    0 => special[rng.below(special.len())],
                    1 => (u * 64.0).round() * 0.5,
                    2 => u * 1e9,
                    _ => u * 100.0,
                }
            };
            let v = [value(), value(), value(), value()];
            assert_eq!(floor4(v), v.map(floor_i32), "{v:?}");
        }
    }
}
