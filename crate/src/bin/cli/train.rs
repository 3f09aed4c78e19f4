//! `topgen train` and `topgen eval-model` (issue 6): argument handling, the synthetic data
//! (generated on the fly from a seed by `topgen::synth`), the progress line, the CSV log and
//! the table. The training and the scores themselves are `topgen::train`'s.

use std::collections::HashMap;
use std::fs::OpenOptions;
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use topgen::model::{Model, ModelConfig, ModelDevice};
use topgen::pipeline::Options;
use topgen::rng::Rng;
use topgen::synth::{self, Sample, Split, SynthOptions};
use topgen::train::eval::{compare, Comparison, LineScores, SampleKinds};
use topgen::train::line_fit::{fit, FitConfig};
use topgen::train::{Checkpoint, Example, Losses, TrainConfig, Trainer};

#[derive(clap::Args)]
pub struct TrainArgs {
    /// Optimizer steps of the whole run (a resumed run continues up to this many).
    #[arg(long, default_value_t = TrainConfig::default().steps)]
    steps: usize,
    /// Seed of the data set, the initial weights and every draw.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The weight file to write (the checkpoint's optimizer and state go beside it, as
    /// FILE.optim and FILE.state.json).
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Continue from this checkpoint (a weight file written by `topgen train`).
    #[arg(long, value_name = "FILE")]
    resume: Option<PathBuf>,
    /// Start a new run from the weights of this file instead of random ones (fine-tuning:
    /// step 0, a fresh optimizer).
    #[arg(long, value_name = "FILE", conflicts_with = "resume")]
    init: Option<PathBuf>,
    /// Uniform and salient anchors of the trained network, N each (Section 4.1; default:
    /// those of `small()`, or of the `--init` file). Not with `--resume`.
    #[arg(long, value_name = "N", conflicts_with = "resume")]
    anchors: Option<usize>,
    /// Latent width d of the trained network (Section 5.1; default: that of `small()`). A
    /// narrower network decodes each query with fewer multiply-adds. Not with `--resume`
    /// or `--init`.
    #[arg(long, value_name = "D", conflicts_with_all = ["resume", "init"])]
    width: Option<usize>,
    /// Attention heads of the trained network (default: those of `small()`); the width
    /// must be a multiple of them. Not with `--resume` or `--init`.
    #[arg(long, value_name = "N", conflicts_with_all = ["resume", "init"])]
    heads: Option<usize>,
    /// Cross-attention layers from the queries to the latent Z of the trained network (K,
    /// Section 4.2; default: those of `small()`). Not with `--resume` or `--init`.
    #[arg(long, value_name = "K", conflicts_with_all = ["resume", "init"])]
    decoder_layers: Option<usize>,
    /// Append one CSV row per step (loss, rate, validation) to this file.
    #[arg(long, value_name = "FILE")]
    log: Option<PathBuf>,
    /// Validate on the held-out split every K steps (0: never).
    #[arg(long, value_name = "K", default_value_t = 100)]
    val_every: usize,
    /// Held-out samples used for validation.
    #[arg(long, default_value_t = 12)]
    val_count: usize,
    /// Distinct training samples (generated once, then drawn with new rotations and queries).
    #[arg(long, default_value_t = 400)]
    pool: usize,
    /// Write a checkpoint every this many minutes (and at the end).
    #[arg(long, default_value_t = 3.0)]
    checkpoint_minutes: f64,
    /// Print the progress line every this many steps.
    #[arg(long, default_value_t = 10)]
    print_every: usize,
    /// Largest sample size in triangles.
    #[arg(long, default_value_t = 6000)]
    max_faces: usize,
    /// Smallest sample size in triangles.
    #[arg(long, default_value_t = 500)]
    min_faces: usize,
    /// Meshes per step.
    #[arg(long, default_value_t = TrainConfig::default().meshes_per_step)]
    meshes_per_step: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = TrainConfig::default().learning_rate)]
    lr: f64,
    /// Warm-up steps.
    #[arg(long, default_value_t = TrainConfig::default().warmup_steps)]
    warmup: usize,
    /// Edge queries per mesh and step (1:2 positives to negatives).
    #[arg(long, default_value_t = TrainConfig::default().edge_queries)]
    edge_queries: usize,
    /// Face queries per mesh and step.
    #[arg(long, default_value_t = TrainConfig::default().face_queries)]
    face_queries: usize,
    /// Weight of the structure-line BCE.
    #[arg(long, default_value_t = TrainConfig::default().w_struct)]
    w_struct: f32,
    /// Weight of the cross-field loss.
    #[arg(long, default_value_t = TrainConfig::default().w_crossfield)]
    w_crossfield: f32,
    /// No random rotations.
    #[arg(long)]
    no_rotate: bool,
    /// Update only the face branch's own layers; the encoder, the shared decoder layers and
    /// the edge branch keep their weights (fine-tuning the cross-field with `--init`
    /// without moving the structure lines).
    #[arg(long)]
    face_branch_only: bool,
}

