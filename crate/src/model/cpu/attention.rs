//! Multi-head attention of many query rows over one shared context: the decoder's
//! cross-attention to the latent Z (Section 4.2), where every query of a chunk reads the
//! same keys and values, and the encoder's attention over its point sets (Section 4.1).
//! Computes what burn's fused `attention` op computes, softmax(q·kᵀ/√d_h)·v per head, in
//! blocks of rows with the gemm kernels flex itself uses and a softmax whose exp is
//! vectorised (flex's is a scalar libm call per score: 4,096 per decoded query, most of the
//! decoder's time). Natively the blocks run on rayon's threads.

use burn::tensor::{Device, Tensor, TensorData};

use super::math::{self, exp_nonpositive, exp_nonpositive_lanes};
use super::matmul::{matmul, View};
use super::runs_here;
use crate::model::layers::KeysValues;

/// Query rows per block: the block's scores (`ROWS × tokens` floats) stay in L2.
const ROWS: usize = 64;

/// Whether [`attend`] runs for queries on `device` over `kv`: inference on the CPU backend,
/// one context shared by all queries.
pub(crate) fn applies(device: &Device, kv: &KeysValues) -> bool {
    runs_here(device) && kv.keys.dims()[0] == 1
}

/// Queries `q` `[b, tq, d]` (projected, heads side by side in the last axis) attend over the
/// shared context `kv` (`[1, heads, tk, d / heads]`), giving the heads' outputs side by side
/// `[b, tq, d]` (before the output projection). `None` when a tensor cannot be read as f32
/// (the caller then uses burn's op).
pub(crate) fn attend(q: Tensor<3>, kv: &KeysValues) -> Option<Tensor<3>> {
    let device = q.device();
    let [b, tq, d] = q.dims();
    let [_, heads, tokens, head_dim] = kv.keys.dims();
    let read = |t: TensorData| t.try_into_vec::<f32>().ok();
    let q = read(q.into_data())?;
    let keys = read(kv.keys.clone().into_data())?;
    let values = read(kv.values.clone().into_data())?;
    let context = Context {
        keys: &keys,
        values: &values,
        heads,
        tokens,
        head_dim,
    };
    let mut out = vec![0.0f32; b * tq * d];
    for_each_block(&q, &mut out, d, &context);
    Some(Tensor::from_data(TensorData::new(out, [b, tq, d]), &device))
}

/// Keys and values `[heads, tokens, head_dim]`, row-major.
pub(super) struct Context<'a> {
    pub(super) keys: &'a [f32],
    pub(super) values: &'a [f32],
    pub(super) heads: usize,
    pub(super) tokens: usize,
    pub(super) head_dim: usize,
}

#[cfg(not(target_arch = "wasm32"))]
fn for_each_block(q: &[f32], out: &mut [f32], d: usize, context: &Context) {
    use rayon::prelude::*;
    out.par_chunks_mut(ROWS * d)
        .zip(q.par_chunks(ROWS * d))
        .for_each_init(Vec::new, |scores, (out, q)| block(q, out, context, scores));
}

#[cfg(target_arch = "wasm32")]
fn for_each_block(q: &[f32], out: &mut [f32], d: usize, context: &Context) {
    let mut scores = Vec::new();
    for (out, q) in out.chunks_mut(ROWS * d).zip(q.chunks(ROWS * d)) {
        block(q, out, context, &mut scores);
    }
}

/// One block of query rows `q` `[rows, d]` into `out` `[rows, d]`, head by head: scores by
/// gemm, softmax per row, weighted values by gemm. `scores` is scratch space.
pub(super) fn block(q: &[f32], out: &mut [f32], c: &Context, scores: &mut Vec<f32>) {
    let (dh, tk) = (c.head_dim, c.tokens);
    let d = c.heads * dh;
    let rows = q.len() / d;
    let scale = 1.0 / (dh as f32).sqrt();
    scores.resize(rows * tk, 0.0);
    let queries = View::rows(q, rows, d);
    for h in 0..c.heads {
        let keys = View::rows(&c.keys[h * tk * dh..], tk, dh);
        let values = View::rows(&c.values[h * tk * dh..], tk, dh);
        let q_h = queries.columns(h * dh, dh);
        matmul(scores, tk, q_h, keys.transposed(), false);
        softmax_rows(scores, tk, scale);
        matmul(
            &mut out[h * dh..],
            d,
            View::rows(scores, rows, tk),
            values,
            false,
        );
    }
}

/// [`softmax`] of each `tk`-long row of `scores`, compiled for AVX2 where the CPU has it
/// (8 lanes instead of the x86-64 baseline's 4): the same operations in the same order,
/// so the same numbers.
#[cfg(target_arch = "x86_64")]
fn softmax_rows(scores: &mut [f32], tk: usize, scale: f32) {
    #[target_feature(enable = "avx2")]
    fn avx2(scores: &mut [f32], tk: usize, scale: f32) {
        softmax_rows_portable(scores, tk, scale)
    }
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked on the line above).
        unsafe { avx2(scores, tk, scale) }
    } else {
        softmax_rows_portable(scores, tk, scale)
    }
}

