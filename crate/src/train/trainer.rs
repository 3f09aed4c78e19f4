//! The training loop of TopGen (Section 5.1) on burn's autodiff over the CPU backend:
//! AdamW with linear warm-up and cosine decay, the summed losses of a few meshes per step,
//! validation without gradients, and checkpoints that resume to the same next step.

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::optim::grad_clipping::GradientClippingConfig;
use burn::optim::{AdamWConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Bytes, Device};
use serde::{Deserialize, Serialize};

use super::config::TrainConfig;
use super::example::Example;
use super::loss::{losses, scalar, Losses};
use crate::model::{weights, ModelConfig, Network};
use crate::rng::Rng;
use crate::{Error, Result};

/// What one optimizer step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// The step just taken (0-based).
    pub step: usize,
    /// Its learning rate.
    pub learning_rate: f64,
    /// Its losses, averaged over the step's meshes.
    pub losses: Losses,
}

/// Where a run stands, stored beside the weights of a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Steps already taken.
    pub step: usize,
    /// The run's settings.
    pub config: TrainConfig,
}

/// A resumable snapshot of a run: the weight file (the inference format of
/// [`crate::model::weights`], loadable by `topgen remesh --weights`), the AdamW state, and
/// the step.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// Weight-file bytes.
    pub weights: Vec<u8>,
    /// The optimizer's burnpack record (moments per parameter).
    pub optimizer: Vec<u8>,
    /// The step and settings.
    pub state: TrainState,
}

impl Checkpoint {
    /// Files of a checkpoint at `path`: the weights at `path` itself, the optimizer at
    /// `path.optim`, the state at `path.state.json`.
    pub fn files(path: &Path) -> [PathBuf; 3] {
        let with = |ext: &str| {
            let mut p = path.as_os_str().to_owned();
            p.push(ext);
            PathBuf::from(p)
        };
        [path.to_path_buf(), with(".optim"), with(".state.json")]
    }

    /// Writes the three files (each to a temporary name first, then renamed, so an
    /// interrupted write never leaves a half checkpoint under the final names).
    pub fn save(&self, path: &Path) -> Result<()> {
        let state = serde_json::to_vec_pretty(&self.state)
            .map_err(|e| Error::Export(format!("training state: {e}")))?;
        let files = Checkpoint::files(path);
        for (file, bytes) in files.iter().zip([&self.weights, &self.optimizer, &state]) {
            let mut tmp = file.as_os_str().to_owned();
            tmp.push(".tmp");
            std::fs::write(&tmp, bytes)
                .and_then(|_| std::fs::rename(&tmp, file))
                .map_err(|e| Error::Export(format!("cannot write {}: {e}", file.display())))?;
        }
        Ok(())
    }

    /// Reads the three files written by [`Checkpoint::save`].
    pub fn load(path: &Path) -> Result<Checkpoint> {
        let [w, o, s] = Checkpoint::files(path);
        let read = |p: &Path| {
            std::fs::read(p).map_err(|e| {
                Error::Import(format!("cannot read checkpoint file {}: {e}", p.display()))
            })
        };
        let state = serde_json::from_slice(&read(&s)?)
            .map_err(|e| Error::Import(format!("{}: {e}", s.display())))?;
        Ok(Checkpoint {
            weights: read(&w)?,
            optimizer: read(&o)?,
            state,
        })
    }
}

/// A network being trained, its optimizer and its step counter.
pub struct Trainer {
    config: TrainConfig,
    model: ModelConfig,
    network: Network,
    optimizer: ModuleOptimizer,
    step: usize,
    device: Device,
}

impl Trainer {
    /// A fresh run: the network of shape `model` with weights from `config.seed`.
    pub fn new(model: &ModelConfig, config: &TrainConfig) -> Result<Trainer> {
        model.validate()?;
        config.validate()?;
        let device = Device::flex().autodiff();
        Ok(Trainer {
            network: Network::random(model, config.seed, &device),
            optimizer: optimizer(config),
            model: model.clone(),
            config: config.clone(),
            step: 0,
            device,
        })
    }

    /// A fresh run (step 0, new AdamW moments) that starts from the weights in weight-file
    /// `bytes` instead of random ones (fine-tuning), with `anchors` uniform and salient
    /// anchors when given (Section 4.1; no weight depends on them). A file of format
    /// version 2 starts with a fresh face head (`weights::decode_for_fine_tuning`). Errors
    /// on a bad weight file or settings.
    pub fn from_weights(
        bytes: &[u8],
        anchors: Option<usize>,
        config: &TrainConfig,
    ) -> Result<Trainer> {
        config.validate()?;
        let device = Device::flex().autodiff();
        let (model, network) = weights::decode_for_fine_tuning(bytes, &device)?;
        let model = match anchors {
            Some(n) => model.with_anchors(n)?,
            None => model,
        };
        Ok(Trainer {
            network,
            optimizer: optimizer(config),
            model,
            config: config.clone(),
            step: 0,
            device,
        })
    }

    /// Continues from `checkpoint` with the settings `config` (e.g. more steps): the
    /// weights, the AdamW moments and the step counter are restored, so the next step is
    /// the one the interrupted run would have taken.
    pub fn resume(checkpoint: &Checkpoint, config: &TrainConfig) -> Result<Trainer> {
        config.validate()?;
        let device = Device::flex().autodiff();
        let (model, network) = weights::decode(&checkpoint.weights, &device)?;
        let optimizer = optimizer(config)
            .from_bytes(Bytes::from_bytes_vec(checkpoint.optimizer.clone()))
            .map_err(|e| Error::Model(format!("corrupt optimizer state: {e:?}")))?;
        Ok(Trainer {
            config: config.clone(),
            model,
            network,
            optimizer,
            step: checkpoint.state.step,
            device,
        })
    }

