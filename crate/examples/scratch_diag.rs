use topgen::field::{solve_field, FieldOptions};
use topgen::mesh::{shapes, Topology, TriMesh};
use topgen::metrics::report;
use topgen::remesh::{quadrangulate_detailed, RemeshOptions};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let shape = args.get(1).map(String::as_str).unwrap_or("torus");
    let target: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1500);
    let guided = !args.iter().any(|a| a == "--unguided");
    let mesh: TriMesh = match shape {
        "torus" => shapes::torus(1.0, 0.35, 64, 24),
        "torus2" => shapes::torus(1.0, 0.5, 48, 24),
        "bigtorus" => shapes::torus(1.0, 0.35, 316, 158),
        "capped" => shapes::cylinder(48, 16, 2.0, true),
        "open" => shapes::cylinder(48, 16, 2.0, false),
        "sphere" => shapes::sphere(4),
        "cube" => shapes::cube(8),
        _ => panic!(),
    };
    let topo = Topology::new(&mesh);
    let lines: Vec<bool> = topo
        .dihedral_angles(&mesh)
        .iter()
        .map(|a| *a >= 30f32.to_radians())
        .collect();
    let options = RemeshOptions {
        target_faces: target,
        ..RemeshOptions::default()
    };
    let directions = guided.then(|| {
        solve_field(&mesh, &topo, &lines, &FieldOptions::default())
            .unwrap()
            .directions()
    });
    let t0 = std::time::Instant::now();
    let r = quadrangulate_detailed(&mesh, &topo, &lines, directions.as_deref(), &options).unwrap();
    let secs = t0.elapsed().as_secs_f64();
    let q = report(&mesh, &r.mesh);
    println!(
        "{shape} {target} remesh {secs:.3}s F {} I {} corrupted {} retried {} fallback {}",
        q.faces, q.irregular, q.corrupted, r.retried_pieces, r.fallback_pieces
    );
}
