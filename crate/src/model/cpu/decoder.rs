//! The Dual-Query Decoder (Section 4.2) for inference on the CPU backend, on host slices:
//! the same function as [`Decoder`]'s tensor code (the point embedding, the local context
//! of eq. 8, the cross-attention layers to Z, the heads), run block by block. A block of
//! [`BLOCK`] queries goes through every layer while its activations stay in cache, with
//! no tensor op's fresh buffers, copies and page faults (a third of the tensor path's time
//! on 100K faces). The distinct elements of a chunk's neighbourhoods are embedded and
//! projected once per chunk. Natively the blocks run on rayon's threads; in wasm one after
//! another.

use std::ops::Range;

use burn::nn::{LayerNorm, Linear};
use burn::tensor::Tensor;

use super::attention::{self, softmax, Context, Scratch};
use super::matmul::{matmul, View};
use super::{math, runs_here};
use crate::model::layers::{Block, PointEmbed};
use crate::model::net::{finite_shape, Decoder, Head, Latent};
use crate::model::predict::DistinctTokens;
use crate::query::{QuerySet, FEATURES, SHAPE_FEATURES};

/// Queries per block: a block's widest activation (its scores over the tokens of Z, one
/// head at a time) is 512 KiB, inside a core's L2; 64 measured 7% slower on 100K faces
/// (more packing of the weights per product).
const BLOCK: usize = 256;

/// LayerNorm's ε: burn's default (`LayerNormConfig`), which every norm of the network uses.
const EPSILON: f32 = 1e-5;

/// The decoder's weights and the latent Z's keys and values, read to the host once per
/// mesh ([`HostDecoder::new`]).
pub(crate) struct HostDecoder {
    embed: Embed,
    edge: Branch,
    face: Branch,
    layers: Vec<HostBlock>,
    latent: Vec<(Vec<f32>, Vec<f32>)>,
    heads: usize,
    z_tokens: usize,
    w_prior: f32,
}

impl HostDecoder {
    /// The host form of `decoder` with the keys and values of `latent`; `None` unless the
    /// tensors are on the CPU backend for inference (no autodiff) and read as f32.
    pub(crate) fn new(decoder: &Decoder, latent: &Latent) -> Option<HostDecoder> {
        if !runs_here(&decoder.edge_shape.weight.val().device()) {
            return None;
        }
        let mut kv = Vec::with_capacity(latent.layers.len());
        let mut shape = None;
        for layer in &latent.layers {
            let [one, heads, tokens, _] = layer.keys.dims();
            if one != 1 {
                return None;
            }
            shape = Some((heads, tokens));
            kv.push((host(layer.keys.clone())?, host(layer.values.clone())?));
        }
        let (heads, z_tokens) = shape?;
        Some(HostDecoder {
            embed: Embed::new(&decoder.embed)?,
            edge: Branch::new(&decoder.edge_shape, &decoder.edge_local, &decoder.edge_head)?,
            face: Branch::new(&decoder.face_shape, &decoder.face_local, &decoder.face_head)?,
            layers: decoder
                .layers
                .iter()
                .map(HostBlock::new)
                .collect::<Option<_>>()?,
            latent: kv,
            heads,
            z_tokens,
            w_prior: decoder.w_prior,
        })
    }

    /// [`Decoder::edge_logits`] of the queries `rows` of `set`, W_prior added where
    /// `gamma` (one flag per query of `set`) is set (eq. 9), `chunk` queries at a time.
    pub(crate) fn edge_logits(
        &self,
        set: &QuerySet,
        gamma: &[bool],
        rows: Range<usize>,
        chunk: usize,
    ) -> Vec<f32> {
        let mut logits = self.decode(&self.edge, set, rows.clone(), chunk);
        for (l, &g) in logits.iter_mut().zip(&gamma[rows]) {
            *l += if g { self.w_prior } else { 0.0 };
        }
        logits
    }

