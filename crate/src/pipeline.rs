//! The stages in order (DESIGN.md, "The path of one mesh"), with options, progress
//! callbacks, cancellation and timings. This is the only place that knows the order; each
//! stage is a function from plain data to plain data. A stage that is not built yet is
//! reported as `not_available`, never replaced by a fake result.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::clock::now_ms;
use crate::error::{Error, Result};
use crate::field::{self, CrossField, FieldOptions, FieldTarget, Singularity};
use crate::io::{self, export::Polyline, Format, ImportOptions};
use crate::lines::{self, StructureLines};
use crate::mesh::{CleanOptions, PolyMesh, Topology, TriMesh, Warning};
use crate::metrics::{self, QualityReport};
use crate::proxy::{self, Proxy};
use crate::ready;
use crate::remesh::{self, RemeshOptions};
use crate::sample::{check_topology, salient_edges};

/// The embedded sample mesh (an L-shaped bracket block), used when no input is given.
pub const SAMPLE_OBJ: &[u8] = include_bytes!("../assets/sample.obj");

/// Name of the embedded sample, for messages and format detection.
pub const SAMPLE_NAME: &str = "sample.obj";

/// Options of a run. Field names are camelCase in JSON/JS (`targetFaces`, ...).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "camelCase", deny_unknown_fields)]
pub struct Options {
    /// Target number of quads in the output.
    pub target_faces: usize,
    /// Target quad edge length (in input units); overrides `target_faces` when set.
    pub target_edge_length: Option<f32>,
    /// Inputs with more triangles are refused.
    pub max_triangles: usize,
    /// Vertices closer than this fraction of the bounding-box diagonal are welded.
    pub weld_tolerance: f32,
    /// Dihedral angle in degrees from which an edge counts as sharp (TopGen τ, Section 4.1).
    pub sharp_angle_deg: f32,
    /// Edge probability from which the network's prediction, after the line refiner
    /// ([`lines::LineRefiner`]), counts as a structure line (TopGen Section 4.3 thresholds
    /// sigmoid(logit); learned path only: the classical lines are the salient edges at
    /// `sharp_angle_deg`).
    pub line_threshold: f32,
    /// Seed of every random choice, for reproducible output.
    pub seed: u64,
    /// Smaller quads where the surface is curved, larger where it is flat, at about the same
    /// quad count (issue 4 item 5; [`remesh::adaptive`]).
    pub adaptive: bool,
}

impl Default for Options {
    fn default() -> Self {
        let clean = CleanOptions::default();
        Options {
            target_faces: 5000,
            target_edge_length: None,
            max_triangles: clean.max_triangles,
            weld_tolerance: clean.weld_tolerance,
            sharp_angle_deg: 30.0,
            line_threshold: lines::LinesConfig::default().threshold,
            seed: 0,
            adaptive: false,
        }
    }
}

impl Options {
    /// Checks the ranges of the options.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: &str| Err(Error::InvalidOption(m.to_string()));
        if !(1..=10_000_000).contains(&self.target_faces) {
            return bad("targetFaces must be between 1 and 10,000,000");
        }
        if self
            .target_edge_length
            .is_some_and(|l| !(l.is_finite() && l > 0.0))
        {
            return bad("targetEdgeLength must be a positive length");
        }
        if self.max_triangles == 0 {
            return bad("maxTriangles must be positive");
        }
        if !(0.0..0.1).contains(&self.weld_tolerance) {
            return bad(
                "weldTolerance must be in [0, 0.1) (a fraction of the bounding-box diagonal)",
            );
        }
        if !(0.0..=180.0).contains(&self.sharp_angle_deg) {
            return bad("sharpAngleDeg must be between 0 and 180 degrees");
        }
        if !(self.line_threshold > 0.0 && self.line_threshold < 1.0) {
            return bad("lineThreshold must be a probability strictly between 0 and 1");
        }
        Ok(())
    }
}

/// The bytes of one run: the main file and, for a `.gltf`, the files it refers to.
#[derive(Debug, Clone, Copy)]
pub struct Input<'a> {
    /// The main file's bytes.
    pub bytes: &'a [u8],
    /// Its file name (format detection and messages).
    pub name: &'a str,
    /// Side files by name (a `.gltf`'s `.bin` buffers).
    pub side_files: &'a BTreeMap<String, Vec<u8>>,
}

/// Whether a stage ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StageStatus {
    /// The stage ran and produced its result.
    Ran,
    /// The stage exists but this path does not need it (the classical path has no network,
    /// so it needs no samples or queries).
    Skipped,
    /// The stage is not part of this build yet; its result is absent.
    NotAvailable,
    /// The stage ran outside this run, which was given its result (the network's outputs
    /// decoded by worker processes, [`run_with_prediction`]); `ms` is its time there, or 0.
    Given,
}

/// One stage of the run: its name, whether it ran, and how long it took.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StageReport {
    /// Stage name as in DESIGN.md (`import`, `sample`, ...).
    pub name: &'static str,
    /// Whether it ran.
    pub status: StageStatus,
    /// Wall time in milliseconds (0 when it did not run).
    pub ms: f64,
}

/// Counts of the imported mesh.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InputReport {
    /// Detected format; `None` for a mesh given in memory ([`run_with_lines`]).
    pub format: Option<Format>,
    /// Triangles in the file.
    pub source_triangles: usize,
    /// Vertices after welding.
    pub vertices: usize,
    /// Triangles after dropping degenerate ones.
    pub triangles: usize,
    /// Unique edges.
    pub edges: usize,
    /// Edges with one face.
    pub boundary_edges: usize,
    /// Edges with more than two faces.
    pub non_manifold_edges: usize,
    /// Connected components.
    pub components: usize,
}

/// Counts of the structure lines (TopGen Section 4.3's hard constraints).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinesReport {
    /// Salient edges Γ: dihedral angle at least the sharp angle, plus boundary and
    /// non-manifold edges (Section 4.1).
    pub sharp_edges: usize,
    /// Mesh edges on the cleaned structure lines.
    pub line_edges: usize,
    /// Polylines between junctions.
    pub polylines: usize,
    /// Line vertices of degree other than 2.
    pub junctions: usize,
}

/// One singular vertex of the cross-field and its index.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SingularityReport {
    /// The input vertex.
    pub vertex: u32,
    /// Its index (+0.25 for a valence-3 corner, -0.25 for valence 5).
    pub index: f32,
}

/// The cross-field's singularities (DESIGN.md, Knöppel et al. 2013's index per vertex).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FieldReport {
    /// Number of singular vertices.
    pub singularities: usize,
    /// Sum of their indices (the Euler characteristic on a closed surface).
    pub index_sum: f32,
    /// Every singular vertex with its index.
    pub singular_vertices: Vec<SingularityReport>,
}

