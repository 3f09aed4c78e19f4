//! The TopGen network (Section 4): Geometry-Aware Encoder (4.1) and Dual-Query Decoder (4.2).

use burn::module::Module;
use burn::nn::{LayerNorm, LayerNormConfig, Linear};
use burn::tensor::{Device, Int, Tensor, TensorData};

use super::config::ModelConfig;
use super::layers::{dense, Block, DualCrossAttention, KeysValues, PointEmbed};
use crate::rng::Rng;

/// Geometry-Aware Encoder (Section 4.1, after Dora): one point embedding shared by P_u, P_a
/// and the anchors P_s; the dual cross-attention `C = C_u + C_a` with the anchors as queries;
/// `encoder_layers` pre-norm self-attention blocks; a final LayerNorm. Output: the latent Z,
/// one token per anchor.
#[derive(Module, Debug)]
pub struct Encoder {
    embed: PointEmbed,
    dual: DualCrossAttention,
    blocks: Vec<Block>,
    norm_out: LayerNorm,
}

impl Encoder {
    fn new(c: &ModelConfig, rng: &mut Rng, device: &Device) -> Self {
        Encoder {
            embed: PointEmbed::new(c.fourier, c.width, rng, device),
            dual: DualCrossAttention::new(c.width, c.heads, c.mlp_ratio, rng, device),
            blocks: (0..c.encoder_layers)
                .map(|_| Block::new(c.width, c.heads, c.mlp_ratio, rng, device))
                .collect(),
            norm_out: LayerNormConfig::new(c.width).init(device),
        }
    }

    /// P_u `[n_u, 6]`, P_a `[n_a, 6]` and the anchors P_s `[m, 6]` (xyz, normal) to the latent
    /// Z `[1, m, width]`.
    pub fn forward(&self, uniform: Tensor<2>, salient: Tensor<2>, anchors: Tensor<2>) -> Tensor<3> {
        let tokens = |t: Tensor<2>| self.embed.forward(t).unsqueeze_dim::<3>(0);
        let mut z = self
            .dual
            .forward(tokens(anchors), tokens(uniform), tokens(salient));
        for block in &self.blocks {
            z = block.self_attend(z);
        }
        self.norm_out.forward(z)
    }
}

/// A LayerNorm and a linear map to the outputs of one decoder branch.
#[derive(Module, Debug)]
pub struct Head {
    norm: LayerNorm,
    proj: Linear,
}

impl Head {
    fn new(width: usize, outputs: usize, rng: &mut Rng, device: &Device) -> Self {
        Head {
            norm: LayerNormConfig::new(width).init(device),
            proj: dense(width, outputs, rng, device),
        }
    }

    fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        self.proj.forward(self.norm.forward(x))
    }
}

/// Dual-Query Decoder (Section 4.2). Shared by the edge and face branches: the point
/// embedding of queries and neighbours, and the `decoder_layers` cross-attention layers to Z
/// (the paper decodes both "jointly" with one stack). Separate per branch: the Topology-Aware
/// Local Context Encoding (eq. 8; N_e and N_f are different kinds of context) and the head
/// (edge: one logit, face: the 4 reals of (c0, c1)).
#[derive(Module, Debug)]
pub struct Decoder {
    embed: PointEmbed,
    edge_local: Block,
    face_local: Block,
    layers: Vec<Block>,
    edge_head: Head,
    face_head: Head,
    w_prior: f32,
}

impl Decoder {
    fn new(c: &ModelConfig, rng: &mut Rng, device: &Device) -> Self {
        let block = |rng: &mut Rng| Block::new(c.width, c.heads, c.mlp_ratio, rng, device);
        Decoder {
            embed: PointEmbed::new(c.fourier, c.width, rng, device),
            edge_local: block(rng),
            face_local: block(rng),
            layers: (0..c.decoder_layers).map(|_| block(rng)).collect(),
            edge_head: Head::new(c.width, 1, rng, device),
            face_head: Head::new(c.width, 4, rng, device),
            w_prior: c.w_prior,
        }
    }

    /// The keys and values of the latent Z `[1, m, width]` for each cross-attention layer:
    /// computed once per mesh, read by every chunk of queries.
    pub fn latent(&self, z: Tensor<3>) -> Latent {
        Latent {
            layers: self.layers.iter().map(|l| l.context(z.clone())).collect(),
        }
    }

    /// Local context (eq. 8) then the cross-attention stack: each query attends over its
    /// own token and its neighbourhood (the distinct elements of the chunk are embedded and
    /// projected once, then gathered per query), then over Z, giving features `[1, b, width]`.
    fn decode(&self, local: &Block, chunk: &QueryTokens, latent: &Latent) -> Tensor<3> {
        let b = chunk.queries.dims()[0];
        let t = chunk.tokens.dims()[0] / b;
        let elements = self.embed.forward(chunk.elements.clone());
        let width = elements.dims()[1];
        let kv = local
            .context(elements.clone().unsqueeze_dim::<3>(0))
            .gather(chunk.tokens.clone(), b, t);
        let query = elements
            .select(0, chunk.queries.clone())
            .reshape([b, 1, width]);
        let x = local.attend(query, &kv, Some(chunk.mask.clone()));
        let mut x = x.reshape([1, b, width]);
        for (layer, kv) in self.layers.iter().zip(&latent.layers) {
            x = layer.attend(x, kv, None);
        }
        x
    }