    /// The face head's complex weights of the candidate crosses (`[rows.len(), 2 ·
    /// CANDIDATES]`) of the queries `rows` of `set`, before [`Decoder::face_coeffs`]' sum
    /// into each face's cross; `chunk` queries at a time.
    pub(crate) fn face_weights(
        &self,
        set: &QuerySet,
        rows: Range<usize>,
        chunk: usize,
    ) -> Vec<f32> {
        self.decode(&self.face, set, rows, chunk)
    }

    /// The branch's head outputs for the queries `rows` of `set`, chunk by chunk from
    /// `rows.start`: the distinct elements of a chunk's neighbourhoods are embedded and
    /// projected once (in blocks of rows), then its queries run in blocks.
    fn decode(
        &self,
        branch: &Branch,
        set: &QuerySet,
        rows: Range<usize>,
        chunk: usize,
    ) -> Vec<f32> {
        let mut out = Vec::new();
        let mut elements = Elements::default();
        for start in rows.clone().step_by(chunk.max(1)) {
            let end = start.saturating_add(chunk).min(rows.end);
            let tokens = DistinctTokens::build(set, start, end);
            let shape = finite_shape(set, start, end);
            elements.fill(&self.embed, &branch.local, &tokens.elements);
            let blocks = in_blocks(end - start, |rows| {
                self.decode_block(branch, &tokens, rows, &elements, &shape)
            });
            out.extend(blocks.into_iter().flatten());
        }
        out
    }

    /// Query rows `rows` of a chunk through the branch: the query token plus its shape
    /// descriptor, the masked local attention over its elements, the layers over Z, the
    /// head.
    fn decode_block(
        &self,
        branch: &Branch,
        tokens: &DistinctTokens,
        rows: Range<usize>,
        elements: &Elements,
        shape: &[f32],
    ) -> Vec<f32> {
        let b = rows.len();
        let width = branch.shape.outputs;
        let mut x = branch.shape.forward(
            &shape[rows.start * SHAPE_FEATURES..rows.end * SHAPE_FEATURES],
            b,
        );
        for (row, &q) in x.chunks_exact_mut(width).zip(&tokens.queries[rows.clone()]) {
            for (a, &e) in row.iter_mut().zip(&elements.tokens[q * width..][..width]) {
                *a += e;
            }
        }
        let t = tokens.tokens.len() / tokens.queries.len();
        let slots = Slots {
            rows: &tokens.tokens[rows.start * t..rows.end * t],
            bias: &tokens.bias[rows.start * t..rows.end * t],
            per_query: t,
        };
        let mut buffers = Buffers::default();
        branch.local.attend(&mut x, b, &mut buffers, |q, mixed| {
            local_attention(q, elements, &slots, self.heads, mixed)
        });
        let mut scratch = Scratch::default();
        for (layer, (keys, values)) in self.layers.iter().zip(&self.latent) {
            let context = Context {
                keys,
                values,
                heads: self.heads,
                tokens: self.z_tokens,
                head_dim: width / self.heads,
            };
            layer.attend(&mut x, b, &mut buffers, |q, mixed| {
                attention::block(q, mixed, &context, &mut scratch)
            });
        }
        branch.head.forward(&branch.head_norm.forward(&x, b), b)
    }
}

/// `f` of consecutive blocks of [`BLOCK`] rows out of `count`, in order: natively on
/// rayon's threads, in wasm one after another.
fn in_blocks<T: Send>(count: usize, f: impl Fn(Range<usize>) -> T + Sync + Send) -> Vec<T> {
    let blocks = (0..count.div_ceil(BLOCK)).map(|i| i * BLOCK..((i + 1) * BLOCK).min(count));
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        blocks.collect::<Vec<_>>().into_par_iter().map(f).collect()
    }
    #[cfg(target_arch = "wasm32")]
    blocks.map(f).collect()
}

/// The distinct elements of a chunk (`[u, width]` each): their tokens (the point
/// embedding) and the local block's keys and values of them.
#[derive(Default)]
struct Elements {
    tokens: Vec<f32>,
    keys: Vec<f32>,
    values: Vec<f32>,
}

