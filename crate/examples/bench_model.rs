//! Times inference of the TopGen network (Sections 4.1-4.2) with `ModelConfig::small()` and
//! seeded random weights on tori of about 10K and 100K faces: the CPU backend (burn-flex,
//! all cores), and wgpu when built with the `wgpu` feature and an adapter exists (Mesa
//! lavapipe without a GPU).
//!
//! `cargo run --release -p topgen --features wgpu --example bench_model [-- FACES...]`;
//! `TOPGEN_CHUNK` sets the decoder chunk, `TOPGEN_BACKENDS=cpu` skips wgpu,
//! `RAYON_NUM_THREADS` the CPU threads. `-- --write-weights FILE` only writes the seeded
//! small() weight file (for tests/bench-model-node.mjs and the CLI's `--weights`).

use std::time::Instant;

use topgen::mesh::shapes;
use topgen::model::{predict, Model, ModelConfig, ModelDevice, DEFAULT_CHUNK};
use topgen::{query, sample, Topology};

/// The wgpu device (Vulkan natively; lavapipe without a GPU).
#[cfg(not(target_arch = "wasm32"))]
fn wgpu_device() -> topgen::Result<ModelDevice> {
    ModelDevice::select(topgen::model::Backend::Wgpu)
}

/// In wasm the benchmark is tests/bench-model-node.mjs; this example only builds there.
#[cfg(target_arch = "wasm32")]
fn wgpu_device() -> topgen::Result<ModelDevice> {
    Err(topgen::Error::Model(
        "run natively (wasm: tests/bench-model-node.mjs)".into(),
    ))
}

fn main() -> topgen::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let [flag, path] = args.as_slice() {
        if flag == "--write-weights" {
            let model = Model::random(&ModelConfig::small(), 0, &ModelDevice::cpu())?;
            std::fs::write(path, model.to_bytes()?)
                .map_err(|e| topgen::Error::Export(format!("cannot write {path}: {e}")))?;
            println!("wrote {path}");
            return Ok(());
        }
    }
    let faces: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    let faces = if faces.is_empty() {
        vec![10_000, 100_000]
    } else {
        faces
    };
    let chunk = std::env::var("TOPGEN_CHUNK")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(DEFAULT_CHUNK);
    let config = ModelConfig::small();
    let cpu = ModelDevice::cpu();
    let model = Model::random(&config, 0, &cpu)?;
    let bytes = model.to_bytes()?;
    println!(
        "small(): {} parameters, weight file {:.2} MB, chunk {chunk}",
        model.num_params(),
        bytes.len() as f64 / 1e6
    );
    let mut devices = vec![cpu];
    if std::env::var("TOPGEN_BACKENDS").as_deref() != Ok("cpu") {
        match wgpu_device() {
            Ok(gpu) => devices.push(gpu),
            Err(e) => println!("wgpu: not measured ({e})"),
        }
    }
    let mut meshes = Vec::new();
    for &f in &faces {
        // A torus of nu × nv quads split in two: 2·nu·nv faces, nu ≈ 2·nv.
        let nv = ((f as f64 / 4.0).sqrt().round() as usize).max(3);
        let nu = (f / (2 * nv)).max(3);
        let mesh = shapes::torus(1.0, 0.35, nu, nv);
        let topo = Topology::new(&mesh);
        let sc = config.sample_config(&sample::SampleConfig::default());
        let t = Instant::now();
        let ses = sample::ses(&mesh, &topo, &sc)?;
        let anchors = sample::anchors(&ses, &sc);
        let queries = query::build(&mesh, &topo, &config.query_config())?;
        println!(
            "{} faces, {} edges: sample + query {:.0} ms",
            mesh.triangle_count(),
            topo.edge_count(),
            t.elapsed().as_secs_f64() * 1e3
        );
        meshes.push((mesh.triangle_count(), ses, anchors, queries));
    }
    for device in &devices {
        let m = model.to_device(device);
        // The first run compiles kernels (wgpu) and warms caches: on the smallest mesh.
        let (_, ses, anchors, queries) = &meshes[0];
        predict(&m, ses, anchors, queries, chunk)?;
        for (faces, ses, anchors, queries) in &meshes {
            let t = Instant::now();
            let p = predict(&m, ses, anchors, queries, chunk)?;
            println!(
                "{:4}: {faces:7} faces: inference {:8.0} ms ({} logits, {} face fields)",
                device.kind.name(),
                t.elapsed().as_secs_f64() * 1e3,
                p.edge_logits.len(),
                p.face_coeffs.len()
            );
        }
    }
    Ok(())
}
