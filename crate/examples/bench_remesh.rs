//! Benchmark of the quad remesher (issue 4): ~100K-triangle inputs to ~10K quads, with the
//! time and the quality metrics. Run with
//! `cargo run --release -p topgen --example bench_remesh` (`--one`: the torus only;
//! `--adaptive`: with adaptive density; `--guided`: with the solved cross-field as guidance,
//! as the pipeline runs it, solved before the clock starts).

use std::time::Instant;

use topgen::field::{solve_field, FieldOptions};
use topgen::mesh::{shapes, Topology, TriMesh};
use topgen::metrics::report;
use topgen::remesh::{quadrangulate_detailed, RemeshOptions};

/// CPU seconds of this process (all threads) where `/proc` has them (Linux), to compare
/// runs on a loaded machine.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn bench(name: &str, mesh: &TriMesh, target: usize, subdivisions: Option<u32>) {
    let start = Instant::now();
    let cpu = cpu_seconds();
    let topo = Topology::new(mesh);
    let lines: Vec<bool> = topo
        .dihedral_angles(mesh)
        .iter()
        .map(|a| *a >= 30f32.to_radians())
        .collect();
    // The field solve is not the remesher's time: its wall and CPU seconds are left out.
    let field_start = Instant::now();
    let field_cpu = cpu_seconds();
    let directions = if std::env::args().any(|a| a == "--guided") {
        match solve_field(mesh, &topo, &lines, &FieldOptions::default()) {
            Ok(f) => Some(f.directions()),
            Err(e) => {
                println!("{name}: field error: {e}");
                return;
            }
        }
    } else {
        None
    };
    let field_seconds = field_start.elapsed().as_secs_f64();
    let field_cpu = match (field_cpu, cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    };
    let options = RemeshOptions {
        target_faces: target,
        subdivisions,
        adaptive: std::env::args().any(|a| a == "--adaptive"),
        ..RemeshOptions::default()
    };
    let result = match quadrangulate_detailed(mesh, &topo, &lines, directions.as_deref(), &options)
    {
        Ok(r) => r,
        Err(e) => {
            println!("{name}: error: {e}");
            return;
        }
    };
    let seconds = start.elapsed().as_secs_f64() - field_seconds;
    let cpu = match (cpu, cpu_seconds()) {
        (Some(a), Some(b)) => format!(" (cpu {:.2} s)", b - a - field_cpu),
        _ => String::new(),
    };
    let q = report(mesh, &result.mesh);
    println!(
        "{name:12} splits {:>4} tris {:7} -> V {:6} F {:6} (target {target}) I {:4} CD {:.3} SJ {:.3} (1-SJ {:.3}, <0.3 {:.4}) Hausdorff {:.4} corrupted {} fallback pieces {}/{} time {seconds:.3} s{cpu}",
        subdivisions.map_or("auto".to_string(), |k| k.to_string()),
        mesh.triangle_count(),
        q.vertices,
        q.faces,
        q.irregular,
        q.chamfer_e5,
        q.sj_mean,
        q.sj_one_minus_mean,
        q.sj_below_0_3,
        q.hausdorff,
        q.corrupted,
        result.fallback_pieces,
        result.pieces,
    );
}

fn main() {
    let torus = shapes::torus(1.0, 0.35, 316, 158);
    bench("torus", &torus, 10_000, None);
    bench("torus", &torus, 10_000, Some(1));
    if std::env::args().any(|a| a == "--one") {
        return;
    }
    bench("rounded_box", &shapes::rounded_box(91, 0.3), 10_000, None);
    bench("cube", &shapes::cube(91), 10_000, None);
    bench("sphere", &shapes::sphere(6), 10_000, None);
}