#[derive(clap::Args)]
pub struct EvalModelArgs {
    /// The weight file to evaluate.
    #[arg(long, value_name = "FILE")]
    weights: PathBuf,
    /// Held-out samples to evaluate.
    #[arg(long, default_value_t = 20)]
    count: usize,
    /// Seed of the data set (the one the model was trained on).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Target quads of the remesher.
    #[arg(long, default_value_t = 2000)]
    faces: usize,
    /// Largest sample size in triangles.
    #[arg(long, default_value_t = 6000)]
    max_faces: usize,
    /// Smallest sample size in triangles.
    #[arg(long, default_value_t = 500)]
    min_faces: usize,
    /// Edge probability from which the network's prediction, after the line refiner, is a
    /// structure line (the remesher's `--line-threshold`).
    #[arg(long, default_value_t = Options::default().line_threshold)]
    line_threshold: f32,
    /// Print one JSON object (per-sample scores and the summary) instead of the table.
    #[arg(long)]
    json: bool,
    /// Evaluate only held-out samples of these kinds (a sample of any of them counts): a
    /// family (`bevelled_box`, ...), a tessellation (`marching_cubes`, ...) or `noisy`
    /// (normal noise added). Issue 6's acceptance set
    /// ([`topgen::train::eval::ACCEPTANCE_KINDS`]) is
    /// `bevelled_box,chamfered_box,filleted_box,noisy,marching_cubes`. Default: all.
    #[arg(long, value_delimiter = ',', value_name = "KIND")]
    kinds: Vec<String>,
    /// W_prior to evaluate the weights with (the logit bias of the sharp edges Γ, Section
    /// 4.2; default: the file's).
    #[arg(long)]
    w_prior: Option<f32>,
}

/// How many held-out indices per asked sample `eval-model` looks through for samples of
/// the asked kinds before it settles for fewer (its table says how many it scored).
const KIND_SEARCH_FACTOR: usize = 40;

/// The first `count` sample indices of `split`.
fn split_indices(split: Split, count: usize) -> Vec<usize> {
    (0..)
        .filter(|&i| synth::split_of(i) == split)
        .take(count)
        .collect()
}

fn synth_options(min_faces: usize, max_faces: usize) -> SynthOptions {
    SynthOptions {
        max_faces,
        min_faces,
    }
}

/// The training example of sample `index` of the data set of `seed`.
fn example(
    seed: u64,
    index: usize,
    options: &SynthOptions,
    model: &ModelConfig,
    tau: f32,
) -> Result<Example, String> {
    let s: Sample = synth::generate(seed, index, options).map_err(|e| e.to_string())?;
    Example::new(
        &s.name,
        &s.mesh,
        s.line_edges,
        &s.face_dirs,
        model,
        tau,
        seed ^ index as u64,
    )
    .map_err(|e| e.to_string())
}

