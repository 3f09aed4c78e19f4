//! Tests of the synthetic data: determinism, exact labels on clean grids, connected label
//! chains, tangent unit directions, closed marching meshes, the held-out split.

use glam::Vec3;

use super::labels::curve_distance;
use super::marching::marching_tetrahedra;
use super::*;
use crate::lines;
use crate::mesh::Aabb;

fn options() -> SynthOptions {
    SynthOptions {
        max_faces: 3000,
        min_faces: 400,
    }
}

/// The first sample of `family` made as `tessellation` without noise.
fn noiseless(family: Family, tessellation: Tessellation) -> Sample {
    (0..40)
        .map(|i| generate_as(11, i, family, tessellation, &options()).unwrap())
        .find(|s| s.noise == 0.0)
        .expect("half of the samples have no noise")
}

/// Labelled edges as vertex pairs.
fn labelled(s: &Sample) -> Vec<[u32; 2]> {
    s.line_vertex_pairs()
}

/// Connected components of the labelled edges and their vertices of degree 1.
fn chains(s: &Sample) -> (usize, usize) {
    let pairs = labelled(s);
    let mut parent: Vec<usize> = (0..s.mesh.vertex_count()).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut degree = vec![0usize; s.mesh.vertex_count()];
    for [a, b] in &pairs {
        degree[*a as usize] += 1;
        degree[*b as usize] += 1;
        let (ra, rb) = (
            find(&mut parent, *a as usize),
            find(&mut parent, *b as usize),
        );
        parent[ra] = rb;
    }
    let mut roots: Vec<usize> = (0..degree.len())
        .filter(|&v| degree[v] > 0)
        .map(|v| find(&mut parent, v))
        .collect();
    roots.sort_unstable();
    roots.dedup();
    (roots.len(), degree.iter().filter(|&&d| d == 1).count())
}

/// Fraction of the curves' length within one median edge length of a labelled edge.
fn coverage(s: &Sample) -> f32 {
    let topo = Topology::new(&s.mesh);
    let mut lengths: Vec<f32> = topo
        .edges
        .iter()
        .map(|&[a, b]| s.mesh.positions[a as usize].distance(s.mesh.positions[b as usize]))
        .collect();
    lengths.sort_by(f32::total_cmp);
    let tol = lengths[lengths.len() / 2];
    let segs: Vec<[Vec3; 2]> = labelled(s)
        .iter()
        .map(|e| e.map(|v| s.mesh.positions[v as usize]))
        .collect();
    let (mut hit, mut all) = (0, 0);
    for c in &s.curves {
        for w in c.windows(2) {
            let n = ((w[0].distance(w[1]) / (0.5 * tol)).ceil() as usize).max(1);
            for i in 0..n {
                let q = w[0].lerp(w[1], (i as f32 + 0.5) / n as f32);
                all += 1;
                if segs.iter().any(|g| curve_distance(q, &g[..]).0 <= tol) {
                    hit += 1;
                }
            }
        }
    }
    hit as f32 / all.max(1) as f32
}

#[test]
fn same_seed_and_index_give_the_same_sample() {
    for i in 0..4 {
        let a = generate(5, i, &options()).unwrap();
        let b = generate(5, i, &options()).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.line_edges.len(), Topology::new(&a.mesh).edge_count());
        assert_eq!(a.face_dirs.len(), a.mesh.triangle_count());
        assert!(a.name.starts_with(&format!("{i:07}-")));
    }
    assert_ne!(
        generate(5, 0, &options()).unwrap().mesh,
        generate(6, 0, &options()).unwrap().mesh
    );
}

