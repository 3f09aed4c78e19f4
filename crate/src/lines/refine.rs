//! Line refinement: a second look at each edge's line probability with its neighbourhood
//! (after TopGen Section 4.2's edge classification, before Section 4.3's thresholding).
//! The network decides every edge query on its own; a structure line is a chain, so an
//! edge whose neighbours along both ends are likely lines, or that is the sharpest of its
//! faces, is more likely one too. A one-hidden-layer perceptron reads, per edge, the
//! network's logit, the dihedral angle, the edge's length, the largest probability of the
//! other edges at each end and on its faces, the largest dihedral angle among its faces'
//! other edges, and whether it is a crisp crease ([`super::crisp_creases`] at 60°), and
//! gives the refined probability. It is fit on held-out network outputs by `topgen
//! fit-lines` (the `train` module), with the threshold that maximises F1 on that data
//! folded into its output bias, so a refined probability of 0.5 is the best cut.
//!
//! File layout, little-endian: `b"TOPGENL\0"` · version u32 · features u32 · hidden u32 ·
//! f32 × (2·features + hidden·features + 2·hidden + 1): the features' means and scales, the
//! hidden layer's weights (row per unit) and biases, the output weights and bias.

use crate::error::{Error, Result};
use crate::mesh::{Topology, TriMesh};

/// Numbers the perceptron reads per edge (see [`edge_features`]).
pub const FEATURES: usize = 8;

/// First bytes of a refiner file.
pub const MAGIC: &[u8; 8] = b"TOPGENL\0";

/// Version of the refiner file layout (and of [`edge_features`]' meaning).
pub const VERSION: u32 = 1;

/// The refiner fit on the shipped network's outputs (`crate/assets/lines.topgenl`, made by
/// `topgen fit-lines` with the defaults the README gives). Another network calibrates its
/// probabilities differently: refit it for other weights.
pub static EMBEDDED: &[u8] = include_bytes!("../../assets/lines.topgenl");

/// Probabilities are clamped to this distance from 0 and 1 before their logit is taken.
const CLAMP: f32 = 1e-4;

/// A fitted refiner: feature normalisation and the perceptron's weights.
#[derive(Debug, Clone, PartialEq)]
pub struct LineRefiner {
    /// Mean of each feature on the fitting data.
    pub mean: [f32; FEATURES],
    /// Standard deviation of each feature on the fitting data (positive).
    pub scale: [f32; FEATURES],
    /// Hidden layer: one weight row per unit (ReLU).
    pub hidden_weights: Vec<[f32; FEATURES]>,
    /// Hidden layer biases, one per unit.
    pub hidden_bias: Vec<f32>,
    /// Output weights, one per hidden unit.
    pub output_weights: Vec<f32>,
    /// Output bias (the F1-best threshold folded in).
    pub output_bias: f32,
}

/// The features of every edge of `topo` for the network's `probabilities` (one per edge):
/// logit, dihedral angle (π at boundary and non-manifold edges), length over the mean edge
/// length, the smaller and the larger of the two ends' highest probability among the other
/// edges there, the highest probability and the highest dihedral angle among the other
/// edges of the edge's faces, and 1 for a crisp crease at 60° (else 0).
pub fn edge_features(
    mesh: &TriMesh,
    topo: &Topology,
    probabilities: &[f32],
) -> Vec<[f32; FEATURES]> {
    let angles = topo.dihedral_angles(mesh);
    let crisp = super::crisp_creases(topo, &angles, 60f32.to_radians());
    let length = |e: usize| {
        let [a, b] = topo.edges[e];
        (mesh.positions[a as usize] - mesh.positions[b as usize]).length()
    };
    let n = topo.edge_count();
    let mean_length = (0..n).map(length).sum::<f32>() / n.max(1) as f32;
    let p = |e: u32| probabilities[e as usize];
    (0..n)
        .map(|e| {
            let end_max = |v: u32| {
                topo.vertex_edges(v as usize)
                    .iter()
                    .filter(|&&o| o as usize != e)
                    .map(|&o| p(o))
                    .fold(0.0, f32::max)
            };
            let [a, b] = topo.edges[e];
            let (ea, eb) = (end_max(a), end_max(b));
            let (mut face_p, mut face_angle) = (0f32, 0f32);
            for &f in topo.edge_faces(e) {
                for &o in topo.face_edges[f as usize]
                    .iter()
                    .filter(|&&o| o as usize != e)
                {
                    face_p = face_p.max(p(o));
                    face_angle = face_angle.max(angles[o as usize]);
                }
            }
            let q = probabilities[e].clamp(CLAMP, 1.0 - CLAMP);
            [
                (q / (1.0 - q)).ln(),
                angles[e],
                if mean_length > 0.0 {
                    length(e) / mean_length
                } else {
                    1.0
                },
                ea.min(eb),
                ea.max(eb),
                face_p,
                face_angle,
                if crisp[e] { 1.0 } else { 0.0 },
            ]
        })
        .collect()
}

