//! Argument parsing and file handling of the `topgen` CLI.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use topgen::io::{export, import, import_polygons, referenced_files, ImportOptions};
use topgen::metrics::{self, QualityReport};
use topgen::pipeline::{self, Input, Options, SAMPLE_NAME, SAMPLE_OBJ};
use topgen::synth::{self, SynthOptions};
use topgen::PolyMesh;

#[cfg(feature = "train")]
mod train;

/// TopGen-rs: quad remeshing guided by structure lines and cross-fields.
#[derive(Parser)]
#[command(name = "topgen", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Remesh a triangle mesh (.glb, .gltf, .obj, .stl) into quads. Without INPUT the
    /// embedded sample mesh is used.
    Remesh(RemeshArgs),
    /// Measure a quad mesh (OBJ) against its input: V, F, I, CD, SJ, Hausdorff and the
    /// corruption checks (TopGen Table 1, conventions of DESIGN.md).
    Eval(EvalArgs),
    /// Train the network on synthetic samples generated from a seed (TopGen Section 5.1;
    /// cargo feature `train`).
    #[cfg(feature = "train")]
    Train(train::TrainArgs),
    /// Score a weight file on held-out synthetic samples: line precision/recall/F1, field
    /// angle error and the quad metrics, learned vs classical path (feature `train`).
    #[cfg(feature = "train")]
    EvalModel(train::EvalModelArgs),
    /// Rewrite a trained weight file in the compact form shipped with the build (8-bit
    /// matrices, f16 vectors; a quarter of the size; feature `train`).
    #[cfg(feature = "train")]
    Pack(train::PackArgs),
    /// Fit the line refiner (the second look at each edge's line probability with its
    /// neighbourhood) on the network's outputs on unseen training samples (feature `train`).
    #[cfg(feature = "train")]
    FitLines(train::FitLinesArgs),
    /// Write synthetic training samples with exact labels (issue 6): per sample NAME.obj
    /// (the mesh), NAME.json (labels), NAME.lines.obj (the labelled edges), and index.json.
    Dataset(DatasetArgs),
}

#[derive(clap::Args)]
struct DatasetArgs {
    /// Number of samples.
    #[arg(long, default_value_t = 100)]
    count: usize,
    /// Seed of the data set; a sample depends only on the seed and its index.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Index of the first sample (to extend a data set or split the work).
    #[arg(long, default_value_t = 0)]
    start: usize,
    /// Output directory (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Largest number of triangles per sample.
    #[arg(long, default_value_t = SynthOptions::default().max_faces)]
    max_faces: usize,
    /// Smallest number of triangles per sample.
    #[arg(long, default_value_t = SynthOptions::default().min_faces)]
    min_faces: usize,
}

#[derive(clap::Args)]
struct EvalArgs {
    /// The input triangle mesh the quad mesh was made from.
    input: PathBuf,
    /// The quad mesh to measure (.obj; quads are kept whole).
    output: PathBuf,
    /// Print the metrics as one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct RemeshArgs {
    /// Input mesh; the embedded sample when omitted.
    input: Option<PathBuf>,
    /// Output quad mesh (.obj with real quads, or .glb).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Target number of quads.
    #[arg(long, default_value_t = Options::default().target_faces)]
    faces: usize,
    /// Target quad edge length in input units (instead of --faces).
    #[arg(long, value_name = "LENGTH")]
    edge_length: Option<f32>,
    /// Refuse inputs with more triangles than this.
    #[arg(long, default_value_t = Options::default().max_triangles)]
    max_triangles: usize,
    /// Dihedral angle (degrees) from which an edge is sharp.
    #[arg(long, default_value_t = Options::default().sharp_angle_deg)]
    sharp_angle: f32,
    /// Edge probability from which the network's prediction, after the line refiner, is a
    /// structure line (learned path only).
    #[arg(long, default_value_t = Options::default().line_threshold)]
    line_threshold: f32,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Adaptive density: smaller quads where the surface is curved.
    #[arg(long)]
    adaptive: bool,
    /// Write the structure lines as OBJ polylines (`l` elements).
    #[arg(long, value_name = "FILE")]
    lines: Option<PathBuf>,
    /// Write the cross-field as OBJ polylines (a small cross on every face).
    #[arg(long, value_name = "FILE")]
    field: Option<PathBuf>,
    /// Print one JSON object with counts, warnings, stages and timings on stdout.
    #[arg(long)]
    json: bool,
    /// Weights of the network (a TopGen weight file): the learned path.
    #[arg(long, value_name = "FILE")]
    weights: Option<PathBuf>,
    /// Backend of the network: cpu, wgpu, or auto (wgpu when an adapter exists).
    #[arg(long, default_value = "auto")]
    backend: String,
    /// Skip the network even when --weights is given: the classical path.
    #[arg(long)]
    classical: bool,
}