pub fn train(args: &TrainArgs) -> Result<(), String> {
    let config = TrainConfig {
        steps: args.steps,
        warmup_steps: args.warmup,
        learning_rate: args.lr,
        meshes_per_step: args.meshes_per_step,
        edge_queries: args.edge_queries,
        face_queries: args.face_queries,
        w_struct: args.w_struct,
        w_crossfield: args.w_crossfield,
        rotate: !args.no_rotate,
        face_branch_only: args.face_branch_only,
        seed: args.seed,
        ..TrainConfig::default()
    };
    let mut trainer = match (&args.resume, &args.init) {
        (Some(path), _) => {
            let ckpt = Checkpoint::load(path).map_err(|e| e.to_string())?;
            Trainer::resume(&ckpt, &config).map_err(|e| format!("{}: {e}", path.display()))?
        }
        (None, Some(path)) => {
            let bytes =
                std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            Trainer::from_weights(&bytes, args.anchors, &config)
                .map_err(|e| format!("{}: {e}", path.display()))?
        }
        (None, None) => {
            let small = ModelConfig::small();
            let shaped = ModelConfig {
                width: args.width.unwrap_or(small.width),
                heads: args.heads.unwrap_or(small.heads),
                decoder_layers: args.decoder_layers.unwrap_or(small.decoder_layers),
                ..small
            };
            let model = shaped
                .with_anchors(args.anchors.unwrap_or(shaped.uniform_anchors))
                .map_err(|e| e.to_string())?;
            Trainer::new(&model, &config).map_err(|e| e.to_string())?
        }
    };
    let model = trainer.model_config().clone();
    let synth = synth_options(args.min_faces, args.max_faces);
    eprintln!(
        "training {} parameters ({:.2} MB of f32) from step {} to {}, seed {}",
        trainer.num_params(),
        trainer.num_params() as f64 * 4.0 / 1e6,
        trainer.step_index(),
        args.steps,
        args.seed
    );
    let t0 = Instant::now();
    let val: Vec<Example> = split_indices(Split::Val, args.val_count)
        .into_iter()
        .filter_map(|i| example(args.seed, i, &synth, &model, config.tau).ok())
        .collect();
    eprintln!(
        "{} validation samples ready in {:.1} s; their field loss for a prediction of nothing (all coefficients 0): {:.4}",
        val.len(),
        t0.elapsed().as_secs_f64(),
        trainer.field_loss_of_nothing(&val).map_err(|e| e.to_string())?
    );
    let mut pool = split_indices(Split::Train, args.pool.max(1));
    let mut cache: HashMap<usize, Example> = HashMap::new();
    let mut log = match &args.log {
        Some(path) => {
            let new = !path.exists();
            let mut f = OpenOptions::new()
                .create(true)
                .append(true)
                .open(path)
                .map_err(|e| format!("cannot open {}: {e}", path.display()))?;
            if new {
                writeln!(f, "step,lr,loss,edge_bce,field_mse,step_s,data_s,elapsed_s,val_loss,val_edge_bce,val_field_mse")
                    .map_err(|e| e.to_string())?;
            }
            Some(f)
        }
        None => None,
    };
    let start = Instant::now();
    let mut last_checkpoint = Instant::now();
    let mut recent: Vec<Losses> = Vec::new();
    let mut recent_seconds = 0.0;
    let first_step = trainer.step_index();
    while trainer.step_index() < args.steps {
        let t_data = Instant::now();
        let mut rng = Rng::new(trainer.step_seed());
        let mut chosen = Vec::with_capacity(config.meshes_per_step);
        while chosen.len() < config.meshes_per_step {
            if pool.is_empty() {
                return Err("no training sample could be generated".into());
            }
            let slot = rng.below(pool.len());
            let index = pool[slot];
            if let std::collections::hash_map::Entry::Vacant(e) = cache.entry(index) {
                match example(args.seed, index, &synth, &model, config.tau) {
                    Ok(ex) => {
                        e.insert(ex);
                    }
                    Err(err) => {
                        eprintln!("skipping training sample {index}: {err}");
                        pool.swap_remove(slot);
                        continue;
                    }
                }
            }
            chosen.push(index);
        }
        let data_s = t_data.elapsed().as_secs_f64();
        let examples: Vec<&Example> = chosen.iter().map(|i| &cache[i]).collect();
        let t_step = Instant::now();
        let report = trainer.step(&examples).map_err(|e| e.to_string())?;
        let step_s = t_step.elapsed().as_secs_f64();
        let done = trainer.step_index();
        let validation = (args.val_every > 0
            && (done % args.val_every == 0 || done == args.steps)
            && !val.is_empty())
        .then(|| trainer.validate(&val))
        .transpose()
        .map_err(|e| e.to_string())?;
        recent.push(report.losses);
        recent_seconds += step_s + data_s;
        if let Some(f) = &mut log {
            let v = validation.map_or(",,".to_string(), |v| {
                format!("{},{},{}", v.total, v.edge, v.field)
            });
            let l = report.losses;
            writeln!(
                f,
                "{},{:.6e},{},{},{},{:.3},{:.3},{:.1},{v}",
                report.step,
                report.learning_rate,
                l.total,
                l.edge,
                l.field,
                step_s,
                data_s,
                start.elapsed().as_secs_f64()
            )
            .map_err(|e| e.to_string())?;
        }
        if done % args.print_every.max(1) == 0 || done == args.steps || validation.is_some() {
            let m = Losses::mean(&recent);
            let rate = recent_seconds / recent.len() as f64;
            let eta = rate * (args.steps - done) as f64 / 60.0;
            let mut line = format!(
                "step {done}/{} | loss {:.4} (bce {:.4}, field {:.4}) | lr {:.2e} | {:.2} s/step | eta {:.0} min",
                args.steps, m.total, m.edge, m.field, report.learning_rate, rate, eta
            );
            if let Some(v) = validation {
                line += &format!(
                    " | val loss {:.4} (bce {:.4}, field {:.4})",
                    v.total, v.edge, v.field
                );
            }
            eprintln!("{line}");
            recent.clear();
            recent_seconds = 0.0;
        }
        if last_checkpoint.elapsed().as_secs_f64() >= args.checkpoint_minutes * 60.0 {
            save(&trainer, &args.out)?;
            last_checkpoint = Instant::now();
        }
    }
    save(&trainer, &args.out)?;
    eprintln!(
        "{} steps in {:.1} min; weights in {}",
        trainer.step_index() - first_step,
        start.elapsed().as_secs_f64() / 60.0,
        args.out.display()
    );
    Ok(())
}