    /// Steps taken so far.
    pub fn step_index(&self) -> usize {
        self.step
    }

    /// The run's settings.
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }

    /// The network's shape.
    pub fn model_config(&self) -> &ModelConfig {
        &self.model
    }

    /// Number of trained parameters.
    pub fn num_params(&self) -> usize {
        self.network.num_params()
    }

    /// The seed of everything drawn at the current step (which meshes, rotations, queries),
    /// so that a resumed run draws what the uninterrupted one would have.
    pub fn step_seed(&self) -> u64 {
        self.config
            .seed
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(self.step as u64)
    }

    /// One AdamW step on the summed losses of `examples` (one draw each: rotation and
    /// query subsets from [`Trainer::step_seed`]). Errors when `examples` is empty.
    pub fn step(&mut self, examples: &[&Example]) -> Result<StepReport> {
        if examples.is_empty() {
            return Err(Error::InvalidOption("a training step needs a mesh".into()));
        }
        let c = &self.config;
        let lr = c.learning_rate_at(self.step);
        let mut rng = Rng::new(self.step_seed() ^ 0xD1B5_4A32_D192_ED03);
        let scale = 1.0 / examples.len() as f32;
        let mut total = None;
        let mut values = Vec::with_capacity(examples.len());
        for example in examples {
            let draw = example.draw(c.rotate, c.edge_queries, c.face_queries, &mut rng)?;
            let l = losses(
                &self.network,
                &draw,
                c.w_struct,
                c.w_crossfield,
                &self.device,
            )?;
            values.push(Losses {
                total: scalar(l.total.clone().without_autodiff()),
                edge: scalar(l.edge.without_autodiff()),
                field: scalar(l.field.without_autodiff()),
            });
            let part = l.total * scale;
            total = Some(match total {
                None => part,
                Some(t) => t + part,
            });
        }
        let Some(total) = total else {
            return Err(Error::InvalidOption("a training step needs a mesh".into()));
        };
        let mut grads = total.backward();
        let grads = if c.face_branch_only {
            let ids = self.network.decoder.face_branch_params();
            GradientsParams::from_params(&mut grads, &self.network, &ids)
        } else {
            GradientsParams::from_grads(grads, &self.network)
        };
        self.network = self.optimizer.step(lr, self.network.clone(), grads);
        let report = StepReport {
            step: self.step,
            learning_rate: lr,
            losses: Losses::mean(&values),
        };
        self.step += 1;
        Ok(report)
    }

    /// The mean losses on `examples` without gradients, on a fixed draw per example (no
    /// rotation; the same queries at every call), for validation.
    pub fn validate(&self, examples: &[Example]) -> Result<Losses> {
        let c = &self.config;
        let net = self.network.valid();
        let device = self.device.clone().without_autodiff();
        let mut values = Vec::with_capacity(examples.len());
        for (i, example) in examples.iter().enumerate() {
            let mut rng = Rng::new(validation_seed(c.seed, i));
            let draw = example.draw(false, c.edge_queries, c.face_queries, &mut rng)?;
            let l = losses(&net, &draw, c.w_struct, c.w_crossfield, &device)?;
            values.push(Losses {
                total: scalar(l.total),
                edge: scalar(l.edge),
                field: scalar(l.field),
            });
        }
        Ok(Losses::mean(&values))
    }

    /// The cross-field loss (eq. 11) that predicting no cross at all (every coefficient 0)
    /// would score on the validation draws of `examples`: a face head whose validation field
    /// loss is not below it has learned no directions.
    pub fn field_loss_of_nothing(&self, examples: &[Example]) -> Result<f32> {
        let c = &self.config;
        let mut sum = 0.0;
        for (i, example) in examples.iter().enumerate() {
            let mut rng = Rng::new(validation_seed(c.seed, i));
            let draw = example.draw(false, c.edge_queries, c.face_queries, &mut rng)?;
            let faces = draw.face_weights.len();
            let weighted: f32 = draw
                .face_targets
                .chunks_exact(4)
                .zip(&draw.face_weights)
                .map(|(t, w)| w * t.iter().map(|v| v * v).sum::<f32>())
                .sum();
            sum += if faces > 0 {
                weighted / faces as f32
            } else {
                0.0
            };
        }
        Ok(sum / examples.len().max(1) as f32)
    }

    /// The current weights as a weight file (`Model::from_bytes` reads it).
    pub fn weights(&self) -> Result<Vec<u8>> {
        weights::encode(&self.model, self.network.valid())
    }

    /// A resumable snapshot of the run.
    pub fn checkpoint(&self) -> Result<Checkpoint> {
        let optimizer = self
            .optimizer
            .into_bytes()
            .map_err(|e| Error::Model(format!("cannot write the optimizer state: {e:?}")))?;
        Ok(Checkpoint {
            weights: self.weights()?,
            optimizer: optimizer.to_vec(),
            state: TrainState {
                step: self.step,
                config: self.config.clone(),
            },
        })
    }
}

/// AdamW with the run's weight decay and per-tensor gradient-norm clipping.
fn optimizer(config: &TrainConfig) -> ModuleOptimizer {
    let clip = (config.grad_clip > 0.0).then_some(GradientClippingConfig::Norm(config.grad_clip));
    AdamWConfig::new()
        .with_weight_decay(config.weight_decay)
        .with_grad_clipping(clip)
        .init()
}

/// The seed of the fixed draw of validation example `index` of a run of `seed`.
fn validation_seed(seed: u64, index: usize) -> u64 {
    seed ^ (index as u64).wrapping_mul(0xA24B_AED4_963E_E407)
}