impl Elements {
    /// Embeds `points` (`[u, 6]`) and projects them for `local`, in blocks of rows, into
    /// this store's buffers. The buffers are reused from chunk to chunk and each block
    /// writes its rows in place: fresh buffers of a chunk's size, grown by copies, cost
    /// more in page faults and copies than the embedding itself (a chunk's elements run to
    /// megabytes).
    fn fill(&mut self, embed: &Embed, local: &HostBlock, points: &[f32]) {
        let rows = points.len() / FEATURES;
        let width = embed.proj.outputs;
        for buffer in [&mut self.tokens, &mut self.keys, &mut self.values] {
            buffer.clear();
            buffer.resize(rows * width, 0.0);
        }
        // Block `block`'s rows of the three buffers.
        let fill_block =
            |block: usize, tokens: &mut [f32], keys: &mut [f32], values: &mut [f32]| {
                let start = block * BLOCK;
                let n = tokens.len() / width;
                embed.forward_into(&points[start * FEATURES..(start + n) * FEATURES], n, tokens);
                local.context_into(tokens, n, keys, values);
            };
        let size = BLOCK * width;
        #[cfg(not(target_arch = "wasm32"))]
        {
            use rayon::prelude::*;
            self.tokens
                .par_chunks_mut(size)
                .zip(self.keys.par_chunks_mut(size))
                .zip(self.values.par_chunks_mut(size))
                .enumerate()
                .for_each(|(block, ((t, k), v))| fill_block(block, t, k, v));
        }
        #[cfg(target_arch = "wasm32")]
        self.tokens
            .chunks_mut(size)
            .zip(self.keys.chunks_mut(size))
            .zip(self.values.chunks_mut(size))
            .enumerate()
            .for_each(|(block, ((t, k), v))| fill_block(block, t, k, v));
    }
}

/// The token slots of a block of queries: `per_query` rows of the chunk's elements per
/// query, with their additive masks.
struct Slots<'a> {
    rows: &'a [usize],
    bias: &'a [f32],
    per_query: usize,
}

/// The masked attention of eq. 8: each query's row of `q` (`[b, width]`, heads side by
/// side) over the keys and values of its own slots, into `mixed`.
fn local_attention(q: &[f32], elements: &Elements, slots: &Slots, heads: usize, mixed: &mut [f32]) {
    let t = slots.per_query;
    let b = slots.rows.len() / t;
    let width = q.len() / b.max(1);
    let dh = width / heads;
    let scale = 1.0 / (dh as f32).sqrt();
    let mut scores = vec![0.0f32; t];
    for i in 0..b {
        let rows = &slots.rows[i * t..][..t];
        let bias = &slots.bias[i * t..][..t];
        for h in 0..heads {
            // Head h's columns of a row.
            let band = |row: usize| row * width + h * dh..row * width + (h + 1) * dh;
            let qh = &q[band(i)];
            for ((s, &r), &m) in scores.iter_mut().zip(rows).zip(bias) {
                *s = math::dot(qh, &elements.keys[band(r)]) + m;
            }
            softmax(&mut scores, scale);
            let out = &mut mixed[band(i)];
            out.fill(0.0);
            for (&p, &r) in scores.iter().zip(rows) {
                for (o, &v) in out.iter_mut().zip(&elements.values[band(r)]) {
                    *o += p * v;
                }
            }
        }
    }
}

/// One branch of the decoder: the shape descriptor's projection, the local context block
/// (eq. 8) and the head.
struct Branch {
    shape: Dense,
    local: HostBlock,
    head_norm: Norm,
    head: Dense,
}

impl Branch {
    fn new(shape: &Linear, local: &Block, head: &Head) -> Option<Branch> {
        let shape = Dense::new(shape)?;
        (shape.inputs == SHAPE_FEATURES).then_some(())?;
        Some(Branch {
            shape,
            local: HostBlock::new(local)?,
            head_norm: Norm::new(&head.norm)?,
            head: Dense::new(&head.proj)?,
        })
    }
}

/// A pre-norm attention block ([`Block`]) on the host.
struct HostBlock {
    norm_q: Norm,
    norm_kv: Norm,
    q: Dense,
    k: Dense,
    v: Dense,
    out: Dense,
    norm_mlp: Norm,
    up: Dense,
    down: Dense,
}

