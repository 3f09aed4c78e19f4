//! The stages in order (DESIGN.md, "The path of one mesh"), with options, progress
//! callbacks, cancellation and timings. This is the only place that knows the order; each
//! stage is a function from plain data to plain data. A stage that is not built yet is
//! reported as `not_available`, never replaced by a fake result.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::clock::now_ms;
use crate::error::{Error, Result};
use crate::field::{self, CrossField, FieldOptions, Singularity};
use crate::io::{self, export::Polyline, Format, ImportOptions};
use crate::lines::{self, StructureLines};
use crate::mesh::{CleanOptions, PolyMesh, Topology, TriMesh, Warning};
use crate::sample::salient_edges;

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
    /// Inputs with more triangles are refused.
    pub max_triangles: usize,
    /// Vertices closer than this fraction of the bounding-box diagonal are welded.
    pub weld_tolerance: f32,
    /// Dihedral angle in degrees from which an edge counts as sharp (TopGen τ, Section 4.1).
    pub sharp_angle_deg: f32,
    /// Seed of every random choice, for reproducible output.
    pub seed: u64,
}

impl Default for Options {
    fn default() -> Self {
        let clean = CleanOptions::default();
        Options {
            target_faces: 5000,
            max_triangles: clean.max_triangles,
            weld_tolerance: clean.weld_tolerance,
            sharp_angle_deg: 30.0,
            seed: 0,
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
    fn new(singularities: &[Singularity]) -> FieldReport {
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
    /// Faces of the quad mesh, when the remesher produced one.
    pub output_faces: Option<usize>,
}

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
    /// The quad mesh; `None` while the remesher is not available.
    pub quads: Option<PolyMesh>,
    /// What happened.
    pub report: Report,
}

impl Output {
    /// The structure lines as polylines of positions, for export and display.
    pub fn line_polylines(&self) -> Vec<Polyline> {
        self.lines
            .polylines
            .iter()
            .map(|l| l.iter().map(|&v| self.mesh.positions[v as usize]).collect())
            .collect()
    }

    /// The cross-field as two short segments per face through its barycenter (a cross of
    /// half-size `0.35 * sqrt(area)`), for export and display.
    pub fn field_crosses(&self) -> Vec<Polyline> {
        let mut out = Vec::with_capacity(self.mesh.triangle_count() * 2);
        for (f, d) in self.field.directions().into_iter().enumerate() {
            let c = self.mesh.face_center(f);
            let n = self.mesh.face_normal(f);
            let size = 0.35 * (self.mesh.face_area(f) as f32).sqrt();
            for axis in [d, n.cross(d)] {
                out.push(vec![c - axis * size, c + axis * size]);
            }
        }
        out
    }
}

/// Times the stages, reports progress and stops when the caller cancels.
struct Stages<'p> {
    reports: Vec<StageReport>,
    progress: &'p mut dyn FnMut(&str, f32) -> bool,
}

impl Stages<'_> {
    /// Number of stages a run reports, for the progress fraction.
    const COUNT: f32 = 8.0;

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
        self.reports.push(StageReport {
            name,
            status: StageStatus::Ran,
            ms: now_ms() - t0,
        });
        Ok(out)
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

/// Runs the pipeline. `progress(stage, fraction)` is called as each stage starts and with
/// `"done"` at the end; when it returns `false` the run stops with [`Error::Cancelled`].
pub fn run(
    input: &Input,
    options: &Options,
    progress: &mut dyn FnMut(&str, f32) -> bool,
) -> Result<Output> {
    options.validate()?;
    let mut stages = Stages {
        reports: Vec::new(),
        progress,
    };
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
    for name in ["sample", "query"] {
        stages.not_run(name, StageStatus::Skipped)?;
    }
    stages.not_run("model", StageStatus::NotAvailable)?;
    let tau = options.sharp_angle_deg.to_radians();
    let lines = stages.run("lines", || lines::classical(&imported.mesh, &topology, tau))?;
    let source = Source {
        format: Some(imported.format),
        source_triangles: imported.source_triangles,
        warnings: imported.warnings,
    };
    finish(stages, imported.mesh, topology, lines, source, options)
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
    options.validate()?;
    let mut stages = Stages {
        reports: Vec::new(),
        progress,
    };
    for name in ["import", "sample", "query", "model"] {
        stages.not_run(name, StageStatus::Skipped)?;
    }
    let exact = lines::LinesConfig {
        threshold: 0.5,
        min_spur_length: 0.0,
        min_isolated_length: 0.0,
        bridge_gaps: false,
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
    finish(stages, mesh, topology, lines, source, options)
}

/// What the import stage said about the input, for the report.
struct Source {
    format: Option<Format>,
    source_triangles: usize,
    warnings: Vec<Warning>,
}

/// The stages from the cross-field on, shared by [`run`] and [`run_with_lines`].
fn finish(
    mut stages: Stages,
    mesh: TriMesh,
    topology: Topology,
    lines: StructureLines,
    source: Source,
    options: &Options,
) -> Result<Output> {
    let tau = options.sharp_angle_deg.to_radians();
    let sharp_edges = salient_edges(&mesh, &topology, tau)
        .iter()
        .filter(|&&s| s)
        .count();
    let field = stages.run("field", || {
        field::solve_field(&mesh, &topology, &lines.edge_mask, &FieldOptions::default())
    })?;
    let singularities = field::singularities(&mesh, &topology, &field);
    for name in ["remesh", "metrics"] {
        stages.not_run(name, StageStatus::NotAvailable)?;
    }
    (stages.progress)("done", 1.0);
    let (boundary_edges, non_manifold_edges) = topology.edge_kind_counts();
    let report = Report {
        path: "classical",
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
        warnings: source.warnings,
        lines: LinesReport {
            sharp_edges,
            line_edges: lines.edge_count(),
            polylines: lines.polyline_count(),
            junctions: lines.junction_count(),
        },
        field: FieldReport::new(&singularities),
        stages: stages.reports,
        output_faces: None,
    };
    Ok(Output {
        mesh,
        topology,
        lines,
        field,
        quads: None,
        report,
    })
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
                ("remesh", NotAvailable),
                ("metrics", NotAvailable)
            ]
        );
        assert_eq!(out.report.path, "classical");
        assert!(out.quads.is_none());
        // The bracket's creases: the L profile's 6 sides on each cap + 6 vertical edges.
        assert_eq!(out.report.lines.polylines, 18);
        assert_eq!(out.line_polylines().len(), 18);
        assert_eq!(out.report.field.index_sum, 2.0);
        assert_eq!(out.field_crosses().len(), 2 * 612);
    }

    #[test]
    fn options_are_checked_and_cancel_stops() {
        let bad = Options {
            target_faces: 0,
            ..Options::default()
        };
        assert!(matches!(run_sample(&bad), Err(Error::InvalidOption(_))));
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