#[test]
fn clean_box_labels_are_its_twelve_edges() {
    let s = noiseless(Family::Box, Tessellation::Clean);
    assert_eq!(s.curves.len(), 12);
    let diag = s.mesh.aabb().unwrap().diagonal();
    let topo = Topology::new(&s.mesh);
    // Independently: the edges with both ends on one of the 12 edges, along it.
    let expected: Vec<bool> = topo
        .edges
        .iter()
        .map(|&[a, b]| {
            let (p, q) = (s.mesh.positions[a as usize], s.mesh.positions[b as usize]);
            s.curves.iter().any(|c| {
                let dir = (c[1] - c[0]).normalize();
                curve_distance(p, c).0 < 1e-4 * diag
                    && curve_distance(q, c).0 < 1e-4 * diag
                    && (q - p).normalize().dot(dir).abs() > 0.99
            })
        })
        .collect();
    assert!(expected.iter().filter(|e| **e).count() >= 12);
    assert_eq!(s.line_edges, expected);
    // The dihedral threshold finds exactly the same edges on a clean box.
    let classical = lines::classical(&s.mesh, &topo, 30f32.to_radians()).unwrap();
    assert_eq!(classical.edge_mask, s.line_edges);
    assert_eq!(chains(&s), (1, 0));
}

#[test]
fn filleted_box_labels_cover_the_fillet_boundaries_in_connected_chains() {
    for tessellation in [Tessellation::Clean, Tessellation::MarchingCubes] {
        let s = noiseless(Family::FilletedBox, tessellation);
        // 24 boundary lines along the edges and 24 arcs around the corners.
        assert_eq!(s.curves.len(), 48);
        let c = coverage(&s);
        assert!(c > 0.95, "{tessellation:?}: coverage {c}");
        let (pieces, ends) = chains(&s);
        assert_eq!(pieces, 1, "{tessellation:?}");
        assert!(ends <= 2, "{tessellation:?}: {ends} dangling ends");
    }
}

#[test]
fn face_directions_are_unit_and_tangent() {
    for i in 0..6 {
        let s = generate(3, i, &options()).unwrap();
        for (f, d) in s.face_dirs.iter().enumerate() {
            let n = s.mesh.face_normal(f);
            assert!((d.length() - 1.0).abs() < 1e-4, "{}: face {f}", s.name);
            assert!(d.dot(n).abs() < 1e-3, "{}: face {f}", s.name);
        }
    }
}

#[test]
fn marching_tetrahedra_is_closed_and_manifold() {
    let bounds = Aabb {
        min: Vec3::splat(-1.0),
        max: Vec3::splat(1.0),
    };
    let sphere = |p: Vec3| p.length() - 0.9;
    let cube = |p: Vec3| {
        let q = p.abs() - Vec3::splat(0.7);
        q.max(Vec3::ZERO).length() + q.max_element().min(0.0)
    };
    for (sdf, cell) in [
        (&sphere as &dyn Fn(Vec3) -> f32, Vec3::splat(0.13)),
        (&cube, Vec3::new(0.1, 0.17, 0.23)),
    ] {
        let m = marching_tetrahedra(sdf, &bounds, cell);
        let t = Topology::new(&m);
        assert_eq!(t.edge_kind_counts(), (0, 0));
        assert_eq!(t.component_count, 1);
        let euler = m.vertex_count() as i64 - t.edge_count() as i64 + m.triangle_count() as i64;
        assert_eq!(euler, 2);
        assert!((0..m.triangle_count()).all(|f| m.face_area(f) > 0.0));
        // Outward: the volume is positive.
        let volume: f64 = (0..m.triangle_count())
            .map(|f| {
                let [a, b, c] = m.corners(f).map(|p| p.as_dvec3());
                a.dot(b.cross(c)) / 6.0
            })
            .sum();
        assert!(volume > 0.0);
    }
}

