//! The network's hyper-parameters (TopGen Section 5.1, "Network Architecture").

use serde::{Deserialize, Serialize};

use crate::query::QueryConfig;
use crate::sample::SampleConfig;
use crate::{Error, Result};

/// Shape of the TopGen network (Sections 4.1-4.2, sizes of Section 5.1). The same code runs
/// every configuration; only these numbers change. Stored with the weights, so a weight file
/// always knows the network it belongs to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelConfig {
    /// Latent width d of every token (encoder and decoder).
    pub width: usize,
    /// Attention heads; `width` must be a multiple of it.
    pub heads: usize,
    /// Hidden width of every MLP as a multiple of `width` (GELU MLP of the blocks).
    pub mlp_ratio: usize,
    /// Fourier frequencies per coordinate of the point embedding (sin and cos of
    /// 2^k·π·x for k in 0..fourier).
    pub fourier: usize,
    /// Self-attention blocks of the encoder after the dual cross-attention (L, Section 4.1).
    pub encoder_layers: usize,
    /// Cross-attention layers from the queries to the latent Z (K, Section 4.2).
    pub decoder_layers: usize,
    /// Points sampled per set by Sharp Edge Sampling: |P_u| = |P_a| = N_desire (Section 4.1).
    pub points: usize,
    /// Anchors taken by FPS from P_u (N_u).
    pub uniform_anchors: usize,
    /// Anchors taken by FPS from P_a (N_a).
    pub salient_anchors: usize,
    /// Neighbour slots of an edge query (N_e, Section 4.2).
    pub edge_capacity: usize,
    /// Neighbour slots of a face query (N_f, Section 4.2).
    pub face_capacity: usize,
    /// Bias added to the logit of edges in Γ (W_prior of Section 4.2, 0.2 in the paper).
    pub w_prior: f32,
}

impl ModelConfig {
    /// The paper's network (Section 5.1): width 768, 12 heads, 12 self-attention layers,
    /// 8 decoder cross-attention layers, 16,384 + 16,384 points, 2,048 + 2,048 anchors.
    pub fn paper() -> ModelConfig {
        ModelConfig {
            width: 768,
            heads: 12,
            mlp_ratio: 4,
            fourier: 8,
            encoder_layers: 12,
            decoder_layers: 8,
            points: 16_384,
            uniform_anchors: 2_048,
            salient_anchors: 2_048,
            edge_capacity: 15,
            face_capacity: 6,
            w_prior: 0.2,
        }
    }

    /// The default network, small enough for a browser to download and run (1.3 MB of f32
    /// weights): the paper's architecture (Sections 4.1-4.2) at width 64, 4 heads, 4
    /// self-attention and 2 decoder layers, 2,048 + 2,048 points and 128 + 128 anchors, as
    /// it was trained. Width 64 decodes the same held-out lines as width 128 did (F1 0.708
    /// against 0.712) in about half the network's time; Z's tokens are much of each
    /// decoder query's work. The anchors are not weights: the shipped file
    /// (`crate/assets/small.topgenw`) is packed with 64 + 64 (`topgen pack --anchors 64`),
    /// which gives the same line F1 on the held-out samples and a faster network.
    pub fn small() -> ModelConfig {
        ModelConfig {
            width: 64,
            heads: 4,
            mlp_ratio: 2,
            fourier: 8,
            encoder_layers: 4,
            decoder_layers: 2,
            points: 2_048,
            uniform_anchors: 128,
            salient_anchors: 128,
            edge_capacity: 15,
            face_capacity: 6,
            w_prior: 0.2,
        }
    }

    /// The smallest network of the same code (width 32, one encoder and one decoder layer,
    /// 256 + 256 points): for tests and quick checks, never for real meshes.
    pub fn tiny() -> ModelConfig {
        ModelConfig {
            width: 32,
            heads: 4,
            mlp_ratio: 2,
            fourier: 4,
            encoder_layers: 1,
            decoder_layers: 1,
            points: 256,
            uniform_anchors: 32,
            salient_anchors: 32,
            ..ModelConfig::small()
        }
    }

    /// The same network with `anchors` uniform and `anchors` salient anchors (N_u, N_a of
    /// Section 4.1; no weight depends on them). Errors when the result is not valid.
    pub fn with_anchors(&self, anchors: usize) -> Result<ModelConfig> {
        let config = ModelConfig {
            uniform_anchors: anchors,
            salient_anchors: anchors,
            ..self.clone()
        };
        config.validate()?;
        Ok(config)
    }

    /// Checks that the numbers describe a buildable network (Section 4).
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Model(format!("invalid model config: {m}")));
        if self.width == 0 || self.heads == 0 || self.width % self.heads != 0 {
            return bad(format!(
                "width {} must be a positive multiple of heads {}",
                self.width, self.heads
            ));
        }
        if self.mlp_ratio == 0 {
            return bad("mlp_ratio must be positive".into());
        }
        if self.fourier > 16 {
            return bad(format!("fourier {} is above 16", self.fourier));
        }
        if self.points == 0 || self.uniform_anchors == 0 || self.salient_anchors == 0 {
            return bad("points and anchors must be positive".into());
        }
        if !self.w_prior.is_finite() {
            return bad("w_prior must be finite".into());
        }
        Ok(())
    }

    /// Width of one embedded point before projection: xyz, normal, and sin/cos of the
    /// Fourier features of xyz (Section 4.1).
    pub fn embed_inputs(&self) -> usize {
        6 + 6 * self.fourier
    }

    /// The Sharp Edge Sampling settings this network expects (Section 5.1 sizes), from
    /// `base` (τ, band, seed kept).
    pub fn sample_config(&self, base: &SampleConfig) -> SampleConfig {
        SampleConfig {
            n_desire: self.points,
            n_uniform_anchors: self.uniform_anchors,
            n_salient_anchors: self.salient_anchors,
            ..base.clone()
        }
    }

    /// The neighbourhood capacities this network expects (Section 4.2).
    pub fn query_config(&self) -> QueryConfig {
        QueryConfig {
            edge_capacity: self.edge_capacity,
            face_capacity: self.face_capacity,
        }
    }
}

impl Default for ModelConfig {
    /// [`ModelConfig::small`].
    fn default() -> Self {
        ModelConfig::small()
    }
}