impl FieldReport {
    /// The report of a field's singular vertices.
    pub fn new(singularities: &[Singularity]) -> FieldReport {
        FieldReport {
            singularities: singularities.len(),
            index_sum: singularities.iter().map(|s| s.quarters).sum::<i32>() as f32 / 4.0,
            singular_vertices: singularities
                .iter()
                .map(|s| SingularityReport {
                    vertex: s.vertex,
                    index: s.index(),
                })
                .collect(),
        }
    }
}

/// What a run did: one JSON object for `--json` and the JS stats.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// `classical` (lines from Γ, field from the solver) or `learned` (the network's).
    pub path: &'static str,
    /// The input's counts.
    pub input: InputReport,
    /// Everything the importer changed or skipped.
    pub warnings: Vec<Warning>,
    /// The structure lines' counts.
    pub lines: LinesReport,
    /// The cross-field's singularities.
    pub field: FieldReport,
    /// Every stage of DESIGN.md in order, with its status and time.
    pub stages: Vec<StageReport>,
    /// Faces of the quad mesh.
    pub output_faces: usize,
    /// How the remesher made them.
    pub remesh: RemeshReport,
    /// The quad mesh's quality against the input (TopGen Table 1's metrics and the
    /// corruption checks).
    pub quality: QualityReport,
    /// What the network did (learned path only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelReport>,
}

/// How the remesher made its result, piece by piece (issue 4: retries, fallbacks, and
/// layouts whose structure lines gave way): a piece that fell back or dropped its lines is
/// what a user looks at first.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RemeshReport {
    /// Manifold pieces the input was split into.
    pub pieces: usize,
    /// Pieces that needed a retry of the field pipeline.
    pub retried_pieces: usize,
    /// Pieces that fell back to splitting their triangles into quads.
    pub fallback_pieces: usize,
    /// Pieces remeshed without their structure lines: the layout with them kept the
    /// contract but was cluttered with irregular vertices, or every try with them failed
    /// (noise read as lines), or their lines held too many quads for the target
    /// ([`remesh::Remeshed::unlined_pieces`]).
    pub unlined_pieces: usize,
    /// Tries of the field pipeline over all pieces.
    pub field_tries: usize,
}

impl RemeshReport {
    /// The report of a remesher result.
    pub fn new(r: &remesh::Remeshed) -> RemeshReport {
        RemeshReport {
            pieces: r.pieces,
            retried_pieces: r.retried_pieces,
            fallback_pieces: r.fallback_pieces,
            unlined_pieces: r.unlined_pieces,
            field_tries: r.field_tries,
        }
    }
}

/// The network's part of a learned run (TopGen Sections 4.1-4.2).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelReport {
    /// `cpu` or `wgpu`.
    pub backend: &'static str,
    /// Encoder + decoder + readback, in milliseconds (wall time over all the workers).
    pub inference_ms: f64,
    /// How many processes decoded the queries (shares of [`predict_part`]); 1 when the
    /// network ran in this one.
    pub workers: usize,
    /// The triangles of the proxy the network read instead of the input
    /// ([`crate::proxy`]: dense meshes); `None` when it read the input itself.
    pub proxy_triangles: Option<usize>,
}

/// The network a run may use: [`crate::model::Model`] with the `model` feature, an
/// uninhabited type without it (so `run_with(.., None, ..)` is the only call).
#[cfg(feature = "model")]
pub type LearnedModel = crate::model::Model;
/// The network a run may use: uninhabited in builds without the `model` feature.
#[cfg(not(feature = "model"))]
pub type LearnedModel = std::convert::Infallible;

/// Results of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// The imported, welded input mesh.
    pub mesh: TriMesh,
    /// Its edge topology.
    pub topology: Topology,
    /// The structure lines on `mesh`.
    pub lines: StructureLines,
    /// The cross-field on `mesh`'s faces.
    pub field: CrossField,
    /// The quad mesh.
    pub quads: PolyMesh,
    /// The network's cross-field per face, (Re c0, Im c0, Re c1, Im c1) in the face frame
    /// (learned path only): the soft target of the field solve; zeros (no target) where the
    /// network read a proxy ([`crate::proxy`]).
    pub face_field: Option<Vec<[f32; 4]>>,
    /// What happened.
    pub report: Report,
}

impl Output {
    /// The structure lines as polylines of positions, for export and display.
    pub fn line_polylines(&self) -> Vec<Polyline> {
        line_polylines(&self.mesh, &self.lines)
    }

    /// The cross-field as two short segments per face through its barycenter, for export
    /// and display ([`field_crosses`]).
    pub fn field_crosses(&self) -> Vec<Polyline> {
        field_crosses(&self.mesh, &self.field)
    }
}

/// Structure lines on `mesh` as polylines of positions, for export and display.
pub fn line_polylines(mesh: &TriMesh, lines: &StructureLines) -> Vec<Polyline> {
    lines
        .polylines
        .iter()
        .map(|l| l.iter().map(|&v| mesh.positions[v as usize]).collect())
        .collect()
}

/// A cross-field as two short segments per face through its barycenter (a cross of
/// half-size `0.35 * sqrt(area)`), for export and display.
pub fn field_crosses(mesh: &TriMesh, field: &CrossField) -> Vec<Polyline> {
    let mut out = Vec::with_capacity(mesh.triangle_count() * 2);
    for (f, d) in field.directions().into_iter().enumerate() {
        let c = mesh.face_center(f);
        let n = mesh.face_normal(f);
        let size = 0.35 * (mesh.face_area(f) as f32).sqrt();
        for axis in [d, n.cross(d)] {
            out.push(vec![c - axis * size, c + axis * size]);
        }
    }
    out
}

/// Times the stages, reports progress and stops when the caller cancels.
struct Stages<'p> {
    reports: Vec<StageReport>,
    progress: &'p mut dyn FnMut(&str, f32) -> bool,
}

impl Stages<'_> {
    /// Number of stages a run reports, for the progress fraction.
    const COUNT: f32 = 8.0;

    /// The stage log of a run, once `options` are checked.
    fn checked<'b>(
        options: &Options,
        progress: &'b mut dyn FnMut(&str, f32) -> bool,
    ) -> Result<Stages<'b>> {
        options.validate()?;
        Ok(Stages {
            reports: Vec::new(),
            progress,
        })
    }

    fn start(&mut self, name: &str) -> Result<f64> {
        if (self.progress)(name, self.reports.len() as f32 / Self::COUNT) {
            Ok(now_ms())
        } else {
            Err(Error::Cancelled)
        }
    }

    /// Runs one stage and records its time.
    fn run<T>(&mut self, name: &'static str, stage: impl FnOnce() -> Result<T>) -> Result<T> {
        let t0 = self.start(name)?;
        let out = stage()?;
        self.ran(name, t0);
        Ok(out)
    }

    /// Records a stage that started at `t0` (from [`Stages::start`]) and has finished.
    fn ran(&mut self, name: &'static str, t0: f64) {
        self.reports.push(StageReport {
            name,
            status: StageStatus::Ran,
            ms: now_ms() - t0,
        });
    }

    /// Records a stage that ran elsewhere and took `ms` milliseconds there.
    fn given(&mut self, name: &'static str, ms: f64) -> Result<()> {
        self.start(name)?;
        self.reports.push(StageReport {
            name,
            status: StageStatus::Given,
            ms,
        });
        Ok(())
    }

    /// Records a stage that did not run.
    fn not_run(&mut self, name: &'static str, status: StageStatus) -> Result<()> {
        self.start(name)?;
        self.reports.push(StageReport {
            name,
            status,
            ms: 0.0,
        });
        Ok(())
    }
}