    /// Edge branch: logits `[b]` of "this edge is a structure line", with W_prior added
    /// where `gamma` (`[b]`, 1 for edges in Γ, else 0) is set (Section 4.2, eq. 9).
    pub fn edge_logits(&self, chunk: &QueryTokens, gamma: Tensor<1>, latent: &Latent) -> Tensor<1> {
        let b = chunk.queries.dims()[0];
        let x = self.decode(&self.edge_local, chunk, latent);
        let logits: Tensor<1> = self.edge_head.forward(x).reshape([b]);
        logits + gamma * self.w_prior
    }

    /// Face branch: the polyvector coefficients `[b, 4]` = (Re c0, Im c0, Re c1, Im c1) of
    /// each face in its local frame (Section 4.2, eq. 10; DESIGN.md "Representations").
    pub fn face_coeffs(&self, chunk: &QueryTokens, latent: &Latent) -> Tensor<2> {
        let b = chunk.queries.dims()[0];
        let x = self.decode(&self.face_local, chunk, latent);
        self.face_head.forward(x).reshape([b, 4])
    }

    /// [`Decoder::edge_logits`] on plain tensors: queries `[b, 6]`, neighbourhoods
    /// `[b, k, 6]`, the additive mask `[b, 1, 1, 1 + k]` (the query itself is token 0 and
    /// always real), Γ flags `[b]` and Z `[1, m, width]` (training's form).
    pub fn edges(
        &self,
        queries: Tensor<2>,
        neighbours: Tensor<3>,
        mask: Tensor<4>,
        gamma: Tensor<1>,
        z: Tensor<3>,
    ) -> Tensor<1> {
        let chunk = QueryTokens::from_tensors(queries, neighbours, mask);
        self.edge_logits(&chunk, gamma, &self.latent(z))
    }

    /// [`Decoder::face_coeffs`] on plain tensors, as in [`Decoder::edges`].
    pub fn faces(
        &self,
        queries: Tensor<2>,
        neighbours: Tensor<3>,
        mask: Tensor<4>,
        z: Tensor<3>,
    ) -> Tensor<2> {
        let chunk = QueryTokens::from_tensors(queries, neighbours, mask);
        self.face_coeffs(&chunk, &self.latent(z))
    }
}

/// What the decoder's cross-attention layers read from the latent Z (Section 4.2): each
/// layer's keys and values, from [`Decoder::latent`].
#[derive(Debug, Clone)]
pub struct Latent {
    layers: Vec<KeysValues>,
}

/// A chunk of queries of one kind with their padded neighbourhoods (Section 4.2, eq. 8),
/// each distinct element stored once: neighbourhoods overlap (an edge's vertices and
/// midpoints are shared by its neighbours' neighbourhoods), so embedding and projecting
/// distinct elements instead of every slot saves most of the decoder's local work.
#[derive(Debug, Clone)]
pub struct QueryTokens {
    /// The distinct elements, `[u, 6]` (xyz, normal).
    pub elements: Tensor<2>,
    /// Row of `elements` of each query, `[b]`.
    pub queries: Tensor<1, Int>,
    /// Row of `elements` of each token, `[b * (1 + k)]`: per query its own element, then
    /// its `k` neighbour slots (a padded slot may name any row: the mask hides it).
    pub tokens: Tensor<1, Int>,
    /// The additive mask `[b, 1, 1, 1 + k]`: 0 for a real token, a large negative score for padding.
    pub mask: Tensor<4>,
}

impl QueryTokens {
    /// The tokens of plain tensors (queries `[b, 6]`, neighbourhoods `[b, k, 6]`, mask
    /// `[b, 1, 1, 1 + k]`) without looking for shared elements.
    pub fn from_tensors(queries: Tensor<2>, neighbours: Tensor<3>, mask: Tensor<4>) -> Self {
        let [b, k, f] = neighbours.dims();
        let device = queries.device();
        let mut tokens = Vec::with_capacity(b * (k + 1));
        for row in 0..b {
            tokens.push(row as i64);
            tokens.extend((0..k).map(|j| (b + row * k + j) as i64));
        }
        QueryTokens {
            elements: Tensor::cat(vec![queries, neighbours.reshape([b * k, f])], 0),
            queries: Tensor::from_data(
                TensorData::new((0..b as i64).collect::<Vec<_>>(), [b]),
                &device,
            ),
            tokens: Tensor::from_data(TensorData::new(tokens, [b * (k + 1)]), &device),
            mask,
        }
    }
}

/// The whole TopGen network (Section 4): encoder and decoder, as one burn module so its
/// weights are one record.
#[derive(Module, Debug)]
pub struct Network {
    /// Section 4.1.
    pub encoder: Encoder,
    /// Section 4.2.
    pub decoder: Decoder,
}

impl Network {
    /// A network of shape `config` with weights drawn from `seed` (identical on every
    /// backend and platform), on `device`.
    pub fn random(config: &ModelConfig, seed: u64, device: &Device) -> Network {
        let mut rng = Rng::new(seed);
        Network {
            encoder: Encoder::new(config, &mut rng, device),
            decoder: Decoder::new(config, &mut rng, device),
        }
    }
}
