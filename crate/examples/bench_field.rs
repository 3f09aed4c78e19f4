//! Times the cross-field stage (TopGen Section 4.3, Knöppel et al. 2013 solver) on
//! ~200K-triangle meshes: a torus without lines (no anchor: curvature fallback, and the
//! pure smallest-eigenvector field by inverse power iteration) and a rounded box plus a
//! cube with the sharp edges (dihedral >= 30°) as hard constraints; then singularity
//! detection and the distance-to-Γ loss weights of eq. 11.
//!
//! Run with `cargo run --release -p topgen --example bench_field`.

use std::time::Instant;

use topgen::field::{self, FieldOptions};
use topgen::mesh::shapes;
use topgen::{Topology, TriMesh};

fn bench(name: &str, mesh: &TriMesh, options: &FieldOptions) -> topgen::Result<()> {
    let topo = Topology::new(mesh);
    let lines: Vec<bool> = topo
        .dihedral_angles(mesh)
        .iter()
        .map(|&a| a >= 30f32.to_radians())
        .collect();
    let t = Instant::now();
    let f = field::solve_field(mesh, &topo, &lines, options)?;
    let solve_ms = ms(t);
    let t = Instant::now();
    let s = field::singularities(mesh, &topo, &f);
    let sing_ms = ms(t);
    let t = Instant::now();
    let d = field::distance_to_lines(mesh, &topo, &lines)?;
    let w = field::loss_weights(&d, field::RHO_FEATURE);
    let dist_ms = ms(t);
    println!(
        "{name}: {} triangles, {} line edges, {} fixed faces",
        mesh.triangle_count(),
        lines.iter().filter(|&&b| b).count(),
        f.fixed.iter().filter(|&&b| b).count()
    );
    println!("  field solve         {solve_ms:8.1} ms");
    println!(
        "  singularities       {sing_ms:8.1} ms  ({} singular vertices, index sum {})",
        s.len(),
        s.iter().map(|x| x.quarters).sum::<i32>() as f32 / 4.0
    );
    println!(
        "  distance + D_p      {dist_ms:8.1} ms  (mean D_p {:.3})",
        w.iter().map(|&x| x as f64).sum::<f64>() / w.len().max(1) as f64
    );
    Ok(())
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn main() -> topgen::Result<()> {
    let torus = shapes::torus(1.0, 0.3, 500, 200);
    bench(
        "torus, curvature fallback",
        &torus,
        &FieldOptions::default(),
    )?;
    let eigen = FieldOptions {
        curvature_fallback: false,
        ..FieldOptions::default()
    };
    bench("torus, smallest eigenvector", &torus, &eigen)?;
    bench(
        "rounded box r=0.2",
        &shapes::rounded_box(129, 0.2),
        &FieldOptions::default(),
    )?;
    bench("cube", &shapes::cube(129), &FieldOptions::default())?;
    Ok(())
}