/// Runs the pipeline on the classical path. `progress(stage, fraction)` is called as each
/// stage starts and with `"done"` at the end; when it returns `false` the run stops with
/// [`Error::Cancelled`].
pub fn run(
    input: &Input,
    options: &Options,
    progress: &mut dyn FnMut(&str, f32) -> bool,
) -> Result<Output> {
    run_with(input, options, None, progress)
}

/// Runs the pipeline; with `model` on the learned path (sample, query, network, lines from
/// its edge probabilities), else on the classical one. Progress as in [`run`]. In the
/// browser a model on WebGPU needs [`run_with_async`] (WebGPU reads results back only
/// asynchronously); everywhere else both give the same output.
pub fn run_with(
    input: &Input,
    options: &Options,
    model: Option<&LearnedModel>,
    progress: &mut dyn FnMut(&str, f32) -> bool,
) -> Result<Output> {
    synchronously(run_with_async(input, options, model, progress))
}

/// The result of a pipeline future that never waits (every backend but WebGPU in the
/// browser), or an error saying to use the async API.
fn synchronously(run: impl std::future::Future<Output = Result<Output>>) -> Result<Output> {
    ready::poll_once(run).unwrap_or_else(|| {
        Err(Error::Model(
            "this backend reads results asynchronously: use run_with_async".into(),
        ))
    })
}

/// [`run_with`] as a future: the network's results are awaited (`into_data_async`), the
/// only way WebGPU allows in the browser; every other stage runs synchronously.
pub async fn run_with_async(
    input: &Input<'_>,
    options: &Options,
    model: Option<&LearnedModel>,
    progress: &mut dyn FnMut(&str, f32) -> bool,
) -> Result<Output> {
    let mut stages = Stages::checked(options, progress)?;
    let (mesh, topology, source) = import_stage(&mut stages, input, options)?;
    let lines = match model {
        Some(model) => LineSource::Network(model),
        None => LineSource::Classical,
    };
    from_lines(stages, mesh, topology, source, options, lines).await
}

/// Runs the pipeline on the learned path with the network's outputs given instead of
/// computed: `predicted` (the whole mesh's, e.g. the shares of [`predict_part`] that
/// worker processes decoded, concatenated) must belong to the mesh that `input` imports
/// to. The sample, query and model stages are reported as given (the model stage with
/// `predicted.model.inference_ms`); everything else as in [`run_with`]. Errors when the
/// prediction's sizes do not fit the mesh or its numbers are not finite. Needs no network
/// in the build.
pub fn run_with_prediction(
    input: &Input<'_>,
    options: &Options,
    predicted: Predicted,
    progress: &mut dyn FnMut(&str, f32) -> bool,
) -> Result<Output> {
    let mut stages = Stages::checked(options, progress)?;
    let (mesh, topology, source) = import_stage(&mut stages, input, options)?;
    let lines = LineSource::Predicted(predicted);
    synchronously(from_lines(stages, mesh, topology, source, options, lines))
}

/// The import stage: the file's mesh, cleaned and welded as `options` say, its topology
/// and what the report says about the source.
fn import_stage(
    stages: &mut Stages<'_>,
    input: &Input<'_>,
    options: &Options,
) -> Result<(TriMesh, Topology, Source)> {
    let import_options = ImportOptions {
        clean: CleanOptions {
            weld_tolerance: options.weld_tolerance,
            max_triangles: options.max_triangles,
        },
    };
    let (imported, topology) = stages.run("import", || {
        let imported = io::import(input.bytes, input.name, input.side_files, &import_options)?;
        let topology = Topology::new(&imported.mesh);
        Ok((imported, topology))
    })?;
    let source = Source {
        format: Some(imported.format),
        source_triangles: imported.source_triangles,
        warnings: imported.warnings,
    };
    Ok((imported.mesh, topology, source))
}

/// Imports a mesh file as the pipeline does (its first stage, with `options`' welding and
/// size limit): the mesh that [`run_with`] remeshes, e.g. for [`predict_part`] in other
/// processes before [`run_with_prediction`].
pub fn import_mesh(input: &Input<'_>, options: &Options) -> Result<TriMesh> {
    let mut quiet = |_: &str, _: f32| true;
    let mut stages = Stages::checked(options, &mut quiet)?;
    import_stage(&mut stages, input, options).map(|(mesh, _, _)| mesh)
}

/// Where a run's structure lines (and on the learned path the field's soft target) come
/// from.
enum LineSource<'m> {
    /// The salient edges at the sharp angle, no network.
    Classical,
    /// The network, run here.
    Network(&'m LearnedModel),
    /// The network's outputs, computed elsewhere.
    Predicted(Predicted),
}

/// Runs the pipeline from the structure lines on on a mesh given in memory (no import:
/// the mesh is kept exactly, so per-edge and per-face data of the caller stay aligned with
/// the output, e.g. for `topgen eval-model`); with `model` on the learned path, else on the
/// classical one. The import stage is reported as skipped. Progress as in [`run`].
pub fn run_mesh(
    mesh: TriMesh,
    options: &Options,
    model: Option<&LearnedModel>,
    progress: &mut dyn FnMut(&str, f32) -> bool,
) -> Result<Output> {
    let mut stages = Stages::checked(options, progress)?;
    stages.not_run("import", StageStatus::Skipped)?;
    let topology = Topology::new(&mesh);
    let source = Source {
        format: None,
        source_triangles: mesh.triangle_count(),
        warnings: Vec::new(),
    };
    let lines = match model {
        Some(model) => LineSource::Network(model),
        None => LineSource::Classical,
    };
    synchronously(from_lines(stages, mesh, topology, source, options, lines))
}

/// The lines stage from `source`, then [`finish`].
async fn from_lines(
    mut stages: Stages<'_>,
    mesh: TriMesh,
    topology: Topology,
    source: Source,
    options: &Options,
    lines: LineSource<'_>,
) -> Result<Output> {
    let (lines, learned) = match lines {
        LineSource::Classical => {
            for name in ["sample", "query"] {
                stages.not_run(name, StageStatus::Skipped)?;
            }
            stages.not_run("model", StageStatus::NotAvailable)?;
            let lines = stages.run("lines", || structure_lines(&mesh, &topology, None, options))?;
            (lines, None)
        }
        #[cfg(feature = "model")]
        LineSource::Network(model) => {
            let (lines, learned) =
                learned_lines(&mut stages, &mesh, &topology, options, model).await?;
            (lines, Some(learned))
        }
        #[cfg(not(feature = "model"))]
        LineSource::Network(never) => match *never {},
        LineSource::Predicted(predicted) => {
            let t0 = now_ms();
            let predicted = predicted.on_mesh(&mesh, &topology, options)?;
            predicted.check_whole(&mesh, &topology)?;
            let carried_ms = now_ms() - t0;
            for name in ["sample", "query"] {
                stages.not_run(name, StageStatus::Given)?;
            }
            stages.given("model", predicted.model.inference_ms + carried_ms)?;
            let lines = stages.run("lines", || {
                structure_lines(
                    &mesh,
                    &topology,
                    Some(&predicted.edge_probabilities),
                    options,
                )
            })?;
            (lines, Some((predicted.model, predicted.face_field)))
        }
    };
    finish(stages, mesh, topology, lines, learned, source, options)
}