fn save(trainer: &Trainer, path: &std::path::Path) -> Result<(), String> {
    trainer
        .checkpoint()
        .and_then(|c| c.save(path))
        .map_err(|e| e.to_string())?;
    eprintln!(
        "checkpoint at step {} -> {}",
        trainer.step_index(),
        path.display()
    );
    Ok(())
}

/// Sums of one path's scores over the evaluated samples.
#[derive(Default, serde::Serialize)]
struct Summary {
    lines: LineScores,
    precision: f64,
    recall: f64,
    f1: f64,
    field_error_deg: f64,
    irregular: f64,
    chamfer_e5: f64,
    sj_mean: f64,
    corrupted: usize,
}

fn summary(scores: &[&topgen::train::eval::PathScores]) -> Summary {
    let n = scores.len().max(1) as f64;
    let lines = scores
        .iter()
        .fold(LineScores::default(), |a, s| a + s.lines);
    Summary {
        lines,
        precision: lines.precision(),
        recall: lines.recall(),
        f1: lines.f1(),
        field_error_deg: scores.iter().map(|s| s.field_error_deg).sum::<f64>() / n,
        irregular: scores
            .iter()
            .map(|s| s.quality.irregular as f64)
            .sum::<f64>()
            / n,
        chamfer_e5: scores.iter().map(|s| s.quality.chamfer_e5).sum::<f64>() / n,
        sj_mean: scores.iter().map(|s| s.quality.sj_mean).sum::<f64>() / n,
        corrupted: scores.iter().filter(|s| s.quality.corrupted).count(),
    }
}