impl HostBlock {
    fn new(block: &Block) -> Option<HostBlock> {
        Some(HostBlock {
            norm_q: Norm::new(&block.norm_q)?,
            norm_kv: Norm::new(&block.norm_kv)?,
            q: Dense::new(&block.attn.q)?,
            k: Dense::new(&block.attn.k)?,
            v: Dense::new(&block.attn.v)?,
            out: Dense::new(&block.attn.out)?,
            norm_mlp: Norm::new(&block.norm_mlp)?,
            up: Dense::new(&block.mlp.up)?,
            down: Dense::new(&block.mlp.down)?,
        })
    }

    /// [`Block::context`]: the keys and values of `rows` context rows, into `keys` and
    /// `values` (`[rows, width]` each).
    fn context_into(&self, context: &[f32], rows: usize, keys: &mut [f32], values: &mut [f32]) {
        let n = self.norm_kv.forward(context, rows);
        self.k.forward_into(&n, rows, keys);
        self.v.forward_into(&n, rows, values);
    }

    /// [`Block::attend`] on `rows` rows of `x`, in place: `mix` turns the projected
    /// queries into the heads' outputs (the attention over this block's context). The
    /// intermediate rows go to `buffers`, which the blocks of one batch of rows share.
    fn attend(
        &self,
        x: &mut [f32],
        rows: usize,
        buffers: &mut Buffers,
        mix: impl FnOnce(&[f32], &mut [f32]),
    ) {
        let Buffers {
            normed,
            q,
            mixed,
            projected,
            hidden,
        } = buffers;
        let normed = fit(normed, rows * self.q.inputs);
        let q = fit(q, rows * self.q.outputs);
        let mixed = fit(mixed, rows * self.q.outputs);
        let projected = fit(projected, rows * self.out.outputs);
        let hidden = fit(hidden, rows * self.up.outputs);
        self.norm_q.forward_into(x, rows, normed);
        self.q.forward_into(normed, rows, q);
        mixed.fill(0.0);
        mix(q, mixed);
        self.out.forward_into(mixed, rows, projected);
        add(x, projected);
        self.norm_mlp.forward_into(x, rows, normed);
        self.up.forward_into(normed, rows, hidden);
        math::gelu_in_place(hidden);
        self.down.forward_into(hidden, rows, projected);
        add(x, projected);
    }
}

/// The intermediate rows of [`HostBlock::attend`], kept from block to block of a batch of
/// query rows (fresh zeroed buffers for each of them cost more in page faults and
/// zeroing than the layer norms).
#[derive(Default)]
struct Buffers {
    normed: Vec<f32>,
    q: Vec<f32>,
    mixed: Vec<f32>,
    projected: Vec<f32>,
    hidden: Vec<f32>,
}

/// The first `len` floats of `buffer`, grown to hold them (what they hold is overwritten).
fn fit(buffer: &mut Vec<f32>, len: usize) -> &mut [f32] {
    if buffer.len() < len {
        buffer.resize(len, 0.0);
    }
    &mut buffer[..len]
}

/// `x ← x + y`, element-wise.
fn add(x: &mut [f32], y: &[f32]) {
    for (a, &b) in x.iter_mut().zip(y) {
        *a += b;
    }
}

/// The point embedding ([`PointEmbed`]) on the host.
struct Embed {
    proj: Dense,
    fourier: usize,
}

impl Embed {
    fn new(embed: &PointEmbed) -> Option<Embed> {
        let proj = Dense::new(&embed.proj)?;
        // The point, then the sine and the cosine of 3 coordinates × `fourier` phases.
        (proj.inputs == FEATURES + 2 * 3 * embed.fourier).then_some(())?;
        Some(Embed {
            proj,
            fourier: embed.fourier,
        })
    }