/// Runs the CLI; a failure prints one line on stderr and exits with code 1.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Remesh(args) => remesh(&args),
        Command::Eval(args) => eval(&args),
        #[cfg(feature = "train")]
        Command::Train(args) => train::train(&args),
        #[cfg(feature = "train")]
        Command::EvalModel(args) => train::eval_model(&args),
        #[cfg(feature = "train")]
        Command::Pack(args) => train::pack(&args),
        #[cfg(feature = "train")]
        Command::FitLines(args) => train::fit_lines(&args),
        Command::Dataset(args) => dataset(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("topgen: {message}");
            ExitCode::FAILURE
        }
    }
}

fn read(path: &Path) -> Result<Vec<u8>, String> {
    std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), String> {
    std::fs::write(path, bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// A mesh file's bytes, its name, and the side files (a `.gltf`'s buffers) found beside it.
type MeshFile = (Vec<u8>, String, BTreeMap<String, Vec<u8>>);

fn read_mesh_file(path: &Path) -> Result<MeshFile, String> {
    let bytes = read(path)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut side = BTreeMap::new();
    for file in referenced_files(&bytes, &name) {
        if let Ok(data) = std::fs::read(dir.join(&file.path)) {
            side.insert(file.uri, data);
        }
    }
    Ok((bytes, name, side))
}

fn dataset(args: &DatasetArgs) -> Result<(), String> {
    let options = SynthOptions {
        max_faces: args.max_faces,
        min_faces: args.min_faces,
    };
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let started = std::time::Instant::now();
    let mut index = Vec::with_capacity(args.count);
    let mut per_family: BTreeMap<&str, [usize; 3]> = BTreeMap::new();
    for i in args.start..args.start + args.count {
        let t = std::time::Instant::now();
        let s = synth::generate(args.seed, i, &options).map_err(|e| format!("sample {i}: {e}"))?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let faces: Vec<Vec<u32>> = s.mesh.triangles.iter().map(|t| t.to_vec()).collect();
        let mesh = PolyMesh::new(s.mesh.positions.clone(), &faces).map_err(|e| e.to_string())?;
        let path = |ext: &str| args.out.join(format!("{}{ext}", s.name));
        write(&path(".obj"), &export::obj(&mesh))?;
        write(
            &path(".lines.obj"),
            &export::polylines_obj(&s.line_polylines()),
        )?;
        let labels = s.labels_json(i);
        write(&path(".json"), labels.to_string().as_bytes())?;
        let lines = s.line_edges.iter().filter(|l| **l).count();
        println!(
            "{} ({:?}): {} faces, {} line edges, noise {:.4}, grade {} in {ms:.0} ms",
            s.name,
            synth::split_of(i),
            s.mesh.triangle_count(),
            lines,
            s.noise,
            s.grade
        );
        per_family.entry(s.family.name()).or_default()[s.grade as usize - 1] += 1;
        index.push(serde_json::json!({
            "name": s.name,
            "index": i,
            "family": s.family,
            "tessellation": s.tessellation,
            "split": synth::split_of(i),
            "grade": s.grade,
            "noise": s.noise,
            "faces": s.mesh.triangle_count(),
            "line_edges": lines,
        }));
    }
    let summary = serde_json::json!({
        "seed": args.seed,
        "start": args.start,
        "count": args.count,
        "max_faces": args.max_faces,
        "min_faces": args.min_faces,
        "samples": index,
    });
    write(&args.out.join("index.json"), summary.to_string().as_bytes())?;
    let secs = started.elapsed().as_secs_f64();
    println!(
        "{} samples in {secs:.1} s ({:.0} ms each) to {}",
        args.count,
        1e3 * secs / args.count.max(1) as f64,
        args.out.display()
    );
    for (family, g) in &per_family {
        println!(
            "  {family:<14} {:>5} samples, grade 1/2/3: {}/{}/{}",
            g.iter().sum::<usize>(),
            g[0],
            g[1],
            g[2]
        );
    }
    Ok(())
}

fn eval(args: &EvalArgs) -> Result<(), String> {
    let options = ImportOptions::default();
    let (bytes, name, side) = read_mesh_file(&args.input)?;
    let input = import(&bytes, &name, &side, &options).map_err(|e| e.to_string())?;
    let (bytes, name, _) = read_mesh_file(&args.output)?;
    let quads = import_polygons(&bytes, &name, &options).map_err(|e| e.to_string())?;
    let report = metrics::report(&input.mesh, &quads);
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&report).map_err(|e| e.to_string())?
        );
    } else {
        print_quality(&report);
    }
    Ok(())
}

fn print_quality(q: &QualityReport) {
    println!(
        "quads: V {} F {} (quad fraction {:.3}), I {}, CD {:.3}e-5, SJ {:.3} (1-SJ {:.3}; {:.2}% < 0.3, {:.2}% < 0), Hausdorff {:.4}",
        q.vertices,
        q.faces,
        q.quad_fraction,
        q.irregular,
        q.chamfer_e5,
        q.sj_mean,
        q.sj_one_minus_mean,
        100.0 * q.sj_below_0_3,
        100.0 * q.sj_below_0,
        q.hausdorff
    );
    let c = &q.corruption;
    println!(
        "corruption: {} (non-manifold edges {}, non-manifold vertices {}, inconsistent edges {}, degenerate {}, flipped {}, boundary loops {} -> {}, lost components {})",
        if q.corrupted { "YES" } else { "none" },
        c.non_manifold_edges,
        c.non_manifold_vertices,
        c.inconsistent_edges,
        c.degenerate_faces,
        c.flipped_faces,
        c.input_boundary_loops,
        c.output_boundary_loops,
        c.lost_components
    );
}

