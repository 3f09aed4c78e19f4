//! Acceptance tests of issue 4 on generated shapes.

use super::*;
use crate::mesh::shapes;
use crate::metrics::report;

fn lines_of(m: &TriMesh, t: &Topology) -> Vec<bool> {
    t.dihedral_angles(m)
        .iter()
        .map(|a| *a >= 30f32.to_radians())
        .collect()
}

fn run(m: &TriMesh, target: usize) -> (Remeshed, metrics::QualityReport) {
    let t = Topology::new(m);
    let l = lines_of(m, &t);
    let o = RemeshOptions {
        target_faces: target,
        ..RemeshOptions::default()
    };
    let r = quadrangulate_detailed(m, &t, &l, None, &o).unwrap();
    let q = report(m, &r.mesh);
    eprintln!(
        "V {} F {} I {} corrupt {} {:?} pieces {} retried {} fallback {} sj {:.3} cd {:.3}",
        q.vertices,
        q.faces,
        q.irregular,
        q.corrupted,
        q.corruption,
        r.pieces,
        r.retried_pieces,
        r.fallback_pieces,
        q.sj_mean,
        q.chamfer_e5
    );
    (r, q)
}

#[test]
fn cube_probe() {
    let (_, q) = run(&shapes::cube(8), 600);
    assert!(!q.corrupted);
}

#[test]
fn probe_all() {
    let shapes_list: Vec<(&str, TriMesh, usize)> = vec![
        ("cube", shapes::cube(8), 600),
        ("cube2000", shapes::cube(8), 2000),
        ("rounded", shapes::rounded_box(12, 0.3), 1500),
        ("jcube", shapes::jitter(&shapes::cube(16), 0.01, 3), 1500),
        ("sphere", shapes::sphere(4), 1500),
        ("cyl", shapes::cylinder(48, 16, 2.0, true), 1500),
        ("opencyl", shapes::cylinder(48, 16, 2.0, false), 1500),
        ("torus", shapes::torus(1.0, 0.35, 64, 24), 1500),
        ("plane", shapes::plane(16), 400),
        ("merged", shapes::merge(&shapes::cube(6), &shapes::sphere(3), Vec3::new(4.0, 0.0, 0.0)), 1500),
        ("fin", shapes::cube_with_fin(8), 600),
    ];
    for (name, m, t) in shapes_list {
        eprint!("{name:10} target {t:5}: ");
        let start = std::time::Instant::now();
        run(&m, t);
        eprintln!("   {:?}", start.elapsed());
    }
}

#[test]
fn probe_one() {
    let name = std::env::var("PROBE").unwrap_or_default();
    let (m, t) = match name.as_str() {
        "sphere" => (shapes::sphere(4), 1500),
        "torus" => (shapes::torus(1.0, 0.35, 64, 24), 1500),
        "plane" => (shapes::plane(16), 400),
        _ => (shapes::cube(8), 600),
    };
    run(&m, t);
}
