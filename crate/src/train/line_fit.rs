//! Fitting of the line refiner ([`crate::lines::LineRefiner`]; `topgen fit-lines`): a
//! one-hidden-layer perceptron on the per-edge features of [`crate::lines::edge_features`],
//! trained by Adam on the binary cross-entropy against the line labels, then the threshold
//! that maximises F1 on the same data folded into its output bias. Plain Rust: 8 inputs
//! and 16 hidden units need no autodiff.

use super::eval::LineScores;
use crate::lines::{LineRefiner, FEATURES};
use crate::rng::Rng;
use crate::{Error, Result};

/// Settings of [`fit`].
#[derive(Debug, Clone, PartialEq)]
pub struct FitConfig {
    /// Hidden units (ReLU).
    pub hidden: usize,
    /// Passes over the data.
    pub epochs: usize,
    /// Edges per Adam step.
    pub batch: usize,
    /// Adam's learning rate.
    pub learning_rate: f32,
    /// Seed of the initial weights and of the order of the edges.
    pub seed: u64,
}

impl Default for FitConfig {
    fn default() -> Self {
        FitConfig {
            hidden: 16,
            epochs: 12,
            batch: 256,
            learning_rate: 1e-3,
            seed: 0,
        }
    }
}

/// What [`fit`] measured on its data.
#[derive(Debug, Clone, PartialEq)]
pub struct FitReport {
    /// Mean cross-entropy of the last pass.
    pub loss: f64,
    /// The cut on the perceptron's output with the best F1 (folded into the bias).
    pub threshold: f32,
    /// F1 of the refined probabilities at 0.5 (after the fold).
    pub f1: f64,
}

/// Fits a refiner to `features` with `labels` (true = structure line), deterministic for
/// `config.seed`. Errors on mismatched or empty data, data without both classes, a
/// non-finite feature or a zero setting.
pub fn fit(
    features: &[[f32; FEATURES]],
    labels: &[bool],
    config: &FitConfig,
) -> Result<(LineRefiner, FitReport)> {
    let n = features.len();
    if n != labels.len() || n == 0 || config.hidden == 0 || config.batch == 0 {
        return Err(Error::InvalidOption(format!(
            "{n} feature rows for {} labels, {} hidden units, batch {}",
            labels.len(),
            config.hidden,
            config.batch
        )));
    }
    if !labels.iter().any(|&l| l) || labels.iter().all(|&l| l) {
        return Err(Error::InvalidOption(
            "the labels need both line and non-line edges".into(),
        ));
    }
    if !features.iter().flatten().all(|x| x.is_finite()) {
        return Err(Error::InvalidOption("a feature is not finite".into()));
    }
    let (mean, scale) = normalisation(features);
    let z: Vec<[f32; FEATURES]> = features
        .iter()
        .map(|x| std::array::from_fn(|i| (x[i] - mean[i]) / scale[i]))
        .collect();
    let mut rng = Rng::new(config.seed);
    let mut net = Perceptron::new(config.hidden, &mut rng);
    let mut adam = Adam::new(net.len(), config.learning_rate);
    let mut order: Vec<usize> = (0..n).collect();
    let mut grad = vec![0f32; net.len()];
    let mut loss = 0.0;
    for _ in 0..config.epochs {
        for i in (1..n).rev() {
            order.swap(i, rng.below(i + 1));
        }
        loss = 0.0;
        for batch in order.chunks(config.batch) {
            grad.iter_mut().for_each(|g| *g = 0.0);
            for &i in batch {
                loss += net.accumulate(&z[i], labels[i], &mut grad) as f64;
            }
            let scale = 1.0 / batch.len() as f32;
            grad.iter_mut().for_each(|g| *g *= scale);
            adam.step(&mut net.params, &grad);
        }
        loss /= n as f64;
    }
    let outputs: Vec<f32> = z.iter().map(|x| sigmoid(net.logit(x))).collect();
    let (f1, threshold) = (1..32)
        .map(|k| k as f32 * 0.025)
        .map(|t| (f1_at(&outputs, labels, t), t))
        .fold((f64::NEG_INFINITY, 0.5), |best, c| {
            if c.0 > best.0 {
                c
            } else {
                best
            }
        });
    let refiner = net.into_refiner(mean, scale, (threshold / (1.0 - threshold)).ln());
    Ok((
        refiner,
        FitReport {
            loss,
            threshold,
            f1,
        },
    ))
}

/// Mean and standard deviation (at least 1e-6) of each feature.
fn normalisation(features: &[[f32; FEATURES]]) -> ([f32; FEATURES], [f32; FEATURES]) {
    let n = features.len() as f64;
    let mean: [f64; FEATURES] =
        std::array::from_fn(|i| features.iter().map(|x| x[i] as f64).sum::<f64>() / n);
    let var: [f64; FEATURES] = std::array::from_fn(|i| {
        features
            .iter()
            .map(|x| (x[i] as f64 - mean[i]).powi(2))
            .sum::<f64>()
            / n
    });
    (
        mean.map(|m| m as f32),
        var.map(|v| (v.sqrt() as f32).max(1e-6)),
    )
}