fn remesh(args: &RemeshArgs) -> Result<(), String> {
    let (bytes, name, side_files) = match &args.input {
        Some(path) => read_mesh_file(path)?,
        None => (
            SAMPLE_OBJ.to_vec(),
            SAMPLE_NAME.to_string(),
            BTreeMap::new(),
        ),
    };
    let options = Options {
        target_faces: args.faces,
        target_edge_length: args.edge_length,
        max_triangles: args.max_triangles,
        sharp_angle_deg: args.sharp_angle,
        line_threshold: args.line_threshold,
        seed: args.seed,
        adaptive: args.adaptive,
        ..Options::default()
    };
    let input = Input {
        bytes: &bytes,
        name: &name,
        side_files: &side_files,
    };
    let model = load_model(args)?;
    let out = pipeline::run_with(&input, &options, model.as_ref(), &mut |_, _| true)
        .map_err(|e| e.to_string())?;
    let mut written = None;
    if let Some(path) = &args.lines {
        write(path, &export::polylines_obj(&out.line_polylines()))?;
    }
    if let Some(path) = &args.field {
        write(path, &export::polylines_obj(&out.field_crosses()))?;
    }
    if let Some(path) = &args.output {
        let quads = &out.quads;
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        let data = match ext.as_deref() {
            Some("obj") => export::obj(quads),
            Some("glb") => export::glb(quads, &out.line_polylines()).map_err(|e| e.to_string())?,
            _ => {
                return Err(format!(
                    "{}: the output must end in .obj or .glb",
                    path.display()
                ))
            }
        };
        write(path, &data)?;
        written = Some(path.display().to_string());
    }
    if args.json {
        let mut value = serde_json::to_value(&out.report).map_err(|e| e.to_string())?;
        value["input"]["name"] = name.clone().into();
        value["output"] = written.into();
        println!("{value}");
    } else {
        print_summary(&name, &out.report);
    }
    Ok(())
}

/// The network of `--weights` (else the build's embedded weights) on the `--backend`
/// device, unless `--classical`.
#[cfg(feature = "model")]
fn load_model(args: &RemeshArgs) -> Result<Option<pipeline::LearnedModel>, String> {
    use topgen::model::{Backend, Model, ModelDevice};
    let backend: Backend = args
        .backend
        .parse()
        .map_err(|e: topgen::Error| e.to_string())?;
    if args.classical {
        return Ok(None);
    }
    let (bytes, name) = match &args.weights {
        Some(path) => (read(path)?, path.display().to_string()),
        None => match topgen::model::weights::EMBEDDED {
            Some(bytes) => (bytes.to_vec(), "the built-in weights".to_string()),
            None => return Ok(None),
        },
    };
    let device = ModelDevice::select(backend).map_err(|e| e.to_string())?;
    let model = Model::from_bytes(&bytes, &device).map_err(|e| format!("{name}: {e}"))?;
    Ok(Some(model))
}

/// Without the `model` feature only the classical path exists.
#[cfg(not(feature = "model"))]
fn load_model(args: &RemeshArgs) -> Result<Option<pipeline::LearnedModel>, String> {
    match (&args.weights, args.classical) {
        (Some(_), false) => Err("this build has no network (cargo feature `model`)".into()),
        _ => Ok(None),
    }
}

fn print_summary(name: &str, report: &pipeline::Report) {
    let i = &report.input;
    println!(
        "{name}: {} vertices, {} triangles, {} edges ({} boundary, {} non-manifold), {} component(s)",
        i.vertices, i.triangles, i.edges, i.boundary_edges, i.non_manifold_edges, i.components
    );
    if let Some(m) = &report.model {
        println!(
            "network: {} backend, inference {:.1} ms",
            m.backend, m.inference_ms
        );
    }
    let l = &report.lines;
    println!(
        "structure lines ({} path): {} sharp edges, {} line edges, {} polylines, {} junctions",
        report.path, l.sharp_edges, l.line_edges, l.polylines, l.junctions
    );
    let f = &report.field;
    println!(
        "cross-field: {} singularities (index sum {})",
        f.singularities, f.index_sum
    );
    print_quality(&report.quality);
    for w in &report.warnings {
        println!("warning: {}", w.message);
    }
    for s in &report.stages {
        match s.status {
            pipeline::StageStatus::Ran => println!("  {:<8} ran in {:.1} ms", s.name, s.ms),
            pipeline::StageStatus::Skipped => {
                println!("  {:<8} skipped (not needed by this path)", s.name)
            }
            pipeline::StageStatus::NotAvailable => {
                println!("  {:<8} not available in this build", s.name)
            }
            pipeline::StageStatus::Given => {
                println!("  {:<8} given (ran elsewhere, {:.1} ms)", s.name, s.ms)
            }
        }
    }
}