pub fn eval_model(args: &EvalModelArgs) -> Result<(), String> {
    let bytes = std::fs::read(&args.weights)
        .map_err(|e| format!("cannot read {}: {e}", args.weights.display()))?;
    let model = Model::from_bytes(&bytes, &ModelDevice::cpu())
        .map_err(|e| format!("{}: {e}", args.weights.display()))?;
    let model = match args.w_prior {
        Some(w) => model.with_w_prior(w).map_err(|e| e.to_string())?,
        None => model,
    };
    let kinds = SampleKinds::parse(&args.kinds).map_err(|e| e.to_string())?;
    let options = Options {
        target_faces: args.faces,
        seed: args.seed,
        line_threshold: args.line_threshold,
        ..Options::default()
    };
    options.validate().map_err(|e| e.to_string())?;
    let synth = synth_options(args.min_faces, args.max_faces);
    let mut rows: Vec<(Sample, Comparison)> = Vec::new();
    for index in split_indices(Split::Val, args.count * KIND_SEARCH_FACTOR) {
        if rows.len() == args.count {
            break;
        }
        let sample = synth::generate(args.seed, index, &synth).map_err(|e| e.to_string())?;
        if !kinds.admits(&sample) {
            continue;
        }
        let c = compare(
            &sample.mesh,
            &sample.line_edges,
            &sample.face_dirs,
            &model,
            &options,
        )
        .map_err(|e| format!("{}: {e}", sample.name))?;
        if !args.json {
            eprintln!(
                "{:<44} F1 learned {:.3} classical {:.3} | angle {:.1}° vs {:.1}° | I {} vs {} | CD {:.2} vs {:.2}",
                sample.name,
                c.learned.lines.f1(),
                c.classical.lines.f1(),
                c.learned.field_error_deg,
                c.classical.field_error_deg,
                c.learned.quality.irregular,
                c.classical.quality.irregular,
                c.learned.quality.chamfer_e5,
                c.classical.quality.chamfer_e5
            );
        }
        rows.push((sample, c));
    }
    let learned = summary(&rows.iter().map(|(_, c)| &c.learned).collect::<Vec<_>>());
    let classical = summary(&rows.iter().map(|(_, c)| &c.classical).collect::<Vec<_>>());
    let n = rows.len().max(1) as f64;
    let raw = rows
        .iter()
        .map(|(_, c)| c.learned_raw_field_error_deg)
        .sum::<f64>()
        / n;
    let fewer_irregular = rows
        .iter()
        .filter(|(_, c)| c.learned.quality.irregular < c.classical.quality.irregular)
        .count();
    let lower_cd = rows
        .iter()
        .filter(|(_, c)| c.learned.quality.chamfer_e5 < c.classical.quality.chamfer_e5)
        .count();
    let better_either = rows
        .iter()
        .filter(|(_, c)| {
            c.learned.quality.irregular < c.classical.quality.irregular
                || c.learned.quality.chamfer_e5 < c.classical.quality.chamfer_e5
        })
        .count();
    if args.json {
        let samples: Vec<_> = rows
            .iter()
            .map(|(s, c)| {
                serde_json::json!({
                    "name": s.name, "family": s.family, "tessellation": s.tessellation,
                    "noise": s.noise, "grade": s.grade, "comparison": c,
                })
            })
            .collect();
        let out = serde_json::json!({
            "weights": args.weights.display().to_string(),
            "samples": samples,
            "learned": learned, "classical": classical,
            "learned_raw_field_error_deg": raw,
            "learned_fewer_irregular": fewer_irregular,
            "learned_lower_cd": lower_cd,
            "learned_fewer_irregular_or_lower_cd": better_either,
        });
        println!("{out}");
        return Ok(());
    }
    println!(
        "{} held-out samples (seed {}), target {} quads",
        rows.len(),
        args.seed,
        args.faces
    );
    println!("path       precision  recall     F1  angle(deg)   mean I  mean CD(e-5)  mean SJ  corrupted");
    for (name, s) in [("learned", &learned), ("classical", &classical)] {
        println!(
            "{name:<10} {:>9.3} {:>7.3} {:>6.3} {:>11.2} {:>8.1} {:>13.3} {:>8.3} {:>10}",
            s.precision,
            s.recall,
            s.f1,
            s.field_error_deg,
            s.irregular,
            s.chamfer_e5,
            s.sj_mean,
            s.corrupted
        );
    }
    println!("learned raw network field (before the solve): angle error {raw:.2} deg");
    println!(
        "learned vs classical per sample: fewer irregular vertices on {fewer_irregular}/{}, lower CD on {lower_cd}/{}, either on {better_either}/{}",
        rows.len(),
        rows.len(),
        rows.len()
    );
    Ok(())
}