/// Runs the stages after the structure lines (field onwards) on an imported mesh with the
/// lines given as one flag per edge of `topology`, e.g. a layout edited by hand: the mask
/// is kept exactly (no threshold, gap bridging or spur removal). Progress and cancellation
/// as in [`run`]; the stages before `lines` are reported as skipped, and the report's
/// input has no file format and no warnings. Errors when `topology` is not `mesh`'s or the
/// mask's length is not its edge count.
pub fn run_with_lines(
    mesh: TriMesh,
    topology: Topology,
    edge_mask: &[bool],
    options: &Options,
    progress: &mut dyn FnMut(&str, f32) -> bool,
) -> Result<Output> {
    let mut stages = Stages::checked(options, progress)?;
    for name in ["import", "sample", "query", "model"] {
        stages.not_run(name, StageStatus::Skipped)?;
    }
    let exact = lines::LinesConfig {
        threshold: 0.5,
        min_spur_length: 0.0,
        min_isolated_length: 0.0,
        bridge_gaps: false,
        crisp_crease_angle: None,
        ..lines::LinesConfig::default()
    };
    let lines = stages.run("lines", || {
        let p: Vec<f32> = edge_mask.iter().map(|&m| f32::from(u8::from(m))).collect();
        lines::extract(&mesh, &topology, &p, &exact, None)
    })?;
    let source = Source {
        format: None,
        source_triangles: mesh.triangle_count(),
        warnings: Vec::new(),
    };
    finish(stages, mesh, topology, lines, None, source, options)
}

/// What the import stage said about the input, for the report.
struct Source {
    format: Option<Format>,
    source_triangles: usize,
    warnings: Vec<Warning>,
}

/// The stages from the cross-field on, shared by [`run_with`] and [`run_with_lines`]:
/// the field (with the network's prediction as its soft target on the learned path), the
/// remesher, the metrics, and the report.
fn finish(
    mut stages: Stages,
    mesh: TriMesh,
    topology: Topology,
    lines: StructureLines,
    learned: Option<Learned>,
    source: Source,
    options: &Options,
) -> Result<Output> {
    let (model_report, face_field) = learned.unzip();
    let tau = options.sharp_angle_deg.to_radians();
    let sharp_edges = salient_edges(&mesh, &topology, tau)
        .iter()
        .filter(|&&s| s)
        .count();
    let field = stages.run("field", || {
        cross_field(&mesh, &topology, &lines.edge_mask, face_field.as_deref())
    })?;
    let singularities = field::singularities(&mesh, &topology, &field);
    let remeshed = stages.run("remesh", || {
        let directions = field.directions();
        // The network's field solved again without the lines, for the remesher's tries
        // that drop them (the remesh stage's time includes it where it is solved).
        let no_lines = vec![false; topology.edge_count()];
        let unlined = |target: &[[f32; 4]]| {
            cross_field(&mesh, &topology, &no_lines, Some(target))
                .ok()
                .map(|f| f.directions())
        };
        let unlined = face_field.as_deref().map(|t| move || unlined(t));
        let guidance = remesh::Guidance {
            directions: Some(&directions),
            unlined: unlined.as_ref().map(|f| f as &remesh::UnlinedField),
        };
        quadrangulate_guided(&mesh, &topology, &lines.edge_mask, guidance, options)
    })?;
    let remesh_report = RemeshReport::new(&remeshed);
    let mut warnings = source.warnings;
    if remeshed.off_target() {
        let off = remeshed.count_error();
        let why = if off > 0.0 {
            "some small pieces hold more quads than their share, even without their \
             structure lines and with the other pieces coarser"
        } else {
            "the layouts that keep the contract are coarser than the density asks for"
        };
        warnings.push(Warning::new(
            "face_count_off_target",
            format!(
                "{} quads for a target of {:.0} ({:+.0}%): {why}",
                remeshed.mesh.face_count(),
                remeshed.target_faces,
                100.0 * off
            ),
        ));
    }
    let quads = remeshed.mesh;
    let quality = stages.run("metrics", || Ok(metrics::report(&mesh, &quads)))?;
    (stages.progress)("done", 1.0);
    let (boundary_edges, non_manifold_edges) = topology.edge_kind_counts();
    let report = Report {
        path: if model_report.is_some() {
            "learned"
        } else {
            "classical"
        },
        input: InputReport {
            format: source.format,
            source_triangles: source.source_triangles,
            vertices: mesh.vertex_count(),
            triangles: mesh.triangle_count(),
            edges: topology.edge_count(),
            boundary_edges,
            non_manifold_edges,
            components: topology.component_count,
        },
        warnings,
        lines: LinesReport {
            sharp_edges,
            line_edges: lines.edge_count(),
            polylines: lines.polyline_count(),
            junctions: lines.junction_count(),
        },
        field: FieldReport::new(&singularities),
        stages: stages.reports,
        output_faces: quads.face_count(),
        remesh: remesh_report,
        quality,
        model: model_report,
    };
    Ok(Output {
        mesh,
        topology,
        lines,
        field,
        quads,
        face_field,
        report,
    })
}

/// What the learned path adds to a run: the network's report and its face field.
type Learned = (ModelReport, Vec<[f32; 4]>);

/// The learned path's stages up to the structure lines (TopGen Sections 4.1-4.2): the
/// network ([`network_stages`]), then the lines from its edge probabilities.
#[cfg(feature = "model")]
async fn learned_lines(
    stages: &mut Stages<'_>,
    mesh: &TriMesh,
    topo: &Topology,
    options: &Options,
    model: &LearnedModel,
) -> Result<(StructureLines, Learned)> {
    let whole = crate::model::QueryPart::WHOLE;
    let predicted = network_stages(stages, mesh, topo, options, model, whole).await?;
    let lines = stages.run("lines", || {
        structure_lines(mesh, topo, Some(&predicted.edge_probabilities), options)
    })?;
    Ok((lines, (predicted.model, predicted.face_field)))
}

