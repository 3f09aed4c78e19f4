//! Argument parsing and file handling of the `topgen` CLI.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use topgen::io::{export, referenced_files};
use topgen::pipeline::{self, Input, Options, SAMPLE_NAME, SAMPLE_OBJ};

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
    /// Refuse inputs with more triangles than this.
    #[arg(long, default_value_t = Options::default().max_triangles)]
    max_triangles: usize,
    /// Dihedral angle (degrees) from which an edge is sharp.
    #[arg(long, default_value_t = Options::default().sharp_angle_deg)]
    sharp_angle: f32,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write the structure lines as OBJ polylines (`l` elements).
    #[arg(long, value_name = "FILE")]
    lines: Option<PathBuf>,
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

fn remesh(args: &RemeshArgs) -> Result<(), String> {
    let (bytes, name, side_files) = match &args.input {
        Some(path) => {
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
            (bytes, name, side)
        }
        None => (
            SAMPLE_OBJ.to_vec(),
            SAMPLE_NAME.to_string(),
            BTreeMap::new(),
        ),
    };
    let options = Options {
        target_faces: args.faces,
        max_triangles: args.max_triangles,
        sharp_angle_deg: args.sharp_angle,
        seed: args.seed,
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
    if let Some(path) = &args.output {
        let quads = out.quads.as_ref().ok_or_else(|| {
            "the remesh stage is not available in this build yet: no output written".to_string()
        })?;
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        let data = match ext.as_deref() {
            Some("obj") => export::obj(quads),
            Some("glb") => export::glb(quads, &[]).map_err(|e| e.to_string())?,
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

/// The network of `--weights` on the `--backend` device, unless `--classical`.
#[cfg(feature = "model")]
fn load_model(args: &RemeshArgs) -> Result<Option<pipeline::LearnedModel>, String> {
    use topgen::model::{Backend, Model, ModelDevice};
    let backend: Backend = args
        .backend
        .parse()
        .map_err(|e: topgen::Error| e.to_string())?;
    match &args.weights {
        Some(path) if !args.classical => {
            let bytes = read(path)?;
            let device = ModelDevice::select(backend).map_err(|e| e.to_string())?;
            let model = Model::from_bytes(&bytes, &device)
                .map_err(|e| format!("{}: {e}", path.display()))?;
            Ok(Some(model))
        }
        _ => Ok(None),
    }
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
        }
    }
}
