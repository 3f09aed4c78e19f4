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