/// F1 of `outputs >= threshold` against `labels` (as many).
fn f1_at(outputs: &[f32], labels: &[bool], threshold: f32) -> f64 {
    let marked: Vec<bool> = outputs.iter().map(|&o| o >= threshold).collect();
    LineScores::of(&marked, labels).map_or(0.0, |s| s.f1())
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// The perceptron's parameters in one vector: hidden weights (row per unit), hidden
/// biases, output weights, output bias.
struct Perceptron {
    hidden: usize,
    params: Vec<f32>,
}

impl Perceptron {
    /// He-uniform hidden weights, small output weights, zero biases.
    fn new(hidden: usize, rng: &mut Rng) -> Perceptron {
        let mut params = vec![0f32; hidden * (FEATURES + 2) + 1];
        let bound = (6.0 / FEATURES as f32).sqrt();
        for w in &mut params[..hidden * FEATURES] {
            *w = (rng.next_f32() * 2.0 - 1.0) * bound;
        }
        let out = hidden * (FEATURES + 1);
        for w in &mut params[out..out + hidden] {
            *w = (rng.next_f32() * 2.0 - 1.0) / (hidden as f32).sqrt();
        }
        Perceptron { hidden, params }
    }

    fn len(&self) -> usize {
        self.params.len()
    }

    fn hidden_activation(&self, x: &[f32; FEATURES], unit: usize) -> f32 {
        let w = &self.params[unit * FEATURES..(unit + 1) * FEATURES];
        let b = self.params[self.hidden * FEATURES + unit];
        (w.iter().zip(x).map(|(w, x)| w * x).sum::<f32>() + b).max(0.0)
    }

    fn logit(&self, x: &[f32; FEATURES]) -> f32 {
        let out = self.hidden * (FEATURES + 1);
        (0..self.hidden)
            .map(|u| self.params[out + u] * self.hidden_activation(x, u))
            .sum::<f32>()
            + self.params[out + self.hidden]
    }

    /// Adds the cross-entropy gradient of one edge to `grad`; returns its loss.
    fn accumulate(&self, x: &[f32; FEATURES], label: bool, grad: &mut [f32]) -> f32 {
        let h = self.hidden;
        let out = h * (FEATURES + 1);
        let acts: Vec<f32> = (0..h).map(|u| self.hidden_activation(x, u)).collect();
        let logit = acts
            .iter()
            .zip(&self.params[out..out + h])
            .map(|(a, w)| a * w)
            .sum::<f32>()
            + self.params[out + h];
        let y = if label { 1.0 } else { 0.0 };
        let d = sigmoid(logit) - y;
        grad[out + h] += d;
        for u in 0..h {
            grad[out + u] += d * acts[u];
            if acts[u] > 0.0 {
                let dh = d * self.params[out + u];
                grad[h * FEATURES + u] += dh;
                for (g, xi) in grad[u * FEATURES..(u + 1) * FEATURES].iter_mut().zip(x) {
                    *g += dh * xi;
                }
            }
        }
        // Cross-entropy from the logit, stable for large |logit|.
        logit.max(0.0) - logit * y + (-logit.abs()).exp().ln_1p()
    }

    /// The refiner of these weights, with `shift` subtracted from the output bias.
    fn into_refiner(
        self,
        mean: [f32; FEATURES],
        scale: [f32; FEATURES],
        shift: f32,
    ) -> LineRefiner {
        let h = self.hidden;
        let p = &self.params;
        let out = h * (FEATURES + 1);
        LineRefiner {
            mean,
            scale,
            hidden_weights: p[..h * FEATURES]
                .chunks_exact(FEATURES)
                .map(|c| c.try_into().expect("FEATURES numbers"))
                .collect(),
            hidden_bias: p[h * FEATURES..out].to_vec(),
            output_weights: p[out..out + h].to_vec(),
            output_bias: p[out + h] - shift,
        }
    }
}

/// Adam (Kingma and Ba) with the usual β1 0.9, β2 0.999, ε 1e-8.
struct Adam {
    m: Vec<f32>,
    v: Vec<f32>,
    t: i32,
    learning_rate: f32,
}

impl Adam {
    fn new(len: usize, learning_rate: f32) -> Adam {
        Adam {
            m: vec![0.0; len],
            v: vec![0.0; len],
            t: 0,
            learning_rate,
        }
    }

    fn step(&mut self, params: &mut [f32], grad: &[f32]) {
        const B1: f32 = 0.9;
        const B2: f32 = 0.999;
        self.t += 1;
        let c1 = 1.0 - B1.powi(self.t);
        let c2 = 1.0 - B2.powi(self.t);
        for i in 0..params.len() {
            self.m[i] = B1 * self.m[i] + (1.0 - B1) * grad[i];
            self.v[i] = B2 * self.v[i] + (1.0 - B2) * grad[i] * grad[i];
            params[i] -= self.learning_rate * (self.m[i] / c1) / ((self.v[i] / c2).sqrt() + 1e-8);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On data where a line is a high logit beside a likely neighbour, the fit separates
    /// the classes, and the refined probability at 0.5 reproduces the fitted F1.
    #[test]
    fn a_fit_learns_a_rule_of_the_features_and_folds_its_threshold() {
        let mut rng = Rng::new(3);
        let mut features = Vec::new();
        let mut labels = Vec::new();
        for _ in 0..4000 {
            let x: [f32; FEATURES] = std::array::from_fn(|_| rng.next_f32() * 4.0 - 2.0);
            labels.push(x[0] + x[3] > 1.0);
            features.push(x);
        }
        let config = FitConfig {
            epochs: 30,
            ..FitConfig::default()
        };
        let (refiner, report) = fit(&features, &labels, &config).unwrap();
        assert!(report.f1 > 0.95, "{report:?}");
        let refined: Vec<f32> = features.iter().map(|x| refiner.probability(x)).collect();
        assert!((f1_at(&refined, &labels, 0.5) - report.f1).abs() < 1e-3);
        assert_eq!(fit(&features, &labels, &config).unwrap().0, refiner);
        assert!(fit(&features, &vec![false; 4000], &config).is_err());
        assert!(fit(&features[1..], &labels, &config).is_err());
    }
}