    /// `rows` points (`[rows, 6]`) to tokens (`[rows, width]`, into `tokens`): (point, sin
    /// of the phases, cos of the phases), the phase of coordinate c at frequency k being
    /// xyz_c · 2^k·π, then the projection.
    fn forward_into(&self, points: &[f32], rows: usize, tokens: &mut [f32]) {
        let f = self.fourier;
        let lifted_width = self.proj.inputs;
        let mut lifted = vec![0.0f32; rows * lifted_width];
        for (out, p) in lifted
            .chunks_exact_mut(lifted_width)
            .zip(points.chunks_exact(FEATURES))
        {
            out[..FEATURES].copy_from_slice(p);
            for c in 0..3 {
                for k in 0..f {
                    let phase = p[c] * ((1u32 << k) as f32 * std::f32::consts::PI);
                    out[FEATURES + c * f + k] = phase.sin();
                    out[FEATURES + 3 * f + c * f + k] = phase.cos();
                }
            }
        }
        self.proj.forward_into(&lifted, rows, tokens);
    }
}

/// A linear layer ([`Linear`]): `y = x·W + b`, W `[inputs, outputs]` row-major.
struct Dense {
    weight: Vec<f32>,
    bias: Vec<f32>,
    inputs: usize,
    outputs: usize,
}

impl Dense {
    fn new(linear: &Linear) -> Option<Dense> {
        let weight = linear.weight.val();
        let [inputs, outputs] = weight.dims();
        let bias = match &linear.bias {
            Some(b) => host(b.val())?,
            None => vec![0.0; outputs],
        };
        Some(Dense {
            weight: host(weight)?,
            bias,
            inputs,
            outputs,
        })
    }

    /// `rows` rows of `x` (`[rows, inputs]`) to `[rows, outputs]`.
    fn forward(&self, x: &[f32], rows: usize) -> Vec<f32> {
        let mut y = vec![0.0; rows * self.outputs];
        self.forward_into(x, rows, &mut y);
        y
    }

    /// [`Dense::forward`] into `y` (`[rows, outputs]`).
    fn forward_into(&self, x: &[f32], rows: usize, y: &mut [f32]) {
        for row in y.chunks_exact_mut(self.outputs).take(rows) {
            row.copy_from_slice(&self.bias);
        }
        matmul(
            y,
            self.outputs,
            View::rows(x, rows, self.inputs),
            View::rows(&self.weight, self.inputs, self.outputs),
            true,
        );
    }
}

/// A LayerNorm ([`LayerNorm`]) over each row: (x − mean) / √(var + ε) · γ + β, with the
/// population variance.
struct Norm {
    gamma: Vec<f32>,
    beta: Vec<f32>,
}

impl Norm {
    fn new(norm: &LayerNorm) -> Option<Norm> {
        let gamma = host(norm.gamma.val())?;
        let beta = match &norm.beta {
            Some(b) => host(b.val())?,
            None => vec![0.0; gamma.len()],
        };
        Some(Norm { gamma, beta })
    }

    /// `rows` rows of `x` normalised.
    fn forward(&self, x: &[f32], rows: usize) -> Vec<f32> {
        let mut out = vec![0.0f32; rows * self.gamma.len()];
        self.forward_into(x, rows, &mut out);
        out
    }

    /// [`Norm::forward`] into `out` (`[rows, width]`).
    fn forward_into(&self, x: &[f32], rows: usize, out: &mut [f32]) {
        let d = self.gamma.len();
        for (o, row) in out.chunks_exact_mut(d).zip(x.chunks_exact(d)).take(rows) {
            let mean = math::fold::<8>(row, 0.0, |a, b| a + b) / d as f32;
            for (o, &v) in o.iter_mut().zip(row) {
                *o = v - mean;
            }
            let inv_std = 1.0 / (math::dot(o, o) / d as f32 + EPSILON).sqrt();
            for ((o, &g), &b) in o.iter_mut().zip(&self.gamma).zip(&self.beta) {
                *o = *o * (inv_std * g) + b;
            }
        }
    }
}

/// A tensor's values on the host, when they are f32.
fn host<const D: usize>(t: Tensor<D>) -> Option<Vec<f32>> {
    t.into_data().try_into_vec::<f32>().ok()
}