#[derive(clap::Args)]
pub struct PackArgs {
    /// The weight file to rewrite (as written by `topgen train`).
    #[arg(long, value_name = "FILE")]
    weights: PathBuf,
    /// Where to write the compact weight file.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Seed of the data set whose first held-out sample measures the change.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// W_prior of the written file (the logit bias of the sharp edges Γ, Section 4.2;
    /// default: the trained value, the paper's 0.2). Larger values let the network's
    /// confident "no" remove a sharp edge, but no longer its doubt.
    #[arg(long)]
    w_prior: Option<f32>,
    /// Uniform and salient anchors of the written file, N each (Section 4.1; default:
    /// the trained counts). The weights do not depend on them; Z has one token per
    /// anchor, so fewer make decoding faster.
    #[arg(long, value_name = "N")]
    anchors: Option<usize>,
}

/// The network's outputs on `mesh` (`pipeline::predict`), which the CPU backend gives at
/// once.
fn predict_now(
    mesh: &topgen::TriMesh,
    topo: &topgen::Topology,
    options: &Options,
    model: &Model,
) -> Result<topgen::pipeline::Predicted, String> {
    topgen::ready::poll_once(topgen::pipeline::predict(mesh, topo, options, model))
        .ok_or("the CPU backend answered asynchronously")?
        .map_err(|e| e.to_string())
}

/// `topgen pack`: the compact weight file of a trained one, and the largest change the
/// 8-bit form makes to the edge probabilities and face coefficients on a held-out sample.
pub fn pack(args: &PackArgs) -> Result<(), String> {
    use topgen::mesh::Topology;
    let bytes = std::fs::read(&args.weights)
        .map_err(|e| format!("cannot read {}: {e}", args.weights.display()))?;
    let cpu = ModelDevice::cpu();
    let exact =
        Model::from_bytes(&bytes, &cpu).map_err(|e| format!("{}: {e}", args.weights.display()))?;
    let exact = match args.w_prior {
        Some(w) => exact.with_w_prior(w).map_err(|e| e.to_string())?,
        None => exact,
    };
    let exact = match args.anchors {
        Some(n) => exact.with_anchors(n).map_err(|e| e.to_string())?,
        None => exact,
    };
    let compact = exact.to_compact_bytes().map_err(|e| e.to_string())?;
    let packed = Model::from_bytes(&compact, &cpu).map_err(|e| e.to_string())?;
    let index = split_indices(Split::Val, 1)[0];
    let sample =
        synth::generate(args.seed, index, &SynthOptions::default()).map_err(|e| e.to_string())?;
    let topo = Topology::new(&sample.mesh);
    let options = Options::default();
    let predict = |m: &Model| predict_now(&sample.mesh, &topo, &options, m);
    let (a, b) = (predict(&exact)?, predict(&packed)?);
    let max_diff = |x: &[f32], y: &[f32]| {
        x.iter()
            .zip(y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0f32, f32::max)
    };
    let dp = max_diff(&a.edge_probabilities, &b.edge_probabilities);
    let df = max_diff(a.face_field.as_flattened(), b.face_field.as_flattened());
    let flips = a
        .edge_probabilities
        .iter()
        .zip(&b.edge_probabilities)
        .filter(|(p, q)| (**p > 0.5) != (**q > 0.5))
        .count();
    std::fs::write(&args.out, &compact)
        .map_err(|e| format!("cannot write {}: {e}", args.out.display()))?;
    println!(
        "{} -> {}: {} -> {} bytes; 8-bit vs f32 on {} ({} edges): max change {dp:.2e} in edge probability ({flips} edges cross 0.5), {df:.2e} in face coefficients",
        args.weights.display(),
        args.out.display(),
        bytes.len(),
        compact.len(),
        sample.name,
        a.edge_probabilities.len()
    );
    Ok(())
}

