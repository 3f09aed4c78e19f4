//! Irregular vertices of the quad remesher per generated shape and face count (issue 4: a
//! cube has only its 8 corners, a torus and an open cylinder at most 4, a sphere at most 12
//! with 8 of valence 3, at 600 to 6,000 quads). Prints F, I, the valence-3 / valence-5 /
//! other counts, the Chamfer distance (a lattice that cuts across the lines can have few
//! irregular vertices), corruption and time. Run with
//! `cargo run --release -p topgen --example singularities` (`--quick`: 1,500 quads only;
//! `--guided` / `--unguided`: only with / without the solved cross-field as guidance;
//! `--adaptive`: with adaptive density).

use std::time::Instant;

use topgen::field::{solve_field, FieldOptions};
use topgen::mesh::{shapes, PolyMesh, Topology, TriMesh};
use topgen::metrics::report;
use topgen::remesh::{quadrangulate_detailed, RemeshOptions};

/// Interior-vertex valence counts of a closed or open quad mesh: (valence 3, valence 5,
/// any other irregular valence); boundary vertices (valence 3 regular) are left out.
fn valence_counts(m: &PolyMesh) -> (usize, usize, usize) {
    let mut c = (0, 0, 0);
    for (k, boundary) in m.valences() {
        match k {
            _ if k == 0 || boundary => {}
            3 => c.0 += 1,
            4 => {}
            5 => c.1 += 1,
            _ => c.2 += 1,
        }
    }
    c
}

/// One table row; `guided` solves the cross-field first and passes its directions, as the
/// pipeline does.
fn row(name: &str, mesh: &TriMesh, target: usize, guided: bool) {
    let topo = Topology::new(mesh);
    let lines: Vec<bool> = topo
        .dihedral_angles(mesh)
        .iter()
        .map(|a| *a >= 30f32.to_radians())
        .collect();
    let options = RemeshOptions {
        target_faces: target,
        field_pull: std::env::var("PULL")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(0.5),
        adaptive: std::env::args().any(|a| a == "--adaptive"),
        ..RemeshOptions::default()
    };
    let start = Instant::now();
    let directions = if guided {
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
    let r = match quadrangulate_detailed(mesh, &topo, &lines, directions.as_deref(), &options) {
        Ok(r) => r,
        Err(e) => {
            println!("{name}: error: {e}");
            return;
        }
    };
    let seconds = start.elapsed().as_secs_f64();
    let q = report(mesh, &r.mesh);
    let (v3, v5, other) = valence_counts(&r.mesh);
    println!(
        "| {name:15} | {} | {target:5} | {:5} | {:3} | {v3:3} | {v5:3} | {other:3} | {:8.3} | {:5} | {}/{} | {seconds:6.2} |",
        if guided { "field" } else { "none " },
        q.faces, q.irregular, q.chamfer_e5, q.corrupted, r.fallback_pieces, r.pieces
    );
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let counts: &[usize] = if quick {
        &[1500]
    } else {
        &[600, 1500, 3000, 6000]
    };
    println!(
        "| shape | guide | target | F | I | val3 | val5 | other | CD ×1e-5 | corrupted | fallback | time s |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let cases: Vec<(&str, TriMesh)> = vec![
        ("cube", shapes::cube(8)),
        ("sphere", shapes::sphere(4)),
        ("torus", shapes::torus(1.0, 0.35, 64, 24)),
        ("capped_cylinder", shapes::cylinder(48, 16, 2.0, true)),
        ("open_cylinder", shapes::cylinder(48, 16, 2.0, false)),
    ];
    let guides: &[bool] = if std::env::args().any(|a| a == "--guided") {
        &[true]
    } else if std::env::args().any(|a| a == "--unguided") {
        &[false]
    } else {
        &[false, true]
    };
    for &guided in guides {
        for (name, mesh) in &cases {
            for &t in counts {
                row(name, mesh, t, guided);
            }
        }
        if !quick {
            let noisy_sphere = shapes::jitter(&shapes::sphere(4), 0.01, 3);
            row("noisy_sphere", &noisy_sphere, 1500, guided);
            let noisy_cube = shapes::jitter(&shapes::cube(16), 0.01, 3);
            row("noisy_cube", &noisy_cube, 1500, guided);
            row("rounded_box", &shapes::rounded_box(12, 0.3), 1500, guided);
        }
    }
}
