//! The TopGen network (Section 4): Geometry-Aware Encoder (4.1) and Dual-Query Decoder (4.2).

use burn::module::Module;
use burn::nn::{LayerNorm, LayerNormConfig, Linear};
use burn::tensor::{Device, Tensor};

use super::config::ModelConfig;
use super::layers::{dense, Block, DualCrossAttention, PointEmbed};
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

    /// Local context (eq. 8) then the cross-attention stack: queries `[b, 6]`, their
    /// neighbourhoods `[b, k, 6]` and the additive mask `[b, 1, 1, 1 + k]` (the query itself
    /// is token 0 and always real) to features `[1, b, width]`.
    fn decode(
        &self,
        local: &Block,
        queries: Tensor<2>,
        neighbours: Tensor<3>,
        mask: Tensor<4>,
        z: Tensor<3>,
    ) -> Tensor<3> {
        let [b, k, f] = neighbours.dims();
        let t = k + 1;
        let inputs = Tensor::cat(vec![queries.unsqueeze_dim::<3>(1), neighbours], 1);
        let width = self.embed_width();
        let tokens = self
            .embed
            .forward(inputs.reshape([b * t, f]))
            .reshape([b, t, width]);
        let query = tokens.clone().narrow(1, 0, 1);
        let x = local.cross_attend(query, tokens, Some(mask));
        let mut x = x.reshape([1, b, width]);
        for layer in &self.layers {
            x = layer.cross_attend(x, z.clone(), None);
        }
        x
    }

    fn embed_width(&self) -> usize {
        self.edge_head.proj.weight.dims()[0]
    }

    /// Edge branch: logits `[b]` of "this edge is a structure line", with W_prior added
    /// where `gamma` (`[b]`, 1 for edges in Γ, else 0) is set (Section 4.2, eq. 9).
    pub fn edges(
        &self,
        queries: Tensor<2>,
        neighbours: Tensor<3>,
        mask: Tensor<4>,
        gamma: Tensor<1>,
        z: Tensor<3>,
    ) -> Tensor<1> {
        let b = queries.dims()[0];
        let x = self.decode(&self.edge_local, queries, neighbours, mask, z);
        let logits: Tensor<1> = self.edge_head.forward(x).reshape([b]);
        logits + gamma * self.w_prior
    }

    /// Face branch: the polyvector coefficients `[b, 4]` = (Re c0, Im c0, Re c1, Im c1) of
    /// each face in its local frame (Section 4.2, eq. 10; DESIGN.md "Representations").
    pub fn faces(
        &self,
        queries: Tensor<2>,
        neighbours: Tensor<3>,
        mask: Tensor<4>,
        z: Tensor<3>,
    ) -> Tensor<2> {
        let b = queries.dims()[0];
        let x = self.decode(&self.face_local, queries, neighbours, mask, z);
        self.face_head.forward(x).reshape([b, 4])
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
