//! Element-wise functions of the CPU kernels, written without branches, libm calls or
//! float-to-int conversions so that loops over them vectorise (SSE/AVX natively, simd128 in
//! wasm); flex calls scalar libm functions for them, one element at a time.

/// e^x for x ≤ 0 to within 2 ulp (Cephes' expf: x = n·ln 2 + r, |r| ≤ ln 2 / 2, a degree-5
/// polynomial for e^r, 2^n from the exponent bits), branch-free and without float-to-int
/// conversions so that loops over it vectorise (SSE/AVX natively, simd128 in wasm). Below
/// -87.3 (e^x under f32's normal range) it returns 0, as the softmax of a score that far
/// below the maximum is.
#[inline(always)]
pub(super) fn exp_nonpositive(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // t = 1.5·2^23 + n: adding 1.5·2^23 rounds x·log2(e) to the nearest integer n, which
    // then sits in the low bits of t's mantissa.
    const ROUND: f32 = 12_582_912.0;
    let xc = if x > -87.0 { x } else { -87.0 };
    let t = xc * LOG2E + ROUND;
    let n = t - ROUND;
    let r = xc - n * LN2_HI - n * LN2_LO;
    let mut p = 1.987_569_1e-4;
    p = p * r + 1.398_199_9e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 1.666_666_5e-1;
    p = p * r + 0.5;
    let er = p * r * r + r + 1.0;
    let n_bits = t.to_bits().wrapping_sub(ROUND.to_bits());
    let two_n = f32::from_bits(n_bits.wrapping_add(127) << 23);
    if x < -87.3 {
        0.0
    } else {
        er * two_n
    }
}

/// GELU, x·Φ(x) = ½·x·(1 + erf(x/√2)): burn's `gelu` (Section 4.1's MLPs), with the
/// rational erf of Eigen and XLA (odd degree-13 over even degree-8 polynomial on [-4, 4],
/// ±1 beyond, where erf is 1 in f32) in place of libm's erff.
#[inline(always)]
pub(super) fn gelu(x: f32) -> f32 {
    0.5 * x * (1.0 + erf(x * std::f32::consts::FRAC_1_SQRT_2))
}

#[inline(always)]
fn erf(x: f32) -> f32 {
    let x = if x > 4.0 { 4.0 } else { x };
    let x = if x < -4.0 { -4.0 } else { x };
    let x2 = x * x;
    let mut p = -2.726_142_3e-10;
    p = p * x2 + 2.770_681_4e-8;
    p = p * x2 - 2.101_024e-6;
    p = p * x2 - 5.692_506_4e-5;
    p = p * x2 - 7.349_906_3e-4;
    p = p * x2 - 2.954_6e-3;
    p = p * x2 - 1.609_603_3e-2;
    let mut q = -1.456_607_2e-5;
    q = q * x2 - 2.133_740_6e-4;
    q = q * x2 - 1.682_827e-3;
    q = q * x2 - 7.373_329e-3;
    q = q * x2 - 1.426_473_9e-2;
    x * p / q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_matches_std_to_two_ulp() {
        let mut worst = 0.0f32;
        for i in 0..=200_000 {
            let x = -87.0 * i as f32 / 200_000.0;
            let (got, want) = (exp_nonpositive(x), x.exp());
            worst = worst.max((got - want).abs() / want);
        }
        assert!(worst < 2.5e-7, "relative error {worst}");
        assert_eq!(exp_nonpositive(-100.0), 0.0);
        assert_eq!(exp_nonpositive(0.0), 1.0);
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
        let mut worst = 0.0f64;
        for i in -6000..=6000 {
            let x = i as f64 / 1000.0;
            let want = 0.5 * x * (1.0 + erf64(x / std::f64::consts::SQRT_2));
            worst = worst.max((gelu(x as f32) as f64 - want).abs() / x.abs().max(1.0));
        }
        assert!(
            worst < 3e-7,
            "max error {worst} (relative above 1, absolute below)"
        );
    }
}
