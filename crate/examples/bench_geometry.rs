//! Times the geometry around the network on ~1M-triangle meshes with the paper's defaults
//! (TopGen Sections 4.1-4.2): topology, Sharp Edge Sampling, anchor FPS, the classical
//! structure lines and the edge/face queries.
//!
//! Run with `cargo run --release -p topgen --example bench_geometry`.

use std::time::Instant;

use topgen::mesh::shapes;
use topgen::{lines, query, sample, Topology, TriMesh};

fn bench(name: &str, mesh: &TriMesh) -> topgen::Result<()> {
    println!(
        "{name}: {} triangles, {} vertices",
        mesh.triangle_count(),
        mesh.vertex_count()
    );
    let t = Instant::now();
    let topo = Topology::new(mesh);
    println!("  topology            {:8.1} ms", ms(t));
    let config = sample::SampleConfig::default();
    let t = Instant::now();
    let ses = sample::ses(mesh, &topo, &config)?;
    let ses_ms = ms(t);
    let t = Instant::now();
    let anchors = sample::anchors(&ses, &config);
    let fps_ms = ms(t);
    println!(
        "  SES                 {ses_ms:8.1} ms  ({} salient edges, {} + {} points)",
        ses.salient_edge_count(),
        ses.salient.len(),
        ses.uniform.len()
    );
    println!(
        "  FPS                 {fps_ms:8.1} ms  ({} anchors)",
        anchors.len()
    );
    println!("  SES + FPS           {:8.1} ms", ses_ms + fps_ms);
    let t = Instant::now();
    let l = lines::classical(mesh, &topo, config.tau)?;
    println!(
        "  classical lines     {:8.1} ms  ({} edges, {} polylines, {} junctions)",
        ms(t),
        l.edge_count(),
        l.polyline_count(),
        l.junction_count()
    );
    let t = Instant::now();
    let q = query::build(mesh, &topo, &query::QueryConfig::default())?;
    println!(
        "  queries             {:8.1} ms  ({} edge, {} face queries, {} MB)",
        ms(t),
        q.edges.count,
        q.faces.count,
        (q.edges.neighbours.len() + q.faces.neighbours.len()) * 4 / 1_000_000
    );
    Ok(())
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn main() -> topgen::Result<()> {
    bench(
        "torus 1000 x 500 (no sharp edges)",
        &shapes::torus(1.0, 0.3, 1000, 500),
    )?;
    bench("cube 289 x 289 per side (sharp edges)", &shapes::cube(289))?;
    Ok(())
}