#[derive(clap::Args)]
pub struct FitLinesArgs {
    /// The network whose probabilities the refiner reads (default: the built-in weights).
    #[arg(long, value_name = "FILE")]
    weights: Option<PathBuf>,
    /// Training-split samples to fit on (every family and tessellation).
    #[arg(long, default_value_t = 400)]
    count: usize,
    /// First sample index: the samples the network was trained on (its pool: the first
    /// training indices) are skipped, so the refiner sees its outputs on unseen meshes.
    #[arg(long, default_value_t = 1000)]
    first_index: usize,
    /// Seed of the data set and of the fit.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Largest sample size in triangles.
    #[arg(long, default_value_t = 6000)]
    max_faces: usize,
    /// Smallest sample size in triangles.
    #[arg(long, default_value_t = 500)]
    min_faces: usize,
    /// Hidden units of the refiner's perceptron.
    #[arg(long, default_value_t = FitConfig::default().hidden)]
    hidden: usize,
    /// Passes of the fit over the edges.
    #[arg(long, default_value_t = FitConfig::default().epochs)]
    epochs: usize,
    /// Where to write the refiner (`crate/assets/lines.topgenl` is the built-in one).
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
}

/// `topgen fit-lines`: the line refiner (`topgen::lines::LineRefiner`) fit on the network's
/// probabilities on training-split samples it was not trained on.
pub fn fit_lines(args: &FitLinesArgs) -> Result<(), String> {
    use topgen::lines::{edge_features, LineRefiner};
    use topgen::mesh::Topology;
    let given = match &args.weights {
        Some(path) => {
            Some(std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?)
        }
        None => None,
    };
    let bytes = topgen::model::weights::or_embedded(given.as_deref())
        .ok_or("this build has no built-in weights; give --weights")?;
    let model = Model::from_bytes(bytes, &ModelDevice::cpu()).map_err(|e| e.to_string())?;
    let synth = synth_options(args.min_faces, args.max_faces);
    let options = Options {
        seed: args.seed,
        ..Options::default()
    };
    let started = Instant::now();
    let (mut features, mut labels, mut raw) = (Vec::new(), Vec::new(), Vec::new());
    let indices = (args.first_index..).filter(|&i| synth::split_of(i) == Split::Train);
    for (n, index) in indices.take(args.count).enumerate() {
        let sample = synth::generate(args.seed, index, &synth).map_err(|e| e.to_string())?;
        let topo = Topology::new(&sample.mesh);
        let predicted = predict_now(&sample.mesh, &topo, &options, &model)
            .map_err(|e| format!("{}: {e}", sample.name))?;
        features.extend(edge_features(
            &sample.mesh,
            &topo,
            &predicted.edge_probabilities,
        ));
        raw.extend(predicted.edge_probabilities.iter().map(|&p| p >= 0.5));
        labels.extend_from_slice(&sample.line_edges);
        if (n + 1) % 50 == 0 {
            eprintln!("samples {}/{} ({} edges)", n + 1, args.count, labels.len());
        }
    }
    let config = FitConfig {
        seed: args.seed,
        hidden: args.hidden,
        epochs: args.epochs,
        ..FitConfig::default()
    };
    let (refiner, report) = fit(&features, &labels, &config).map_err(|e| e.to_string())?;
    let raw_f1 = LineScores::of(&raw, &labels)
        .map_err(|e| e.to_string())?
        .f1();
    let bytes = refiner.to_bytes();
    LineRefiner::from_bytes(&bytes).map_err(|e| e.to_string())?;
    std::fs::write(&args.out, &bytes)
        .map_err(|e| format!("cannot write {}: {e}", args.out.display()))?;
    println!(
        "{} edges of {} samples: F1 {:.4} refined (cut {:.3}, cross-entropy {:.4}) vs {raw_f1:.4} for the network at 0.5; {} in {:.0} s",
        labels.len(),
        args.count,
        report.f1,
        report.threshold,
        report.loss,
        args.out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
