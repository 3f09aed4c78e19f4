//! Times inference of the TopGen network (Sections 4.1-4.2) with `ModelConfig::small()` and
//! seeded random weights on icospheres: the CPU backend (burn-flex), and wgpu when built with
//! the `wgpu` feature and an adapter exists (lavapipe without a GPU).
//!
//! `cargo run --release -p topgen --example bench_model [--features wgpu] [-- LEVELS...]`;
//! level 5 is 20,480 faces, 6 is 81,920. `TOPGEN_CHUNK` sets the decoder chunk.

use std::time::Instant;

use topgen::mesh::shapes;
use topgen::model::{predict, Backend, Model, ModelConfig, ModelDevice, DEFAULT_CHUNK};
use topgen::{query, sample, Topology};

fn main() -> topgen::Result<()> {
    let levels: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let levels = if levels.is_empty() { vec![5] } else { levels };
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
    match ModelDevice::select(Backend::Wgpu) {
        Ok(gpu) => devices.push(gpu),
        Err(e) => println!("wgpu: not measured ({e})"),
    }
    for level in levels {
        let mesh = shapes::sphere(level);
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
        for device in &devices {
            let m = model.to_device(device);
            // The first run compiles kernels (wgpu) and warms caches; time the second.
            predict(&m, &ses, &anchors, &queries, chunk)?;
            let t = Instant::now();
            let p = predict(&m, &ses, &anchors, &queries, chunk)?;
            println!(
                "  {:4}: inference {:8.0} ms ({} logits, {} face fields)",
                device.kind.name(),
                t.elapsed().as_secs_f64() * 1e3,
                p.edge_logits.len(),
                p.face_coeffs.len()
            );
        }
    }
    Ok(())
}