#[test]
fn every_family_and_tessellation_builds_closed_where_expected() {
    for (k, family) in Family::ALL.iter().enumerate() {
        for tessellation in Tessellation::ALL {
            if !supports(*family, tessellation) {
                assert!(generate_as(1, k, *family, tessellation, &options()).is_err());
                continue;
            }
            let s = generate_as(1, k, *family, tessellation, &options()).unwrap();
            let (boundary, non_manifold) = Topology::new(&s.mesh).edge_kind_counts();
            assert_eq!(non_manifold, 0, "{}", s.name);
            // Only tubes (cylinders on a grid) are open.
            if *family != Family::Cylinder || tessellation == Tessellation::MarchingCubes {
                assert_eq!(boundary, 0, "{}", s.name);
            }
            assert!(s.mesh.triangle_count() >= 100, "{}", s.name);
            assert!((1..=3).contains(&s.grade));
        }
    }
}

#[test]
fn about_a_tenth_is_held_out() {
    let val = (0..10_000).filter(|&i| split_of(i) == Split::Val).count();
    assert!((900..1100).contains(&val), "{val}");
    let early = (0..100).filter(|&i| split_of(i) == Split::Val).count();
    assert!((4..17).contains(&early), "{early}");
}

#[test]
fn labels_json_lists_the_labelled_edges_as_vertex_pairs() {
    let s = generate(9, 3, &options()).unwrap();
    let j = s.labels_json(3);
    let pairs = j["line_edges"].as_array().unwrap();
    assert_eq!(pairs.len(), s.line_edges.iter().filter(|l| **l).count());
    let topo = Topology::new(&s.mesh);
    for p in pairs {
        let (a, b) = (p[0].as_u64().unwrap() as u32, p[1].as_u64().unwrap() as u32);
        let e = topo
            .find_edge(a, b)
            .expect("a labelled pair is a mesh edge");
        assert!(s.line_edges[e as usize]);
    }
    assert_eq!(
        j["face_dirs"].as_array().unwrap().len(),
        s.mesh.triangle_count()
    );
    assert_eq!(j["family"], serde_json::to_value(s.family).unwrap());
    assert_eq!(j["split"], serde_json::to_value(split_of(3)).unwrap());
}

#[test]
fn creases_of_clean_grids_are_labelled_and_fillet_boundaries_are_not_creases() {
    // Extrusion grids follow every crease; a chamfered box's grid does not follow the
    // creases inside its corners, where the labels take one chain of the zigzag.
    for (family, allowed) in [
        (Family::Extrusion, 0.0),
        (Family::Gear, 0.0),
        (Family::ChamferedBox, 0.15),
    ] {
        let s = noiseless(family, Tessellation::Clean);
        let topo = Topology::new(&s.mesh);
        let sharp = crate::sample::salient_edges(&s.mesh, &topo, 30f32.to_radians());
        let missed = (0..topo.edge_count())
            .filter(|&e| sharp[e] && !s.line_edges[e])
            .count();
        let all = sharp.iter().filter(|s| **s).count();
        assert!(
            missed as f32 <= allowed * all as f32,
            "{}: {missed} of {all}",
            s.name
        );
    }
    // Fillet boundaries meet the faces tangentially: no labelled edge is a crease even at 20
    // degrees, where a dihedral threshold is blind.
    let s = noiseless(Family::FilletedBox, Tessellation::Clean);
    let topo = Topology::new(&s.mesh);
    let sharp = crate::sample::salient_edges(&s.mesh, &topo, 20f32.to_radians());
    assert!(s.line_edges.iter().filter(|l| **l).count() >= 24);
    assert!((0..topo.edge_count()).all(|e| !(sharp[e] && s.line_edges[e])));
}

#[test]
fn clean_box_directions_follow_its_edges() {
    let s = noiseless(Family::Box, Tessellation::Clean);
    let axes: Vec<Vec3> = s.curves.iter().map(|c| (c[1] - c[0]).normalize()).collect();
    for d in &s.face_dirs {
        let best = axes.iter().map(|a| a.dot(*d).abs()).fold(0.0, f32::max);
        assert!(best > 0.9999, "{d:?}");
    }
}
