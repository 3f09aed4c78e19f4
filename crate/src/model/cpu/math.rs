//! Element-wise functions of the CPU kernels, written without branches, libm calls or
//! float-to-int conversions so that loops over them vectorise (SSE/AVX natively, simd128 in
//! wasm); flex calls scalar libm functions for them, one element at a time.

/// How a kernel computes a·b + c: [`Fused`], one rounding with the FMA instruction (in
/// functions compiled for x86-64's FMA, see [`has_avx2_fma`]), or [`Separate`], a product
/// then a sum (the x86-64 baseline and wasm, whose simd128 has no FMA: there `mul_add`
/// would be a libm call per element).
pub(super) trait MulAdd {
    /// a·b + c.
    fn mul_add(a: f32, b: f32, c: f32) -> f32;
}

/// a·b + c with one rounding ([`MulAdd`]).
#[cfg(any(target_arch = "x86_64", test))]
pub(super) struct Fused;

/// a·b + c as a product then a sum ([`MulAdd`]).
pub(super) struct Separate;

#[cfg(any(target_arch = "x86_64", test))]
impl MulAdd for Fused {
    #[inline(always)]
    fn mul_add(a: f32, b: f32, c: f32) -> f32 {
        a.mul_add(b, c)
    }
}

impl MulAdd for Separate {
    #[inline(always)]
    fn mul_add(a: f32, b: f32, c: f32) -> f32 {
        a * b + c
    }
}

/// Whether this CPU runs the kernels compiled for AVX2 with FMA (8 lanes and [`Fused`]
/// instead of the x86-64 baseline's 4 lanes and [`Separate`]).
#[cfg(target_arch = "x86_64")]
pub(super) fn has_avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// e^x for x ≤ 0 to within 2 ulp (Cephes' expf: x = n·ln 2 + r, |r| ≤ ln 2 / 2, a degree-5
/// polynomial for e^r, 2^n from the exponent bits), branch-free and without float-to-int
/// conversions so that loops over it vectorise (SSE/AVX natively, simd128 in wasm). Below
/// -87.3 (e^x under f32's normal range) it returns 0, as the softmax of a score that far
/// below the maximum is.
#[inline(always)]
pub(super) fn exp_nonpositive<M: MulAdd>(x: f32) -> f32 {
    let mut lanes = [x];
    exp_nonpositive_lanes::<M, 1>(&mut lanes);
    lanes[0]
}

/// [`exp_nonpositive`] of each of `N` values in place, stage by stage across all of them:
/// each step of the polynomial is then `N / 8` independent vector operations, where one
/// value after another would wait on the latency of a chain of 14 dependent ones. The same
/// operations per value, so the same numbers as [`exp_nonpositive`] with the same `M`.
#[inline(always)]
pub(super) fn exp_nonpositive_lanes<M: MulAdd, const N: usize>(x: &mut [f32; N]) {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // t = 1.5·2^23 + n: adding 1.5·2^23 rounds x·log2(e) to the nearest integer n, which
    // then sits in the low bits of t's mantissa.
    const ROUND: f32 = 12_582_912.0;
    const POLY: [f32; 5] = [
        1.398_199_9e-3,
        8.333_452e-3,
        4.166_579_6e-2,
        1.666_666_5e-1,
        0.5,
    ];
    let mut t = [0.0f32; N];
    let mut r = [0.0f32; N];
    for i in 0..N {
        let xc = if x[i] > -87.0 { x[i] } else { -87.0 };
        t[i] = M::mul_add(xc, LOG2E, ROUND);
        let n = t[i] - ROUND;
        r[i] = M::mul_add(-n, LN2_LO, M::mul_add(-n, LN2_HI, xc));
    }
    let mut p = [1.987_569_1e-4f32; N];
    for c in POLY {
        for i in 0..N {
            p[i] = M::mul_add(p[i], r[i], c);
        }
    }
    for i in 0..N {
        let er = M::mul_add(p[i] * r[i], r[i], r[i]) + 1.0;
        let n_bits = t[i].to_bits().wrapping_sub(ROUND.to_bits());
        let two_n = f32::from_bits(n_bits.wrapping_add(127) << 23);
        x[i] = if x[i] < -87.3 { 0.0 } else { er * two_n };
    }
}

/// [`gelu`] of every value in place, compiled for AVX2 with FMA where the CPU has them
/// ([`has_avx2_fma`]).
#[cfg(target_arch = "x86_64")]
pub(super) fn gelu_in_place(values: &mut [f32]) {
    #[target_feature(enable = "avx2,fma")]
    fn avx2_fma(values: &mut [f32]) {
        gelu_each::<Fused>(values)
    }
    if has_avx2_fma() {
        // SAFETY: the CPU has AVX2 and FMA (checked on the line above).
        unsafe { avx2_fma(values) }
    } else {
        gelu_each::<Separate>(values)
    }
}

/// [`gelu`] of every value in place (wasm: simd128 is on for the whole build).
#[cfg(not(target_arch = "x86_64"))]
pub(super) fn gelu_in_place(values: &mut [f32]) {
    gelu_each::<Separate>(values)
}

#[inline(always)]
fn gelu_each<M: MulAdd>(values: &mut [f32]) {
    for v in values.iter_mut() {
        *v = gelu::<M>(*v);
    }
}

/// GELU, x·Φ(x) = ½·x·(1 + erf(x/√2)): burn's `gelu` (Section 4.1's MLPs), with the
/// rational erf of Eigen and XLA (odd degree-13 over even degree-8 polynomial on [-4, 4],
/// ±1 beyond, where erf is 1 in f32) in place of libm's erff.
#[inline(always)]
pub(super) fn gelu<M: MulAdd>(x: f32) -> f32 {
    let half_x = 0.5 * x;
    M::mul_add(
        half_x,
        erf::<M>(x * std::f32::consts::FRAC_1_SQRT_2),
        half_x,
    )
}