impl LineRefiner {
    /// The refined line probability of an edge with features `x`.
    pub fn probability(&self, x: &[f32; FEATURES]) -> f32 {
        let z: [f32; FEATURES] = std::array::from_fn(|i| (x[i] - self.mean[i]) / self.scale[i]);
        let logit = self
            .hidden_weights
            .iter()
            .zip(&self.hidden_bias)
            .zip(&self.output_weights)
            .map(|((w, b), o)| {
                let h = w.iter().zip(&z).map(|(w, z)| w * z).sum::<f32>() + b;
                o * h.max(0.0)
            })
            .sum::<f32>()
            + self.output_bias;
        1.0 / (1.0 + (-logit).exp())
    }

    /// The refined probability of every edge of `topo` from the network's `probabilities`
    /// (one per edge; NaN reads as 0). Errors on a length mismatch.
    pub fn refine(
        &self,
        mesh: &TriMesh,
        topo: &Topology,
        probabilities: &[f32],
    ) -> Result<Vec<f32>> {
        if probabilities.len() != topo.edge_count() {
            return Err(Error::InvalidOption(format!(
                "{} edge probabilities for {} edges",
                probabilities.len(),
                topo.edge_count()
            )));
        }
        let clean: Vec<f32> = probabilities
            .iter()
            .map(|&p| if p.is_nan() { 0.0 } else { p.clamp(0.0, 1.0) })
            .collect();
        Ok(edge_features(mesh, topo, &clean)
            .iter()
            .map(|x| self.probability(x))
            .collect())
    }