/// What the network predicts on a mesh (TopGen Section 4.2's two heads), or on the rows of
/// one share of its queries ([`predict_part`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Predicted {
    /// sigmoid(logit) per edge of the mesh's [`Topology`] (of `edge_rows`): the
    /// probability that the edge is on a structure line.
    pub edge_probabilities: Vec<f32>,
    /// Per face (of `face_rows`): (Re c0, Im c0, Re c1, Im c1) of the cross-field's
    /// polyvector in the face's frame (DESIGN.md "Representations"); none on the rows of a
    /// proxy (its edges alone are decoded) and zeros (no target for the field) when carried
    /// back from one.
    pub face_field: Vec<[f32; 4]>,
    /// The edges these probabilities are of: all of them unless a share was decoded.
    pub edge_rows: std::ops::Range<usize>,
    /// The faces this field is of: all of them unless a share was decoded.
    pub face_rows: std::ops::Range<usize>,
    /// The edges of the network's proxy ([`crate::proxy`]) as pairs of the mesh's vertices
    /// when these rows are of it: a share of a dense mesh's queries, which only all the
    /// shares together carry back to the mesh ([`Predicted::on_mesh`], along these edges
    /// without making the proxy again). `None` when the rows are of the mesh's edges and
    /// faces.
    pub proxy_edges: Option<Vec<[u32; 2]>>,
    /// Where the network ran and how long it took.
    pub model: ModelReport,
}

impl Predicted {
    /// This prediction on `mesh`'s edges and faces: as it is when its sizes are the mesh's,
    /// carried back from the network's proxy of `mesh` when they are the proxy's (the
    /// shares of [`predict_part`] on a dense mesh, concatenated: the proxy's edges, no face
    /// field): along its `proxy_edges` when they are given for every probability, else
    /// along the edges of the proxy made again (at `options`' density, see
    /// [`crate::proxy`]). Errors when they are neither.
    pub fn on_mesh(self, mesh: &TriMesh, topo: &Topology, options: &Options) -> Result<Predicted> {
        let sizes = (self.edge_probabilities.len(), self.face_field.len());
        if sizes == (topo.edge_count(), mesh.triangle_count()) {
            return Ok(Predicted {
                proxy_edges: None,
                ..self
            });
        }
        if let Some(edges) = &self.proxy_edges {
            let vertices = mesh.vertex_count() as u32;
            if edges.len() == sizes.0
                && sizes.1 == 0
                && edges.iter().flatten().all(|&v| v < vertices)
            {
                let probabilities =
                    proxy::carried_back(mesh, topo, edges, &self.edge_probabilities);
                return Ok(on_input(mesh, probabilities, self.model));
            }
        }
        let proxy = network_proxy(mesh, topo, options);
        match proxy {
            // A prediction with a field of the proxy's faces (from a version that decoded
            // them) is read too; that field is not used either.
            Some(p)
                if sizes.0 == p.topology.edge_count()
                    && [0, p.mesh.triangle_count()].contains(&sizes.1) =>
            {
                Ok(carried_back(&p, mesh, topo, self))
            }
            _ => Err(Error::InvalidOption(format!(
                "the prediction has {} edge probabilities and {} face fields; the mesh has {} \
                 edges and {} faces{}",
                sizes.0,
                sizes.1,
                topo.edge_count(),
                mesh.triangle_count(),
                proxy.map_or(String::new(), |p| format!(
                    ", the network's proxy of it {} edges (and no face fields, or {})",
                    p.topology.edge_count(),
                    p.mesh.triangle_count()
                ))
            ))),
        }
    }

    /// Checks that this is the whole mesh's prediction with finite numbers (probabilities
    /// in [0, 1]), as [`run_with_prediction`] needs.
    fn check_whole(&self, mesh: &TriMesh, topo: &Topology) -> Result<()> {
        let (edges, faces) = (topo.edge_count(), mesh.triangle_count());
        if self.edge_rows != (0..edges)
            || self.face_rows != (0..faces)
            || self.edge_probabilities.len() != edges
            || self.face_field.len() != faces
        {
            return Err(Error::InvalidOption(format!(
                "the prediction has {} edge probabilities and {} face fields (rows {:?}, {:?}); \
                 the mesh has {edges} edges and {faces} faces",
                self.edge_probabilities.len(),
                self.face_field.len(),
                self.edge_rows,
                self.face_rows
            )));
        }
        if !self
            .edge_probabilities
            .iter()
            .all(|p| (0.0..=1.0).contains(p))
            || !self.face_field.iter().flatten().all(|v| v.is_finite())
        {
            return Err(Error::InvalidOption(
                "the prediction's probabilities must lie in [0, 1] and its face field be finite"
                    .into(),
            ));
        }
        Ok(())
    }
}

/// The network stage alone, for callers that run the stages one by one (e.g. an editor
/// that shows the probabilities before choosing a threshold): Sharp Edge Sampling, the
/// queries and the network on `mesh` (TopGen Sections 4.1-4.2). `options` gives the sharp
/// angle τ and the seed.
#[cfg(feature = "model")]
pub async fn predict(
    mesh: &TriMesh,
    topo: &Topology,
    options: &Options,
    model: &LearnedModel,
) -> Result<Predicted> {
    predict_part(mesh, topo, options, model, crate::model::QueryPart::WHOLE).await
}

/// [`predict`] of one share of the queries (`part`, see [`crate::model::QueryPart`]): what
/// each of several processes decodes of one mesh (wasm has no threads); the shares in
/// order, concatenated, are [`predict`]'s outputs bit for bit.
#[cfg(feature = "model")]
pub async fn predict_part(
    mesh: &TriMesh,
    topo: &Topology,
    options: &Options,
    model: &LearnedModel,
    part: crate::model::QueryPart,
) -> Result<Predicted> {
    let mut quiet = |_: &str, _: f32| true;
    let mut stages = Stages::checked(options, &mut quiet)?;
    check_topology(mesh, topo)?;
    network_stages(&mut stages, mesh, topo, options, model, part).await
}