#[inline(always)]
fn erf<M: MulAdd>(x: f32) -> f32 {
    let x = if x > 4.0 { 4.0 } else { x };
    let x = if x < -4.0 { -4.0 } else { x };
    let x2 = x * x;
    let mut p = -2.726_142_3e-10;
    p = M::mul_add(p, x2, 2.770_681_4e-8);
    p = M::mul_add(p, x2, -2.101_024e-6);
    p = M::mul_add(p, x2, -5.692_506_4e-5);
    p = M::mul_add(p, x2, -7.349_906_3e-4);
    p = M::mul_add(p, x2, -2.954_6e-3);
    p = M::mul_add(p, x2, -1.609_603_3e-2);
    let mut q = -1.456_607_2e-5;
    q = M::mul_add(q, x2, -2.133_740_6e-4);
    q = M::mul_add(q, x2, -1.682_827e-3);
    q = M::mul_add(q, x2, -7.373_329e-3);
    q = M::mul_add(q, x2, -1.426_473_9e-2);
    x * p / q
}

/// `values` folded with `op` from `init` in `N` interleaved partial results (independent
/// chains the compiler keeps in SIMD registers), then the partial results folded in order.
#[inline(always)]
pub(super) fn fold<const N: usize>(values: &[f32], init: f32, op: impl Fn(f32, f32) -> f32) -> f32 {
    let mut partial = [init; N];
    let steps = values.chunks_exact(N);
    let rest = steps.remainder();
    for step in steps {
        for (p, &v) in partial.iter_mut().zip(step) {
            *p = op(*p, v);
        }
    }
    let head = rest.iter().fold(init, |a, &v| op(a, v));
    partial.into_iter().fold(head, op)
}

/// Σ aᵢ·bᵢ in 8 partial sums (one SIMD register).
#[inline(always)]
pub(super) fn dot(a: &[f32], b: &[f32]) -> f32 {
    const N: usize = 8;
    let mut partial = [0.0f32; N];
    let (steps_a, steps_b) = (a.chunks_exact(N), b.chunks_exact(N));
    let rest: f32 = steps_a
        .remainder()
        .iter()
        .zip(steps_b.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in steps_a.zip(steps_b) {
        for ((p, &x), &y) in partial.iter_mut().zip(x).zip(y) {
            *p += x * y;
        }
    }
    partial.into_iter().fold(rest, |s, p| s + p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folds_and_dots_match_sequential_sums() {
        let a: Vec<f32> = (0..43).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..43).map(|i| (i as f32 * 0.11).cos()).collect();
        let sum: f32 = a.iter().sum();
        assert!((fold::<8>(&a, 0.0, |x, y| x + y) - sum).abs() < 1e-5);
        let max = a.iter().copied().fold(f32::MIN, f32::max);
        assert_eq!(fold::<32>(&a, f32::NEG_INFINITY, f32::max), max);
        let d: f32 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        assert!((dot(&a, &b) - d).abs() < 1e-5);
        assert_eq!(dot(&[], &[]), 0.0);
    }

    /// Both ways of computing a·b + c ([`MulAdd`]) within 2 ulp of std's exp, and the
    /// lanes version giving the one-value version's numbers.
    #[test]
    fn exp_matches_std_to_two_ulp() {
        fn check<M: MulAdd>() {
            let mut worst = 0.0f32;
            for i in 0..=200_000 {
                let x = -87.0 * i as f32 / 200_000.0;
                let (got, want) = (exp_nonpositive::<M>(x), x.exp());
                worst = worst.max((got - want).abs() / want);
            }
            assert!(worst < 2.5e-7, "relative error {worst}");
            assert_eq!(exp_nonpositive::<M>(-100.0), 0.0);
            assert_eq!(exp_nonpositive::<M>(0.0), 1.0);
            let mut lanes: [f32; 4] = [-0.5, -3.0, -100.0, 0.0];
            let want = lanes.map(exp_nonpositive::<M>);
            exp_nonpositive_lanes::<M, 4>(&mut lanes);
            assert_eq!(lanes, want);
        }
        check::<Separate>();
        check::<Fused>();
    }

    /// Against GELU with erf from its Maclaurin series in f64 (Abramowitz & Stegun 7.1.5;
    /// 200 terms are exact to ~1e-10 for |x| ≤ 4.3): within a few f32 ulp on [-6, 6].
    #[test]
    fn gelu_matches_the_exact_erf() {
        fn erf64(x: f64) -> f64 {
            let (mut sum, mut term) = (0.0, x);
            for n in 0..200 {
                sum += term / (2 * n + 1) as f64;
                term *= -x * x / (n + 1) as f64;
            }
            sum * 2.0 / std::f64::consts::PI.sqrt()
        }
        fn worst<M: MulAdd>(erf64: impl Fn(f64) -> f64) -> f64 {
            let mut worst = 0.0f64;
            for i in -6000..=6000 {
                let x = i as f64 / 1000.0;
                let want = 0.5 * x * (1.0 + erf64(x / std::f64::consts::SQRT_2));
                worst = worst.max((gelu::<M>(x as f32) as f64 - want).abs() / x.abs().max(1.0));
            }
            worst
        }
        for worst in [worst::<Separate>(erf64), worst::<Fused>(erf64)] {
            assert!(
                worst < 3e-7,
                "max error {worst} (relative above 1, absolute below)"
            );
        }
    }
}
