//! The scores of `topgen eval-model` (issue 6, after TopGen Section 5's evaluation):
//! per-edge precision, recall and F1 of the structure lines, the mean angle error of the
//! cross-field modulo 90°, and the final quad metrics, for the learned path and for the
//! classical path (dihedral-threshold lines and the solved field) on the same mesh.

use glam::Vec3;
use serde::Serialize;

use crate::field::{rosy_distance, Frame, Polyvector};
use crate::metrics::QualityReport;
use crate::model::Model;
use crate::pipeline::{self, Options, Output};
use crate::synth::{Family, Sample, Tessellation};
use crate::{Error, Result, TriMesh};

/// The kinds of issue 6's acceptance set: "the held-out split of bevelled, filleted, noisy
/// and marching-cubes meshes" (chamfers are bevels too).
pub const ACCEPTANCE_KINDS: [&str; 5] = [
    "bevelled_box",
    "chamfered_box",
    "filleted_box",
    "noisy",
    "marching_cubes",
];

/// Which held-out samples an evaluation takes: those of any of the named kinds (a
/// family's name, a tessellation's name, or `noisy` for samples with normal noise), or
/// every sample when none is named.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SampleKinds(Vec<String>);

impl SampleKinds {
    /// The filter of `kinds`. Errors on a name that is no family, tessellation or `noisy`.
    pub fn parse(kinds: &[String]) -> Result<SampleKinds> {
        let known: Vec<&str> = Family::ALL
            .iter()
            .map(|f| f.name())
            .chain(Tessellation::ALL.iter().map(|t| t.name()))
            .chain(["noisy"])
            .collect();
        match kinds.iter().find(|k| !known.contains(&k.as_str())) {
            Some(k) => Err(Error::InvalidOption(format!(
                "unknown sample kind {k:?}; the kinds are {}",
                known.join(", ")
            ))),
            None => Ok(SampleKinds(kinds.to_vec())),
        }
    }

    /// Whether `sample` is of one of the kinds (always, when none is named).
    pub fn admits(&self, sample: &Sample) -> bool {
        self.0.is_empty()
            || self.0.iter().any(|k| {
                k == sample.family.name()
                    || k == sample.tessellation.name()
                    || (k == "noisy" && sample.noise > 0.0)
            })
    }
}

/// Counts of a per-edge line classification against the truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct LineScores {
    /// Line edges found.
    pub true_positives: usize,
    /// Edges marked that are not lines.
    pub false_positives: usize,
    /// Line edges missed.
    pub false_negatives: usize,
}

impl LineScores {
    /// Compares `predicted` with `truth` (one flag per edge each). Errors on different lengths.
    pub fn of(predicted: &[bool], truth: &[bool]) -> Result<LineScores> {
        if predicted.len() != truth.len() {
            return Err(Error::InvalidOption(format!(
                "{} predicted edges for {} labelled edges",
                predicted.len(),
                truth.len()
            )));
        }
        let mut s = LineScores::default();
        for (&p, &t) in predicted.iter().zip(truth) {
            match (p, t) {
                (true, true) => s.true_positives += 1,
                (true, false) => s.false_positives += 1,
                (false, true) => s.false_negatives += 1,
                (false, false) => {}
            }
        }
        Ok(s)
    }

    /// TP / (TP + FP); 1 when nothing was marked.
    pub fn precision(&self) -> f64 {
        ratio(
            self.true_positives,
            self.true_positives + self.false_positives,
        )
    }

    /// TP / (TP + FN); 1 when there is nothing to find.
    pub fn recall(&self) -> f64 {
        ratio(
            self.true_positives,
            self.true_positives + self.false_negatives,
        )
    }

    /// 2TP / (2TP + FP + FN), the harmonic mean of precision and recall; 1 when there is
    /// nothing to find and nothing was marked.
    pub fn f1(&self) -> f64 {
        let tp2 = 2 * self.true_positives;
        ratio(tp2, tp2 + self.false_positives + self.false_negatives)
    }
}

impl std::ops::Add for LineScores {
    type Output = LineScores;

    /// The counts of both (micro-averaging over meshes).
    fn add(self, other: LineScores) -> LineScores {
        LineScores {
            true_positives: self.true_positives + other.true_positives,
            false_positives: self.false_positives + other.false_positives,
            false_negatives: self.false_negatives + other.false_negatives,
        }
    }
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 {
        1.0
    } else {
        a as f64 / b as f64
    }
}

/// Mean angle, in degrees in [0, 45], between the cross at `angles` (one per face, in the
/// frames of [`Frame::of_face`]) and the true direction of each face, modulo 90°. Errors on
/// mismatched counts.
pub fn mean_angle_error_deg(mesh: &TriMesh, angles: &[f32], truth: &[Vec3]) -> Result<f64> {
    let n = mesh.triangle_count();
    if angles.len() != n || truth.len() != n {
        return Err(Error::InvalidOption(format!(
            "{} field angles and {} true directions for {n} faces",
            angles.len(),
            truth.len()
        )));
    }
    if n == 0 {
        return Ok(0.0);
    }
    let sum: f64 = (0..n)
        .map(|f| rosy_distance(angles[f] as f64, Frame::of_face(mesh, f).angle_of(truth[f])))
        .sum();
    Ok((sum / n as f64).to_degrees())
}

/// The cross angle of each face's predicted polyvector (its nearest orthogonal cross).
pub fn polyvector_angles(coeffs: &[[f32; 4]]) -> Vec<f32> {
    coeffs
        .iter()
        .map(|&c| Polyvector::from_array(c).angle() as f32)
        .collect()
}

/// The scores of one path on one mesh.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PathScores {
    /// The final structure lines (after cleanup) against the labels.
    pub lines: LineScores,
    /// Mean angle error of the solved cross-field, degrees modulo 90°.
    pub field_error_deg: f64,
    /// The quad mesh's metrics.
    pub quality: QualityReport,
}

/// Learned and classical paths on one labelled mesh.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// The network's lines and the field solved with its prediction as soft target.
    pub learned: PathScores,
    /// Mean angle error of the network's raw face prediction, before the solve.
    pub learned_raw_field_error_deg: f64,
    /// Dihedral-threshold lines and the plain solved field.
    pub classical: PathScores,
}

/// Runs both paths of the pipeline on `mesh` (kept exactly: `pipeline::run_mesh`) and
/// scores them against `line_edges` (per edge of `Topology::new(mesh)`) and `face_dirs`
/// (one true cross direction per face).
pub fn compare(
    mesh: &TriMesh,
    line_edges: &[bool],
    face_dirs: &[Vec3],
    model: &Model,
    options: &Options,
) -> Result<Comparison> {
    let run = |m: Option<&Model>| pipeline::run_mesh(mesh.clone(), options, m, &mut |_, _| true);
    let score = |out: &Output| -> Result<PathScores> {
        Ok(PathScores {
            lines: LineScores::of(&out.lines.edge_mask, line_edges)?,
            field_error_deg: mean_angle_error_deg(mesh, &out.field.angles, face_dirs)?,
            quality: out.report.quality.clone(),
        })
    };
    let learned = run(Some(model))?;
    let raw = learned
        .face_field
        .as_deref()
        .ok_or_else(|| Error::Model("the learned path returned no face field".into()))?;
    let raw_error = mean_angle_error_deg(mesh, &polyvector_angles(raw), face_dirs)?;
    let classical = run(None)?;
    Ok(Comparison {
        learned: score(&learned)?,
        learned_raw_field_error_deg: raw_error,
        classical: score(&classical)?,
    })
}