/// Sharp Edge Sampling and anchors at the network's sizes, queries, then the network on
/// the share `part` of the queries (TopGen Sections 4.1-4.2), each timed as its stage.
#[cfg(feature = "model")]
async fn network_stages(
    stages: &mut Stages<'_>,
    mesh: &TriMesh,
    topo: &Topology,
    options: &Options,
    model: &LearnedModel,
    part: crate::model::QueryPart,
) -> Result<Predicted> {
    use crate::{model, query, sample};
    let base = sample::SampleConfig {
        tau: options.sharp_angle_deg.to_radians(),
        seed: options.seed,
        ..sample::SampleConfig::default()
    };
    let sc = model.config().sample_config(&base);
    // A dense mesh is read through its proxy (built in the sample stage). The network reads
    // it in the unit-diagonal frame (the `model` module's input convention); Γ and the
    // topology do not depend on it.
    let t0 = stages.start("sample")?;
    let proxy = network_proxy(mesh, topo, options);
    let (read, read_topo) = proxy
        .as_ref()
        .map_or((mesh, topo), |p| (&p.mesh, &p.topology));
    let (unit, _, _) = read.normalized();
    let ses = sample::ses(&unit, read_topo, &sc)?;
    let anchors = sample::anchors(&ses, &sc);
    stages.ran("sample", t0);
    // A proxy's face field is not used ([`carried_back`]): only its edges are decoded.
    let queries = stages.run("query", || {
        let build = if proxy.is_some() {
            query::build_edges
        } else {
            query::build
        };
        build(&unit, read_topo, &model.config().query_config())
    })?;
    let t0 = stages.start("model")?;
    let chunk = model::DEFAULT_CHUNK;
    let prediction =
        model::predict_part_async(model, &ses, &anchors, &queries, chunk, part).await?;
    let predicted = Predicted {
        edge_probabilities: prediction.edge_probabilities(),
        face_field: prediction.face_coeffs,
        edge_rows: part.rows(queries.edges.count, chunk),
        face_rows: part.rows(queries.faces.count, chunk),
        proxy_edges: None,
        model: ModelReport {
            backend: model.backend().name(),
            inference_ms: 0.0,
            workers: 1,
            proxy_triangles: proxy.as_ref().map(|p| p.mesh.triangle_count()),
        },
    };
    let mut predicted = match &proxy {
        Some(p) if part == model::QueryPart::WHOLE => carried_back(p, mesh, topo, predicted),
        Some(p) => Predicted {
            proxy_edges: Some(p.input_edges()),
            ..predicted
        },
        None => predicted,
    };
    stages.ran("model", t0);
    predicted.model.inference_ms = stages.reports.last().map_or(0.0, |s| s.ms);
    Ok(predicted)
}

/// The proxy the network reads of `mesh` at `options`' density and sharp angle
/// ([`Proxy::of`]), or `None` when it reads the mesh itself. The density is the target
/// face count, or the mesh's area over the target edge length squared, as the remesher
/// reads them.
fn network_proxy(mesh: &TriMesh, topo: &Topology, options: &Options) -> Option<Proxy> {
    let target_quads = match options.target_edge_length {
        Some(l) => mesh.area() / (l as f64 * l as f64),
        None => options.target_faces as f64,
    };
    Proxy::of(
        mesh,
        topo,
        target_quads,
        options.sharp_angle_deg.to_radians(),
    )
}

/// The whole prediction `on_proxy` of `proxy`'s edges and faces carried back to `mesh`
/// ([`proxy::carried_back`], [`on_input`]).
fn carried_back(proxy: &Proxy, mesh: &TriMesh, topo: &Topology, on_proxy: Predicted) -> Predicted {
    let probabilities = proxy::carried_back(
        mesh,
        topo,
        &proxy.input_edges(),
        &on_proxy.edge_probabilities,
    );
    let model = ModelReport {
        proxy_triangles: Some(proxy.mesh.triangle_count()),
        ..on_proxy.model
    };
    on_input(mesh, probabilities, model)
}

/// The prediction on `mesh` of a proxy's edges carried back to the mesh's
/// (`edge_probabilities`): with a face field of zeros, no soft target for the field solve
/// (see the `proxy` module: the proxy's is noisier).
fn on_input(mesh: &TriMesh, edge_probabilities: Vec<f32>, model: ModelReport) -> Predicted {
    let face_field = vec![[0.0; 4]; mesh.triangle_count()];
    Predicted {
        edge_rows: 0..edge_probabilities.len(),
        face_rows: 0..face_field.len(),
        edge_probabilities,
        face_field,
        proxy_edges: None,
        model,
    }
}

/// The structure-lines stage alone (TopGen Section 4.3's hard constraints): with the
/// network's per-edge `probabilities`, refined by the built-in [`lines::LineRefiner`]
/// (fit to the built-in weights), the edges whose refined probability is at or above
/// `options.line_threshold` and
/// the crisp creases at least as sharp as the default crisp angle and
/// `options.sharp_angle_deg` ([`lines::crisp_creases`]), after `lines::extract`'s
/// cleanup; without, the classical lines (the salient edges Γ at
/// `options.sharp_angle_deg`).
pub fn structure_lines(
    mesh: &TriMesh,
    topo: &Topology,
    probabilities: Option<&[f32]>,
    options: &Options,
) -> Result<StructureLines> {
    options.validate()?;
    match probabilities {
        None => lines::classical(mesh, topo, options.sharp_angle_deg.to_radians()),
        Some(p) => {
            check_topology(mesh, topo)?;
            if p.len() != topo.edge_count() {
                return Err(Error::InvalidOption(format!(
                    "{} edge probabilities for a mesh with {} edges",
                    p.len(),
                    topo.edge_count()
                )));
            }
            let refined = lines::LineRefiner::embedded().refine(mesh, topo, p)?;
            let default = lines::LinesConfig::default();
            let config = lines::LinesConfig {
                threshold: options.line_threshold,
                crisp_crease_angle: default
                    .crisp_crease_angle
                    .map(|a| a.max(options.sharp_angle_deg.to_radians())),
                ..default
            };
            lines::extract(mesh, topo, &refined, &config, None)
        }
    }
}

/// The cross-field stage alone (DESIGN.md "The path of one mesh"): the field solved with
/// the lines `edge_mask` (one flag per edge of `topo`) as hard constraints and, when given,
/// the network's per-face polyvector `face_field` as its soft target.
pub fn cross_field(
    mesh: &TriMesh,
    topo: &Topology,
    edge_mask: &[bool],
    face_field: Option<&[[f32; 4]]>,
) -> Result<CrossField> {
    check_topology(mesh, topo)?;
    if edge_mask.len() != topo.edge_count() {
        return Err(Error::InvalidOption(format!(
            "the line mask has {} entries but the mesh has {} edges",
            edge_mask.len(),
            topo.edge_count()
        )));
    }
    if let Some(f) = face_field.filter(|f| f.len() != mesh.triangle_count()) {
        return Err(Error::InvalidOption(format!(
            "the face field has {} entries but the mesh has {} faces",
            f.len(),
            mesh.triangle_count()
        )));
    }
    let field_options = FieldOptions {
        target: face_field.map(|f| FieldTarget::Polyvector(f.to_vec())),
        ..FieldOptions::default()
    };
    field::solve_field(mesh, topo, edge_mask, &field_options)
}

/// The remesh stage alone (TopGen Section 4.3): pure quads at the options' density with the
/// lines `edge_mask` as hard constraints and, when given, one field direction per face as
/// soft guidance.
pub fn quadrangulate(
    mesh: &TriMesh,
    topo: &Topology,
    edge_mask: &[bool],
    directions: Option<&[glam::Vec3]>,
    options: &Options,
) -> Result<PolyMesh> {
    quadrangulate_detailed(mesh, topo, edge_mask, directions, options).map(|r| r.mesh)
}

/// [`quadrangulate`] with how each piece was made ([`RemeshReport`]).
pub fn quadrangulate_detailed(
    mesh: &TriMesh,
    topo: &Topology,
    edge_mask: &[bool],
    directions: Option<&[glam::Vec3]>,
    options: &Options,
) -> Result<remesh::Remeshed> {
    let guidance = remesh::Guidance {
        directions,
        unlined: None,
    };
    quadrangulate_guided(mesh, topo, edge_mask, guidance, options)
}