/// [`softmax`] of each `tk`-long row of `scores` (wasm: simd128 is on for the whole build).
#[cfg(not(target_arch = "x86_64"))]
fn softmax_rows(scores: &mut [f32], tk: usize, scale: f32) {
    softmax_rows_portable(scores, tk, scale)
}

#[inline(always)]
fn softmax_rows_portable(scores: &mut [f32], tk: usize, scale: f32) {
    for row in scores.chunks_exact_mut(tk) {
        softmax(row, scale);
    }
}

/// `row ← softmax(row · scale)` in place, in the order of burn-flex's attention (scale, then
/// subtract the row maximum, exp, divide by the sum); `scale` is positive, so the maximum
/// of the scaled row is the scaled maximum, rounding included. The exp pass runs
/// [`UNROLL`] scores per step ([`exp_nonpositive_lanes`]) and sums them in as many
/// partial sums.
#[inline(always)]
pub(super) fn softmax(row: &mut [f32], scale: f32) {
    let max =
        math::fold::<UNROLL>(row, f32::NEG_INFINITY, |a, b| if b > a { b } else { a }) * scale;
    let mut partial = [0.0f32; UNROLL];
    let mut steps = row.chunks_exact_mut(UNROLL);
    for step in &mut steps {
        let step: &mut [f32; UNROLL] = step.try_into().expect("chunks_exact gives UNROLL");
        for s in step.iter_mut() {
            *s = *s * scale - max;
        }
        exp_nonpositive_lanes(step);
        for (p, &s) in partial.iter_mut().zip(step.iter()) {
            *p += s;
        }
    }
    let mut total = 0.0;
    for s in steps.into_remainder() {
        *s = exp_nonpositive(*s * scale - max);
        total += *s;
    }
    let inv = 1.0 / (total + partial.iter().sum::<f32>());
    for s in row.iter_mut() {
        *s *= inv;
    }
}

/// Scores per step of the softmax: four 8-lane vectors.
const UNROLL: usize = 32;

#[cfg(test)]
mod tests {
    use burn::tensor::module::attention;
    use burn::tensor::ops::AttentionModuleOptions;

    use super::*;
    use crate::rng::Rng;

    fn random(shape: [usize; 4], rng: &mut Rng, device: &Device) -> Tensor<4> {
        let n = shape.iter().product();
        let v: Vec<f32> = (0..n).map(|_| rng.next_f32() * 4.0 - 2.0).collect();
        Tensor::from_data(TensorData::new(v, shape), device)
    }

    /// Blocks of rows (a partial last block), a row length that is no multiple of the
    /// lanes: the same numbers as burn's fused op.
    #[test]
    fn equals_burns_attention() {
        let device = Device::flex();
        let mut rng = Rng::new(3);
        let (b, tq, heads, dh, tk) = (3, 50, 4, 8, 37);
        let q = random([b, heads, tq, dh], &mut rng, &device);
        let kv = KeysValues {
            keys: random([1, heads, tk, dh], &mut rng, &device),
            values: random([1, heads, tk, dh], &mut rng, &device),
        };
        assert!(applies(&device, &kv));
        let expand = |t: &Tensor<4>| t.clone().expand([b, heads, tk, dh]);
        let want = attention(
            q.clone(),
            expand(&kv.keys),
            expand(&kv.values),
            None,
            None,
            AttentionModuleOptions::default(),
        )
        .swap_dims(1, 2)
        .reshape([b, tq, heads * dh]);
        let q = q.swap_dims(1, 2).reshape([b, tq, heads * dh]);
        let got = attend(q, &kv).unwrap();
        let (got, want) = (got.into_data(), want.into_data());
        let (got, want) = (
            got.as_slice::<f32>().unwrap(),
            want.as_slice::<f32>().unwrap(),
        );
        let diff = got
            .iter()
            .zip(want)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(diff < 1e-5, "max abs diff {diff}");
    }

    #[test]
    fn softmax_sums_to_one_and_keeps_order() {
        let mut row: Vec<f32> = (0..37).map(|i| (i as f32 * 0.7).sin() * 9.0).collect();
        let before = row.clone();
        softmax(&mut row, 0.5);
        let sum: f32 = row.iter().sum();
        assert!((sum - 1.0).abs() < 1e-6, "sum {sum}");
        let max = before.iter().copied().fold(f32::MIN, f32::max);
        let denom: f32 = before.iter().map(|s| ((s - max) * 0.5).exp()).sum();
        for (p, s) in row.iter().zip(&before) {
            assert!((p - ((s - max) * 0.5).exp() / denom).abs() < 1e-6);
        }
    }
}
