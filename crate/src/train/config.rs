//! Hyper-parameters of training (TopGen Section 5.1, "Implementation Details") and the
//! learning-rate schedule: linear warm-up, then cosine decay.

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Settings of a training run. The loss weights are the paper's (w_struct 0.1,
/// w_crossfield 1.0, Section 5.1); the query counts, step count and learning rate are those
/// of the shipped `small()` run on a shared 2-core CPU (under an hour; the paper's N_e of
/// 61,440 queries per mesh would cost ~80× more per step).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainConfig {
    /// Optimizer steps of the whole run (the cosine decay ends there).
    pub steps: usize,
    /// Steps of linear warm-up from 0 to `learning_rate`.
    pub warmup_steps: usize,
    /// Peak learning rate of AdamW.
    pub learning_rate: f64,
    /// Learning rate at the end of the cosine decay, as a fraction of the peak.
    pub final_lr_fraction: f64,
    /// Decoupled weight decay of AdamW.
    pub weight_decay: f32,
    /// Gradients are clipped to this L2 norm per parameter tensor (0: no clipping).
    pub grad_clip: f32,
    /// Meshes whose losses are summed in one step.
    pub meshes_per_step: usize,
    /// Edge queries drawn per mesh and step, positives to negatives 1:2 (Section 5.1).
    pub edge_queries: usize,
    /// Face queries drawn per mesh and step (uniformly).
    pub face_queries: usize,
    /// Weight of the structure-line BCE loss (w_struct).
    pub w_struct: f32,
    /// Weight of the D_p-weighted cross-field MSE (w_crossfield).
    pub w_crossfield: f32,
    /// Random rotations of every mesh (augmentation).
    pub rotate: bool,
    /// Dihedral threshold τ of Γ (radians), as at inference.
    pub tau: f32,
    /// Seed of the initial weights and of every draw of the run.
    pub seed: u64,
    /// Update only the face branch's own layers (its descriptor projection, local context
    /// block and head, Section 4.2) and keep every weight the edge branch uses as it is:
    /// fine-tuning the cross-field without moving the structure lines.
    pub face_branch_only: bool,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            steps: 1300,
            warmup_steps: 60,
            learning_rate: 8e-4,
            final_lr_fraction: 0.05,
            weight_decay: 0.01,
            grad_clip: 1.0,
            meshes_per_step: 1,
            edge_queries: 768,
            face_queries: 512,
            w_struct: 0.1,
            w_crossfield: 1.0,
            rotate: true,
            tau: 30f32.to_radians(),
            face_branch_only: false,
            seed: 0,
        }
    }
}

impl TrainConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: &str| Err(Error::InvalidOption(format!("training: {m}")));
        if self.steps == 0 {
            return bad("steps must be positive");
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return bad("the learning rate must be positive");
        }
        if !(0.0..=1.0).contains(&self.final_lr_fraction) {
            return bad("the final learning-rate fraction must be in [0, 1]");
        }
        if self.meshes_per_step == 0 {
            return bad("meshes per step must be positive");
        }
        if self.edge_queries == 0 && self.face_queries == 0 {
            return bad("at least one edge or face query per mesh is needed");
        }
        let weights = [
            self.w_struct,
            self.w_crossfield,
            self.weight_decay,
            self.grad_clip,
        ];
        if weights.iter().any(|w| !(w.is_finite() && *w >= 0.0)) {
            return bad("loss weights, weight decay and clipping must be finite and >= 0");
        }
        if !(0.0..=std::f32::consts::PI).contains(&self.tau) {
            return bad("tau must be in [0, pi] radians");
        }
        Ok(())
    }

    /// The learning rate of step `step` (0-based): linear warm-up over `warmup_steps`
    /// (step 0 gets `lr / warmup`), then cosine decay to `final_lr_fraction · lr` at
    /// `steps`; constant at the final value past the end (a resumed, extended run).
    pub fn learning_rate_at(&self, step: usize) -> f64 {
        let peak = self.learning_rate;
        if step < self.warmup_steps {
            return peak * (step + 1) as f64 / self.warmup_steps as f64;
        }
        let floor = peak * self.final_lr_fraction;
        let span = self.steps.saturating_sub(self.warmup_steps).max(1);
        let t = ((step - self.warmup_steps) as f64 / span as f64).min(1.0);
        floor + 0.5 * (peak - floor) * (1.0 + (std::f64::consts::PI * t).cos())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warm_up_then_cosine() {
        let c = TrainConfig {
            steps: 110,
            warmup_steps: 10,
            learning_rate: 1.0,
            final_lr_fraction: 0.1,
            ..TrainConfig::default()
        };
        assert!((c.learning_rate_at(0) - 0.1).abs() < 1e-12);
        assert!((c.learning_rate_at(9) - 1.0).abs() < 1e-12);
        assert!((c.learning_rate_at(10) - 1.0).abs() < 1e-12);
        assert!((c.learning_rate_at(60) - 0.55).abs() < 1e-12);
        assert!((c.learning_rate_at(110) - 0.1).abs() < 1e-12);
        assert!((c.learning_rate_at(500) - 0.1).abs() < 1e-12);
        let lrs: Vec<f64> = (10..=110).map(|s| c.learning_rate_at(s)).collect();
        assert!(lrs.windows(2).all(|w| w[1] <= w[0]));
        assert!(c.validate().is_ok());
        let bad = TrainConfig {
            steps: 0,
            ..c.clone()
        };
        assert!(bad.validate().is_err());
    }
}