/// [`quadrangulate_detailed`] with the remesher's whole [`remesh::Guidance`].
fn quadrangulate_guided(
    mesh: &TriMesh,
    topo: &Topology,
    edge_mask: &[bool],
    guidance: remesh::Guidance,
    options: &Options,
) -> Result<remesh::Remeshed> {
    options.validate()?;
    check_topology(mesh, topo)?;
    let remesh_options = RemeshOptions {
        target_faces: options.target_faces,
        target_edge_length: options.target_edge_length,
        seed: options.seed,
        adaptive: options.adaptive,
        ..RemeshOptions::default()
    };
    remesh::quadrangulate_guided(mesh, topo, edge_mask, guidance, &remesh_options)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_sample(options: &Options) -> Result<Output> {
        let side = BTreeMap::new();
        let input = Input {
            bytes: SAMPLE_OBJ,
            name: SAMPLE_NAME,
            side_files: &side,
        };
        run(&input, options, &mut |_, _| true)
    }

    #[test]
    fn sample_is_a_closed_manifold_and_unbuilt_stages_say_so() {
        let out = run_sample(&Options::default()).unwrap();
        let r = &out.report.input;
        assert_eq!(
            (r.boundary_edges, r.non_manifold_edges, r.components),
            (0, 0, 1)
        );
        assert_eq!(r.vertices as i64 - r.edges as i64 + r.triangles as i64, 2);
        let status: Vec<_> = out
            .report
            .stages
            .iter()
            .map(|s| (s.name, s.status))
            .collect();
        use StageStatus::*;
        assert_eq!(
            status,
            [
                ("import", Ran),
                ("sample", Skipped),
                ("query", Skipped),
                ("model", NotAvailable),
                ("lines", Ran),
                ("field", Ran),
                ("remesh", Ran),
                ("metrics", Ran)
            ]
        );
        assert_eq!(out.report.path, "classical");
        let remesh = &out.report.remesh;
        assert_eq!((remesh.pieces, remesh.fallback_pieces), (1, 0));
        assert!(remesh.field_tries >= 1);
        let q = &out.report.quality;
        assert!(!q.corrupted, "{:?}", q.corruption);
        assert_eq!(q.quad_fraction, 1.0);
        assert_eq!(out.quads.face_count(), out.report.output_faces);
        let faces = out.report.output_faces as f64;
        assert!((faces - 5000.0).abs() <= 0.15 * 5000.0, "{faces} faces");
        // The bracket's creases: the L profile's 6 sides on each cap + 6 vertical edges.
        assert_eq!(out.report.lines.polylines, 18);
        assert_eq!(out.line_polylines().len(), 18);
        assert_eq!(out.report.field.index_sum, 2.0);
        assert_eq!(out.field_crosses().len(), 2 * 612);
    }

    /// `f` of the sample's input and a network with seeded tiny() weights.
    #[cfg(feature = "model")]
    fn with_sample_and_network<T>(f: impl FnOnce(&Input, &LearnedModel) -> T) -> T {
        use crate::model::{Model, ModelConfig, ModelDevice};
        let model = Model::random(&ModelConfig::tiny(), 0, &ModelDevice::cpu()).unwrap();
        let side = BTreeMap::new();
        let input = Input {
            bytes: SAMPLE_OBJ,
            name: SAMPLE_NAME,
            side_files: &side,
        };
        f(&input, &model)
    }

    /// The sample on the learned path, with seeded tiny() weights.
    #[cfg(feature = "model")]
    fn run_sample_learned(options: &Options) -> Output {
        with_sample_and_network(|input, model| {
            run_with(input, options, Some(model), &mut |_, _| true).unwrap()
        })
    }

    #[cfg(feature = "model")]
    #[test]
    fn weights_take_the_learned_path() {
        let out = run_sample_learned(&Options::default());
        assert_eq!(out.report.path, "learned");
        let m = out.report.model.as_ref().unwrap();
        assert_eq!(m.backend, "cpu");
        assert!(m.inference_ms >= 0.0);
        let ran: Vec<_> = out.report.stages[..5]
            .iter()
            .map(|s| (s.name, s.status))
            .collect();
        use StageStatus::Ran;
        assert_eq!(
            ran,
            [
                ("import", Ran),
                ("sample", Ran),
                ("query", Ran),
                ("model", Ran),
                ("lines", Ran)
            ]
        );
        assert_eq!(out.face_field.unwrap().len(), out.mesh.triangle_count());
        let json = serde_json::to_value(&out.report).unwrap();
        assert_eq!(json["model"]["backend"], "cpu");
        assert!(run_sample(&Options::default())
            .unwrap()
            .report
            .model
            .is_none());
    }

    /// The prediction decoded in shares elsewhere and given to the run gives the same
    /// output as the network run in it; the stages say it was given, and a prediction
    /// that does not fit the mesh is an error.
    #[cfg(feature = "model")]
    #[test]
    fn a_given_prediction_takes_the_learned_path() {
        with_sample_and_network(a_given_prediction_on)
    }

    /// On a mesh dense for its target the shares are of the network's proxy: concatenated
    /// and given, they are carried back as the run in one process carries its own back.
    #[cfg(feature = "model")]
    #[test]
    fn a_given_prediction_of_the_proxy_is_carried_back() {
        let cube = crate::mesh::shapes::cube(58);
        let faces: Vec<Vec<u32>> = cube.triangles.iter().map(|t| t.to_vec()).collect();
        let bytes = io::export::obj(&PolyMesh::new(cube.positions.clone(), &faces).unwrap());
        let side = BTreeMap::new();
        let input = Input {
            bytes: &bytes,
            name: "cube.obj",
            side_files: &side,
        };
        with_sample_and_network(|_, model| a_given_prediction_on(&input, model));
    }

    #[cfg(feature = "model")]
    fn a_given_prediction_on(input: &Input, model: &LearnedModel) {
        use crate::model::QueryPart;
        let options = Options {
            target_faces: 500,
            ..Options::default()
        };
        let direct = run_with(input, &options, Some(model), &mut |_, _| true).unwrap();
        let mesh = import_mesh(input, &options).unwrap();
        assert_eq!(mesh, direct.mesh);
        let topo = Topology::new(&mesh);
        let shares: Vec<Predicted> = (0..2)
            .map(|index| {
                let part = QueryPart::new(index, 2).unwrap();
                ready::poll_once(predict_part(&mesh, &topo, &options, model, part))
                    .unwrap()
                    .unwrap()
            })
            .collect();
        let proxy = direct.report.model.as_ref().unwrap().proxy_triangles;
        let proxied = mesh.triangle_count() >= 25_000;
        assert_eq!(proxy.is_some(), proxied, "{proxy:?}");
        assert!(shares.iter().all(|s| s.proxy_edges.is_some() == proxied));
        // A proxy's edges alone are decoded: its field would not be used.
        assert!(!proxied || shares.iter().all(|s| s.face_field.is_empty()));
        let mut whole = shares[0].clone();
        whole
            .edge_probabilities
            .extend(&shares[1].edge_probabilities);
        whole.face_field.extend(&shares[1].face_field);
        whole.edge_rows = 0..shares[1].edge_rows.end;
        whole.face_rows = 0..shares[1].face_rows.end;
        whole.model.workers = 2;
        let mut short = whole.clone();
        // Without the proxy's edges (or with edges that are not the mesh's), the proxy is
        // made again: the same carried-back lines.
        let mut elsewhere = whole.clone();
        if let Some(edges) = elsewhere.proxy_edges.as_mut() {
            edges[0][1] = mesh.vertex_count() as u32;
        }
        let without = Predicted {
            proxy_edges: None,
            ..whole.clone()
        };
        for other in [elsewhere, without] {
            let again = run_with_prediction(input, &options, other, &mut |_, _| true).unwrap();
            assert_eq!(again.quads, direct.quads);
        }
        let given = run_with_prediction(input, &options, whole, &mut |_, _| true).unwrap();
        assert_eq!(given.quads, direct.quads);
        assert_eq!(given.face_field, direct.face_field);
        assert_eq!(given.report.model.as_ref().unwrap().workers, 2);
        assert_eq!(given.report.model.as_ref().unwrap().proxy_triangles, proxy);
        let model_stage = given.report.stages.iter().find(|s| s.name == "model");
        assert_eq!(model_stage.unwrap().status, StageStatus::Given);
        short.edge_probabilities.pop();
        short.edge_rows.end -= 1;
        let err = run_with_prediction(input, &options, short, &mut |_, _| true).unwrap_err();
        assert!(matches!(err, Error::InvalidOption(_)), "{err}");
    }

    /// The line threshold decides which predicted edges become lines: on the same prediction
    /// a threshold just above 0 selects (almost) every edge, one just below 1 fewer of them.
    #[cfg(feature = "model")]
    #[test]
    fn line_threshold_selects_the_learned_lines() {
        let line_edges = |line_threshold: f32| {
            let options = Options {
                line_threshold,
                target_faces: 500,
                ..Options::default()
            };
            run_sample_learned(&options).report.lines.line_edges
        };
        let (low, high) = (line_edges(1e-6), line_edges(1.0 - 1e-6));
        assert!(low > high, "{low} line edges at 1e-6, {high} at 1 - 1e-6");
    }

    /// A network that marks nothing still gets the cube's crisp edges as lines, unless the
    /// sharp angle is raised past them.
    #[test]
    fn crisp_creases_join_the_learned_lines_up_to_the_sharp_angle() {
        let cube = crate::mesh::shapes::cube(3);
        let topo = Topology::new(&cube);
        let nothing = vec![0.0; topo.edge_count()];
        let lines_at = |sharp_angle_deg: f32| {
            let options = Options {
                sharp_angle_deg,
                ..Options::default()
            };
            structure_lines(&cube, &topo, Some(&nothing), &options)
                .unwrap()
                .edge_count()
        };
        assert_eq!(lines_at(30.0), 12 * 3);
        assert_eq!(lines_at(100.0), 0);
    }

    /// Ten tiny cubes keep 96 quads each for a target of 600 in all: the report says that
    /// the count is off the target, and a count within it says nothing.
    #[test]
    fn a_count_off_the_target_is_a_warning() {
        let mut cube = crate::mesh::shapes::cube(1);
        for p in &mut cube.positions {
            *p *= 0.02;
        }
        let mut mesh = crate::mesh::shapes::sphere(3);
        for k in 0..10 {
            mesh = crate::mesh::shapes::merge(
                &mesh,
                &cube,
                glam::Vec3::new(2.0 + 0.2 * k as f32, 0.0, 0.0),
            );
        }
        let options = Options {
            target_faces: 600,
            ..Options::default()
        };
        let out = run_mesh(mesh, &options, None, &mut |_, _| true).unwrap();
        assert!(
            out.quads.face_count() > 690,
            "{} quads",
            out.quads.face_count()
        );
        let codes: Vec<_> = out.report.warnings.iter().map(|w| w.code).collect();
        assert_eq!(codes, ["face_count_off_target"]);
        assert!(!out.report.quality.corrupted);
        let sample = run_sample(&Options::default()).unwrap();
        assert!(sample
            .report
            .warnings
            .iter()
            .all(|w| w.code != "face_count_off_target"));
    }

    #[test]
    fn options_are_checked_and_cancel_stops() {
        let bad = Options {
            target_faces: 0,
            ..Options::default()
        };
        assert!(matches!(run_sample(&bad), Err(Error::InvalidOption(_))));
        for line_threshold in [0.0, 1.0, f32::NAN] {
            let bad = Options {
                line_threshold,
                ..Options::default()
            };
            assert!(matches!(run_sample(&bad), Err(Error::InvalidOption(_))));
        }
        let side = BTreeMap::new();
        let input = Input {
            bytes: SAMPLE_OBJ,
            name: SAMPLE_NAME,
            side_files: &side,
        };
        let r = run(&input, &Options::default(), &mut |stage, _| {
            stage != "sample"
        });
        assert_eq!(r.unwrap_err(), Error::Cancelled);
        let parsed: Options = serde_json::from_str(r#"{"targetFaces": 800}"#).unwrap();
        assert_eq!(parsed.target_faces, 800);
        assert!(serde_json::from_str::<Options>(r#"{"targetFace": 800}"#).is_err());
        assert!(serde_json::from_str::<Options>(r#"{"adaptive": true}"#).is_ok_and(|o| o.adaptive));
    }

    #[test]
    fn run_with_lines_keeps_an_edited_mask_exactly() {
        let out = run_sample(&Options::default()).unwrap();
        let mut mask = out.lines.edge_mask.clone();
        let e = mask.iter().position(|m| !m).unwrap();
        mask[e] = true;
        let mut seen = Vec::new();
        let edited = run_with_lines(
            out.mesh.clone(),
            out.topology.clone(),
            &mask,
            &Options::default(),
            &mut |stage, _| {
                seen.push(stage.to_string());
                true
            },
        )
        .unwrap();
        assert_eq!(edited.lines.edge_mask, mask);
        assert_eq!(
            edited.report.lines.line_edges,
            out.report.lines.line_edges + 1
        );
        assert_eq!(edited.report.input.format, None);
        assert_eq!(edited.report.stages[0].status, StageStatus::Skipped);
        assert_eq!(seen.first().map(String::as_str), Some("import"));
        assert_eq!(seen.last().map(String::as_str), Some("done"));
        let short = run_with_lines(
            out.mesh,
            out.topology,
            &mask[1..],
            &Options::default(),
            &mut |_, _| true,
        );
        assert!(matches!(short, Err(Error::InvalidOption(_))));
    }
}