    /// The refiner built into the crate ([`EMBEDDED`]).
    pub fn embedded() -> &'static LineRefiner {
        static PARSED: std::sync::OnceLock<LineRefiner> = std::sync::OnceLock::new();
        PARSED.get_or_init(|| {
            LineRefiner::from_bytes(EMBEDDED).expect("the embedded line refiner is well formed")
        })
    }

    /// The file's bytes (layout in the module docs).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(MAGIC);
        for n in [VERSION, FEATURES as u32, self.hidden_bias.len() as u32] {
            out.extend_from_slice(&n.to_le_bytes());
        }
        let numbers = self
            .mean
            .iter()
            .chain(&self.scale)
            .chain(self.hidden_weights.iter().flatten())
            .chain(&self.hidden_bias)
            .chain(&self.output_weights)
            .chain([&self.output_bias]);
        for x in numbers {
            out.extend_from_slice(&x.to_le_bytes());
        }
        out
    }

    /// Reads a refiner file. Errors on another magic or version, a feature count other
    /// than [`FEATURES`], a wrong length, or numbers that are not finite (or scales that
    /// are not positive).
    pub fn from_bytes(bytes: &[u8]) -> Result<LineRefiner> {
        let bad = |m: String| Error::Model(format!("line refiner: {m}"));
        if bytes.len() < 20 || &bytes[..8] != MAGIC {
            return Err(bad("not a refiner file".into()));
        }
        let word = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().expect("4 bytes"));
        let (version, features, hidden) = (word(8), word(12) as usize, word(16) as usize);
        if version != VERSION || features != FEATURES {
            return Err(bad(format!(
                "version {version} with {features} features; this build reads version \
                 {VERSION} with {FEATURES}"
            )));
        }
        let count = 2 * FEATURES + hidden * (FEATURES + 2) + 1;
        if hidden == 0 || bytes.len() != 20 + 4 * count {
            return Err(bad(format!(
                "{} bytes for {hidden} hidden units",
                bytes.len()
            )));
        }
        let numbers: Vec<f32> = bytes[20..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect();
        if !numbers.iter().all(|x| x.is_finite()) {
            return Err(bad("a number is not finite".into()));
        }
        let (mean, rest) = numbers.split_at(FEATURES);
        let (scale, rest) = rest.split_at(FEATURES);
        let (weights, rest) = rest.split_at(hidden * FEATURES);
        let (hidden_bias, rest) = rest.split_at(hidden);
        let (output_weights, rest) = rest.split_at(hidden);
        if scale.iter().any(|&s| s <= 0.0) {
            return Err(bad("a feature scale is not positive".into()));
        }
        Ok(LineRefiner {
            mean: mean.try_into().expect("FEATURES numbers"),
            scale: scale.try_into().expect("FEATURES numbers"),
            hidden_weights: weights
                .chunks_exact(FEATURES)
                .map(|c| c.try_into().expect("FEATURES numbers"))
                .collect(),
            hidden_bias: hidden_bias.to_vec(),
            output_weights: output_weights.to_vec(),
            output_bias: rest[0],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    #[test]
    fn a_refiner_file_round_trips_and_bad_files_are_errors() {
        let r = LineRefiner::embedded().clone();
        let bytes = r.to_bytes();
        assert_eq!(LineRefiner::from_bytes(&bytes).unwrap(), r);
        assert!(LineRefiner::from_bytes(&bytes[..bytes.len() - 4]).is_err());
        let mut nan = bytes.clone();
        let last = nan.len() - 4;
        nan[last..].copy_from_slice(&f32::NAN.to_le_bytes());
        assert!(LineRefiner::from_bytes(&nan).is_err());
        assert!(LineRefiner::from_bytes(b"TOPGENW\0\x01\0\0\0\x08\0\0\0\x01\0\0\0").is_err());
    }

    /// The shipped refiner keeps a cube's confident edges, leaves the unlikely flat edges
    /// out, and rates a flat edge that the network's guess made a candidate higher than
    /// with the network's doubt; every probability stays in [0, 1]. (Its perceptron is not
    /// monotone in the network's probability everywhere: the width-64 network's refiner
    /// rates some isolated flat guesses 0.002 and their doubt 0.003, both far below the
    /// cut.)
    #[test]
    fn the_shipped_refiner_keeps_a_cubes_edges_and_follows_the_network() {
        let cube = shapes::cube(4);
        let topo = Topology::new(&cube);
        let angles = topo.dihedral_angles(&cube);
        let guess = |e: usize| e % 7 == 0 && angles[e] < 0.01;
        let p: Vec<f32> = (0..angles.len())
            .map(|e| match (angles[e] > 1.0, guess(e)) {
                (true, _) => 0.9,
                (false, true) => 0.6,
                _ => 0.05,
            })
            .collect();
        let q = LineRefiner::embedded().refine(&cube, &topo, &p).unwrap();
        assert!(q.iter().all(|q| (0.0..=1.0).contains(q)));
        let kept = |e: usize| q[e] >= 0.5;
        assert!((0..angles.len()).filter(|&e| angles[e] > 1.0).all(kept));
        let unlikely: Vec<usize> = (0..angles.len()).filter(|&e| p[e] < 0.1).collect();
        assert!(unlikely.len() > angles.len() / 2);
        assert!(unlikely.iter().all(|&e| !kept(e)));
        let guesses: Vec<usize> = (0..angles.len()).filter(|&e| guess(e)).collect();
        assert!(!guesses.is_empty());
        let mut doubt = p.clone();
        guesses.iter().for_each(|&e| doubt[e] = 0.05);
        let lower = LineRefiner::embedded()
            .refine(&cube, &topo, &doubt)
            .unwrap();
        let candidates: Vec<usize> = guesses.iter().copied().filter(|&e| q[e] >= 0.1).collect();
        assert!(
            candidates.len() >= guesses.len() / 4,
            "{candidates:?} of {guesses:?}"
        );
        assert!(candidates.iter().all(|&e| lower[e] < q[e]));
        assert!(guesses.iter().all(|&e| lower[e] < 0.5));
        assert!(LineRefiner::embedded()
            .refine(&cube, &topo, &p[1..])
            .is_err());
    }
}
