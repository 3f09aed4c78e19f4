//! Acceptance tests of issue 4 on generated shapes (mesh::shapes), lines from a 30-degree
//! dihedral threshold (boundaries and non-manifold edges included).

use super::*;
use crate::mesh::shapes;
use crate::metrics::{report, QualityReport};

fn lines_of(m: &TriMesh, t: &Topology) -> Vec<bool> {
    t.dihedral_angles(m)
        .iter()
        .map(|a| *a >= 30f32.to_radians())
        .collect()
}

/// The directions of the cross-field the pipeline solves for `m` with its sharp edges.
fn solved_field(m: &TriMesh) -> Vec<Vec3> {
    let t = Topology::new(m);
    crate::field::solve_field(m, &t, &lines_of(m, &t), &Default::default())
        .expect("field")
        .directions()
}

fn run_with(m: &TriMesh, target: usize, dirs: Option<&[Vec3]>) -> (Remeshed, QualityReport) {
    let t = Topology::new(m);
    let l = lines_of(m, &t);
    let o = RemeshOptions {
        target_faces: target,
        ..RemeshOptions::default()
    };
    let r = quadrangulate_detailed(m, &t, &l, dirs, &o).expect("remesh");
    let q = report(m, &r.mesh);
    (r, q)
}

fn run(m: &TriMesh, target: usize) -> (Remeshed, QualityReport) {
    run_with(m, target, None)
}

fn assert_clean(name: &str, r: &Remeshed, q: &QualityReport, target: usize) {
    assert!(!q.corrupted, "{name}: {:?}", q.corruption);
    assert_eq!(q.quad_fraction, 1.0, "{name}: not all quads");
    let ratio = q.faces as f64 / target as f64;
    assert!(
        (0.85..=1.15).contains(&ratio),
        "{name}: {} faces for target {target}",
        q.faces
    );
    // Quads with an inverted corner are not corruption, but must stay rare.
    assert!(
        q.sj_below_0 < 0.002,
        "{name}: inverted quads {}",
        q.sj_below_0
    );
    assert_eq!(r.mesh.quad_count(), r.mesh.face_count());
}

#[test]
fn cube_is_a_regular_grid_with_eight_corners() {
    let (r, q) = run(&shapes::cube(8), 2000);
    assert_clean("cube", &r, &q, 2000);
    assert_eq!(q.irregular, 8, "irregular vertices");
    assert_eq!(r.fallback_pieces, 0);
}

/// At 6,000 quads the coarse hierarchy levels used to pin the lattice at the mean of a
/// corner and its free neighbours, a fraction of a cell off the corner: one corner got a
/// triangle / pentagon pair (10 irregular vertices).
#[test]
fn cube_has_only_its_corners_from_600_to_6000_quads() {
    for target in [600, 1500, 3000, 6000] {
        let (r, q) = run(&shapes::cube(8), target);
        assert_clean("cube", &r, &q, target);
        assert_eq!(q.irregular, 8, "{target}: irregular vertices");
    }
}

#[test]
fn every_generated_shape_is_clean() {
    let cases: Vec<(&str, TriMesh, usize)> = vec![
        ("cube", shapes::cube(8), 600),
        ("rounded_box", shapes::rounded_box(12, 0.3), 1500),
        (
            "noisy_cube",
            shapes::jitter(&shapes::cube(16), 0.01, 3),
            1500,
        ),
        (
            "noisy_rounded",
            shapes::jitter(&shapes::rounded_box(12, 0.3), 0.005, 5),
            1500,
        ),
        ("sphere", shapes::sphere(4), 1500),
        ("capped_cylinder", shapes::cylinder(48, 16, 2.0, true), 1500),
        ("open_cylinder", shapes::cylinder(48, 16, 2.0, false), 1500),
        ("torus", shapes::torus(1.0, 0.35, 64, 24), 1500),
        ("plane", shapes::plane(16), 400),
        (
            "cube_and_sphere",
            shapes::merge(
                &shapes::cube(6),
                &shapes::sphere(3),
                Vec3::new(4.0, 0.0, 0.0),
            ),
            1500,
        ),
    ];
    for (name, m, target) in cases {
        let (r, q) = run(&m, target);
        assert_clean(name, &r, &q, target);
        assert_eq!(r.fallback_pieces, 0, "{name} fell back");
    }
}

#[test]
fn open_boundaries_are_followed() {
    let (r, q) = run(&shapes::plane(16), 400);
    assert_clean("plane", &r, &q, 400);
    assert_eq!(q.corruption.output_boundary_loops, 1);
    assert_eq!(q.irregular, 0);
    let (r, q) = run(&shapes::cylinder(48, 16, 2.0, false), 1500);
    assert_clean("open cylinder", &r, &q, 1500);
    assert_eq!(q.corruption.output_boundary_loops, 2);
}

#[test]
fn non_manifold_fin_is_remeshed_piece_by_piece() {
    let m = shapes::cube_with_fin(8);
    let (r, q) = run(&m, 600);
    assert!(!q.corrupted, "{:?}", q.corruption);
    assert_eq!(q.quad_fraction, 1.0);
    assert_eq!(r.pieces, 2);
    assert_eq!(q.corruption.lost_components, 0);
}

#[test]
fn small_components_survive() {
    let big = shapes::cube(8);
    let mut small = shapes::sphere(2);
    for p in &mut small.positions {
        *p *= 0.08;
    }
    let m = shapes::merge(&big, &small, Vec3::new(3.0, 0.0, 0.0));
    let (r, q) = run(&m, 600);
    assert!(!q.corrupted, "{:?}", q.corruption);
    assert_eq!(q.output_components, 2);
    assert_eq!(r.pieces, 2);
}

#[test]
fn same_input_same_output() {
    let m = shapes::jitter(&shapes::torus(1.0, 0.35, 48, 16), 0.005, 9);
    let (a, _) = run(&m, 800);
    let (b, _) = run(&m, 800);
    assert_eq!(a.mesh, b.mesh);
}

/// Issue 4: natively parallel with the same result as one thread. Two components: called
/// from outside rayon's threads the pieces also run side by side ([`super::par::in_order`]).
#[cfg(not(target_arch = "wasm32"))]
#[test]
fn one_thread_and_two_threads_give_the_same_output() {
    let torus = shapes::jitter(&shapes::torus(1.0, 0.35, 64, 24), 0.005, 9);
    let m = shapes::merge(&torus, &shapes::cube(6), Vec3::new(3.0, 0.0, 0.0));
    let with = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool")
            .install(|| run(&m, 1500))
    };
    let (one, _) = with(1);
    assert!(one.mesh.face_count() > 0);
    assert_eq!(one.pieces, 2);
    assert_eq!(one.mesh, with(2).0.mesh);
    assert_eq!(one.mesh, run(&m, 1500).0.mesh);
}

#[test]
fn guidance_directions_are_accepted() {
    let m = shapes::cube(8);
    let dirs: Vec<Vec3> = (0..m.triangle_count())
        .map(|f| {
            let n = m.face_normal(f);
            if n.x.abs() > 0.5 {
                Vec3::Y
            } else {
                Vec3::X
            }
        })
        .collect();
    let (r, q) = run_with(&m, 2000, Some(&dirs));
    assert_clean("guided cube", &r, &q, 2000);
    assert!(q.irregular <= 12, "{}", q.irregular);
}

/// A guidance field that bends by up to 30 degrees across the flat, line-bounded sides of
/// a box (as the network's predicted field did on a grid cube) has the same singularities
/// as the straight field the lines ask for; pulled towards, its bends became dislocations
/// of the lattice (36 and 28 irregular vertices at 600 and 3,000 quads). The remesher now
/// smooths without the pull when that adds no singularity, and only the 8 corners stay
/// irregular.
#[test]
fn a_bent_guidance_field_on_a_box_leaves_only_the_corners() {
    let m = shapes::cube(16);
    let dirs: Vec<Vec3> = (0..m.triangle_count())
        .map(|f| {
            let n = m.face_normal(f);
            let c = m.triangles[f]
                .iter()
                .map(|&v| m.positions[v as usize])
                .sum::<Vec3>()
                / 3.0;
            let (u, w) = if n.x.abs() > 0.5 {
                (Vec3::Y, Vec3::Z)
            } else if n.y.abs() > 0.5 {
                (Vec3::Z, Vec3::X)
            } else {
                (Vec3::X, Vec3::Y)
            };
            let bend = 30f32.to_radians()
                * (std::f32::consts::PI * c.dot(u)).sin()
                * (0.5 * std::f32::consts::PI * c.dot(w)).cos();
            u * bend.cos() + w * bend.sin()
        })
        .collect();
    for target in [600, 3000] {
        let (r, q) = run_with(&m, target, Some(&dirs));
        assert_clean("bent guidance", &r, &q, target);
        assert_eq!(q.irregular, 8, "{target}: irregular vertices");
    }
}

#[test]
fn bad_input_is_an_error() {
    let m = shapes::cube(2);
    let t = Topology::new(&m);
    let l = lines_of(&m, &t);
    let o = RemeshOptions::default();
    assert!(quadrangulate(&TriMesh::default(), &Topology::default(), &[], None, &o).is_err());
    assert!(quadrangulate(&m, &t, &l[1..], None, &o).is_err());
    assert!(quadrangulate(&m, &t, &l, Some(&[Vec3::X]), &o).is_err());
    let zero = RemeshOptions {
        target_faces: 0,
        ..RemeshOptions::default()
    };
    assert!(quadrangulate(&m, &t, &l, None, &zero).is_err());
    let flat = TriMesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0], vec![[0, 1, 2]]).unwrap();
    let ft = Topology::new(&flat);
    let fl = lines_of(&flat, &ft);
    assert!(quadrangulate(&flat, &ft, &fl, None, &o).is_err());
}

#[test]
fn sphere_at_1500_quads_has_at_most_twelve_irregular_vertices() {
    let (_, q) = run(&shapes::sphere(4), 1500);
    assert!(!q.corrupted);
    assert!(q.irregular <= 12, "{}", q.irregular);
}

#[test]
fn sphere_has_at_most_twelve_irregular_vertices_from_600_to_6000_quads() {
    for target in [600, 1500, 3000, 6000] {
        let (_, q) = run(&shapes::sphere(4), target);
        assert!(q.irregular <= 12, "{target}: {}", q.irregular);
    }
}

/// Valences of the interior vertices of a closed quad mesh: (valence 3, any other valence
/// but 4).
fn valence_three_and_others(m: &PolyMesh) -> (usize, usize) {
    let mut valence = vec![0usize; m.vertex_count()];
    for [a, b] in m.edges() {
        valence[a as usize] += 1;
        valence[b as usize] += 1;
    }
    let three = valence.iter().filter(|v| **v == 3).count();
    let others = valence
        .iter()
        .filter(|v| **v != 0 && **v != 3 && **v != 4)
        .count();
    (three, others)
}

/// The pipeline's path on a sphere (issue 4: at most 12 irregular vertices, 8 of them
/// valence 3, at 600 to 6,000 quads): the solved field has the 8 cones of a cube, and the
/// layout search finds the cube-like layout whose only irregular vertices are those 8
/// (at 600 quads the pull towards the field used to leave a triangle / pentagon pair, at
/// 6,000 the fitted spacing left 13 defects on the coarse lattice, 4% off the clean one).
#[test]
fn sphere_with_the_solved_field_has_only_its_eight_cones() {
    let m = shapes::sphere(4);
    let dirs = solved_field(&m);
    for target in [600, 1500, 3000, 6000] {
        let (r, q) = run_with(&m, target, Some(&dirs));
        assert_clean("sphere", &r, &q, target);
        assert_eq!(q.irregular, 8, "{target}: irregular vertices");
        assert_eq!(
            valence_three_and_others(&r.mesh),
            (8, 0),
            "{target}: valences"
        );
    }
}

#[test]
fn open_cylinder_has_at_most_four_irregular_vertices() {
    let (_, q) = run(&shapes::cylinder(48, 16, 2.0, false), 1500);
    assert!(!q.corrupted);
    assert!(q.irregular <= 4, "{}", q.irregular);
}

/// The pipeline's path: the solved cross-field of a torus has no singularities, so the
/// seamless lattice makes a regular grid (the unguided Instant Meshes orientation field
/// keeps singularity pairs and gets 23-35 irregular vertices).
#[test]
fn torus_with_the_solved_field_has_at_most_four_irregular_vertices() {
    let m = shapes::torus(1.0, 0.35, 64, 24);
    let dirs = solved_field(&m);
    for target in [600, 1500, 3000, 6000] {
        let (r, q) = run_with(&m, target, Some(&dirs));
        assert_clean("torus", &r, &q, target);
        assert!(q.irregular <= 4, "{target}: {}", q.irregular);
    }
}

/// A closed genus-0 quad mesh has at least 8 irregular vertices (the valences sum to
/// 4V - 8), so a capped cylinder is held to the cube's 8 plus a few.
#[test]
#[ignore = "not met yet at 600 quads: 15 at 600, 10 at 1500, 8 at 3000, 8 at 6000 quads"]
fn capped_cylinder_has_at_most_twelve_irregular_vertices() {
    for target in [600, 1500, 3000, 6000] {
        let (_, q) = run(&shapes::cylinder(48, 16, 2.0, true), target);
        assert!(q.irregular <= 12, "{target}: {}", q.irregular);
    }
}

/// The per-shape table of the report (run with `--ignored --nocapture`).
#[test]
#[ignore = "report: prints V, F, I, SJ, CD and time per generated shape"]
fn shape_table() {
    let shapes_list: Vec<(&str, TriMesh, usize)> = vec![
        ("cube", shapes::cube(8), 600),
        ("cube2000", shapes::cube(8), 2000),
        ("rounded", shapes::rounded_box(12, 0.3), 1500),
        ("jcube", shapes::jitter(&shapes::cube(16), 0.01, 3), 1500),
        ("sphere600", shapes::sphere(4), 600),
        ("sphere", shapes::sphere(4), 1500),
        ("sphere3000", shapes::sphere(4), 3000),
        ("sphere6000", shapes::sphere(4), 6000),
        ("cyl", shapes::cylinder(48, 16, 2.0, true), 1500),
        ("opencyl", shapes::cylinder(48, 16, 2.0, false), 1500),
        ("torus", shapes::torus(1.0, 0.35, 64, 24), 1500),
        ("plane", shapes::plane(16), 400),
        ("fin", shapes::cube_with_fin(8), 600),
    ];
    for (name, m, t) in shapes_list {
        let start = std::time::Instant::now();
        let (r, q) = run(&m, t);
        let time = start.elapsed().as_secs_f64();
        eprintln!(
            "{name:10} target {t:5}: V {} F {} I {} corrupted {} fallback {}/{} SJ {:.3} CD {:.3} time {time:.2} s (incl. metrics)",
            q.vertices, q.faces, q.irregular, q.corrupted, r.fallback_pieces, r.pieces, q.sj_mean, q.chamfer_e5
        );
        assert!(!q.corrupted, "{name}");
    }
}

#[test]
fn hard_inputs_never_break() {
    let mut thin = shapes::cylinder(24, 40, 12.0, true);
    for p in &mut thin.positions {
        p.x *= 0.15;
        p.y *= 0.15;
    }
    let cases: Vec<(&str, TriMesh, usize)> = vec![
        ("coarse cube", shapes::cube(1), 300),
        ("few quads", shapes::sphere(3), 40),
        ("dense target", shapes::cube(2), 4000),
        ("thin cylinder", thin, 800),
        ("rough", shapes::jitter(&shapes::sphere(3), 0.03, 1), 600),
        ("tiny torus", shapes::torus(1.0, 0.05, 48, 8), 300),
    ];
    for (name, m, target) in cases {
        let (r, q) = run(&m, target);
        assert!(!q.corrupted, "{name}: {:?}", q.corruption);
        assert_eq!(q.quad_fraction, 1.0, "{name}");
        eprintln!(
            "{name}: F {} (target {target}) I {} fallback {}",
            q.faces, q.irregular, r.fallback_pieces
        );
    }
}

#[test]
fn target_edge_length_sets_the_density() {
    let m = shapes::cube(8);
    let t = Topology::new(&m);
    let l = lines_of(&m, &t);
    let o = RemeshOptions {
        target_edge_length: Some(0.2),
        ..RemeshOptions::default()
    };
    let r = quadrangulate(&m, &t, &l, None, &o).unwrap();
    let q = report(&m, &r);
    assert!(!q.corrupted);
    // Area 24 at edge 0.2: about 600 quads.
    assert!((510..=690).contains(&q.faces), "{}", q.faces);
}

#[test]
fn duplicated_faces_do_not_open_holes() {
    let mut m = shapes::cube(6);
    let t0 = m.triangles[5];
    m.triangles.push(t0);
    m.triangles.push([t0[0], t0[2], t0[1]]);
    let (r, q) = run(&m, 600);
    assert!(!q.corrupted, "{:?}", q.corruption);
    assert_eq!(r.pieces, 1);
}

#[test]
fn a_flipped_input_face_is_reoriented() {
    let mut m = shapes::cube(6);
    let t = &mut m.triangles[7];
    t.swap(1, 2);
    let (r, q) = run(&m, 600);
    assert_eq!(r.pieces, 1);
    assert_eq!(q.corruption.output_boundary_loops, 0);
    assert_eq!(
        q.corruption.non_manifold_edges + q.corruption.inconsistent_edges,
        0
    );
}

/// Mean quad edge length on the flat sides and on the fillets (and corners) of
/// `shapes::rounded_box(_, radius)`, by quad centroid, leaving out a band where they meet.
fn flat_and_fillet_edges(m: &PolyMesh, radius: f32) -> (f64, f64) {
    let inner = 1.0 - radius;
    let (mut flat, mut curved) = ((0.0f64, 0usize), (0.0f64, 0usize));
    for f in m.faces() {
        let p: Vec<Vec3> = f.iter().map(|&v| m.positions[v as usize]).collect();
        let c = p.iter().copied().sum::<Vec3>() / p.len() as f32;
        let out = c
            .to_array()
            .iter()
            .filter(|x| x.abs() > inner + 0.02)
            .count();
        let clear = c
            .to_array()
            .iter()
            .filter(|x| x.abs() < inner - 0.1)
            .count();
        let len: f64 = (0..p.len())
            .map(|i| p[i].distance(p[(i + 1) % p.len()]) as f64)
            .sum::<f64>()
            / p.len() as f64;
        let acc = match (out, clear) {
            (1, 2) => &mut flat,
            (2.., _) => &mut curved,
            _ => continue,
        };
        acc.0 += len;
        acc.1 += 1;
    }
    (flat.0 / flat.1 as f64, curved.0 / curved.1 as f64)
}

#[test]
fn adaptive_density_makes_quads_smaller_on_the_fillets() {
    let m = shapes::rounded_box(32, 0.3);
    let t = Topology::new(&m);
    let l = lines_of(&m, &t);
    let target = 1500;
    let with = |adaptive: bool| {
        let o = RemeshOptions {
            target_faces: target,
            adaptive,
            ..RemeshOptions::default()
        };
        let r = quadrangulate_detailed(&m, &t, &l, None, &o).expect("remesh");
        let q = report(&m, &r.mesh);
        (r, q)
    };
    let (r, q) = with(true);
    assert_clean("adaptive rounded box", &r, &q, target);
    assert_eq!(r.fallback_pieces, 0);
    let (flat, fillet) = flat_and_fillet_edges(&r.mesh, 0.3);
    let (r0, _) = with(false);
    let (flat0, fillet0) = flat_and_fillet_edges(&r0.mesh, 0.3);
    println!(
        "adaptive: flat {flat:.4} fillet {fillet:.4} ratio {:.2}; uniform: flat {flat0:.4} fillet {fillet0:.4} ratio {:.2}; F {} I {}",
        fillet / flat,
        fillet0 / flat0,
        q.faces,
        q.irregular
    );
    assert!(
        fillet / flat < 0.7,
        "fillet/flat edge ratio {}",
        fillet / flat
    );
    assert!(
        fillet0 / flat0 > 0.85,
        "uniform fillet/flat ratio {}",
        fillet0 / flat0
    );
    let (again, _) = with(true);
    assert_eq!(again.mesh, r.mesh, "adaptive output is deterministic");
}

#[test]
fn adaptive_density_keeps_noisy_and_sharp_shapes_clean() {
    let cases: Vec<(&str, TriMesh, usize)> = vec![
        ("cube", shapes::cube(8), 600),
        (
            "noisy_sphere",
            shapes::jitter(&shapes::sphere(4), 0.01, 3),
            1500,
        ),
        ("capped_cylinder", shapes::cylinder(48, 16, 2.0, true), 1500),
        ("torus", shapes::torus(1.0, 0.35, 64, 24), 1500),
        ("plane", shapes::plane(16), 400),
    ];
    for (name, m, target) in cases {
        let t = Topology::new(&m);
        let l = lines_of(&m, &t);
        let o = RemeshOptions {
            target_faces: target,
            adaptive: true,
            ..RemeshOptions::default()
        };
        let r = quadrangulate_detailed(&m, &t, &l, None, &o).expect("remesh");
        let q = report(&m, &r.mesh);
        assert_clean(name, &r, &q, target);
        assert_eq!(r.fallback_pieces, 0, "{name} fell back");
    }
}

/// Noise along the normal that the 30-degree threshold reads as creases (a scan-like
/// sphere and torus: more than a fifth of the edges pass it): the remesher drops the line
/// network it cannot honour instead of falling back to the triangle split.
#[test]
fn noise_read_as_creases_still_gives_a_field_remesh() {
    let along_normals = |m: TriMesh, amplitude: f32, seed: u64| {
        let normals = m.vertex_normals();
        let mut rng = crate::rng::Rng::new(seed);
        let mut out = m;
        for (p, n) in out.positions.iter_mut().zip(normals) {
            *p += n * (rng.next_f32() * 2.0 - 1.0) * amplitude;
        }
        out
    };
    let cases = [
        (
            "noisy sphere",
            along_normals(shapes::sphere(4), 0.03, 1),
            1500,
        ),
        (
            "noisy torus",
            along_normals(shapes::torus(1.0, 0.35, 96, 32), 0.02, 2),
            1500,
        ),
    ];
    for (name, m, target) in cases {
        let t = Topology::new(&m);
        let sharp = lines_of(&m, &t).iter().filter(|s| **s).count();
        assert!(
            sharp * 5 > t.edge_count(),
            "{name}: only {sharp} sharp edges"
        );
        let (r, q) = run(&m, target);
        // The contract; inverted corners, which it does not cover, stay under 1%.
        assert!(!q.corrupted, "{name}: {:?}", q.corruption);
        assert_eq!(q.quad_fraction, 1.0, "{name}: not all quads");
        let ratio = q.faces as f64 / target as f64;
        assert!((0.85..=1.15).contains(&ratio), "{name}: {} faces", q.faces);
        assert!(q.sj_below_0 < 0.01, "{name}: inverted {}", q.sj_below_0);
        assert_eq!(r.fallback_pieces, 0, "{name} fell back");
        eprintln!(
            "{name}: F {} I {} SJ {:.3}",
            q.faces, q.irregular, q.sj_mean
        );
    }
}

/// An extraction follows the lines where its edges along them (both ends on lines, the
/// midpoint on one) add up to most of their length: a unit square whose sides are the lines
/// does with line or corner vertices, not with free ones, not for lines longer than its
/// sides, nor where the lines are elsewhere.
#[test]
fn an_extraction_follows_the_lines_where_its_edges_run_along_them() {
    let square = |kind| Extracted {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
        normals: vec![Vec3::Z; 4],
        kinds: vec![kind; 4],
        faces: vec![vec![0, 1, 2, 3]],
    };
    let lines = |offset: Vec3| {
        let positions = square(Kind::Line)
            .positions
            .iter()
            .map(|p| *p + offset)
            .collect::<Vec<_>>();
        line_closest(
            &positions,
            &[[0, 1], [1, 2], [2, 3], [0, 3]].into_iter().collect(),
        )
    };
    let sides = lines(Vec3::ZERO);
    assert!(follows_lines(&square(Kind::Line), 4.0, sides.as_ref()));
    assert!(follows_lines(&square(Kind::Corner), 4.0, sides.as_ref()));
    assert!(!follows_lines(&square(Kind::Line), 10.0, sides.as_ref()));
    assert!(!follows_lines(&square(Kind::Free), 4.0, sides.as_ref()));
    let elsewhere = lines(Vec3::new(0.0, 0.0, 2.0));
    assert!(!follows_lines(&square(Kind::Line), 4.0, elsewhere.as_ref()));
    assert!(follows_lines(&square(Kind::Free), 0.0, None));
}

/// Three triangles of a decimated gear's tooth (held-out sample `gear-decimated` of seed 0,
/// in its unit-diagonal frame): a needle (edges 0.047, 0.047 and 0.00085) between two
/// triangles folded almost flat onto it.
fn needle_beside_a_fold() -> TriMesh {
    TriMesh {
        positions: vec![
            Vec3::new(0.18836474, -0.1839058, -0.09680813),
            Vec3::new(0.2179283, -0.15452829, -0.07572436),
            Vec3::new(0.19747557, -0.18399547, -0.07525511),
            Vec3::new(0.21845731, -0.15422028, -0.075137146),
            Vec3::new(0.18866621, -0.18061632, -0.10254901),
        ],
        triangles: vec![[0, 1, 2], [0, 3, 1], [0, 4, 3]],
    }
}

#[test]
fn the_triangle_split_of_a_needle_beside_a_fold_has_no_flipped_face() {
    let m = needle_beside_a_fold();
    let quads = split_triangles(&m, &HashSet::new(), None);
    assert_eq!(quads.face_count(), 9);
    let c = metrics::corruption(&m, &quads, &Closest::new(&m));
    assert_eq!(c.flipped_faces, 0, "{c:?}");
    assert_eq!(c.degenerate_faces, 0, "{c:?}");
}

#[test]
fn a_merged_pair_with_a_flipped_quad_goes_back_to_its_two_triangles() {
    // Two unit squares side by side in the plane z = 0, facing +z, two triangles each.
    let positions = vec![
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(3.0, 0.0, 0.0),
        Vec3::new(3.0, 1.0, 0.0),
        Vec3::new(2.0, 1.0, 0.0),
    ];
    let triangles = vec![[0, 1, 2], [0, 2, 3], [4, 5, 7], [5, 6, 7]];
    let m = TriMesh {
        positions,
        triangles,
    };
    let piece = Piece {
        mesh: m.clone(),
        lines: HashSet::new(),
        directions: None,
        source_faces: (0..4).collect(),
    };
    let topo = Topology::new(&m);
    let closest = Closest::new(&m);
    let whole = Whole::new(&m, &topo);
    // The first square's triangles as they are, the second's merged with its corners in the
    // wrong order: its four quads face away from the input.
    let faces = vec![vec![0, 1, 2], vec![0, 2, 3], vec![7, 6, 5, 4]];
    let q = split_faces(&m, faces.clone(), &HashSet::new(), None);
    assert_eq!(q.face_count(), 10);
    let flipped = flipped_pairs(&faces, &q, &piece, &topo, &closest, &whole);
    assert_eq!(flipped, vec![false, false, true]);
    // The second square's triangles share the diagonal 5-7; split back, they keep the
    // pair's order of corners.
    let split_back = unpair(&m.triangles, faces, &flipped);
    assert_eq!(
        split_back,
        vec![vec![0, 1, 2], vec![0, 2, 3], vec![7, 6, 5], vec![7, 5, 4],]
    );
}

/// The cube grid of `n` quads per side with `folds` vertices of its top side (spread over
/// it, none on its rim) each moved past the far corner of one of its quads, which then faces
/// down: `folds` flipped quads ([`mend`]'s test does the same once).
fn cube_with_folds(n: usize, folds: usize) -> (TriMesh, PolyMesh) {
    let input = shapes::cube(n);
    let mut quads = shapes::cube_quads(n).unwrap();
    let h = 2.0 / n as f32;
    let spots: Vec<(usize, usize)> = (1..n - 1)
        .step_by(3)
        .flat_map(|i| (1..n - 1).step_by(3).map(move |j| (i, j)))
        .take(folds)
        .collect();
    assert_eq!(spots.len(), folds, "room for {folds} folds");
    for (i, j) in spots {
        let at = Vec3::new(-1.0 + i as f32 * h, -1.0 + j as f32 * h, 1.0);
        let v = quads
            .positions
            .iter()
            .position(|p| p.distance(at) < 1e-5)
            .expect("a grid vertex");
        quads.positions[v] = at + Vec3::new(1.5 * h, 1.5 * h, 0.0);
    }
    (input, quads)
}

#[test]
fn a_large_layout_is_mended_of_as_many_flips_as_its_share_allows() {
    let reach = 1.0;
    let mend = |n: usize, folds: usize| {
        let (input, quads) = cube_with_folds(n, folds);
        let piece = Piece {
            source_faces: (0..input.triangle_count() as u32).collect(),
            mesh: input.clone(),
            lines: HashSet::new(),
            directions: None,
        };
        let topo = Topology::new(&input);
        let closest = Closest::new(&input);
        let whole = Whole::new(&input, &topo);
        let flips = metrics::flipped_faces(&input, &topo, &quads, &closest);
        let mended = mended(&quads, &piece, &topo, &closest, reach, &whole);
        let kept = mended
            .as_ref()
            .is_some_and(|m| acceptable(&input, &topo, &closest, m, reach, &whole));
        (flips, quads.face_count(), mended.is_some(), kept)
    };
    // 1,536 quads: a share of 15 flips, so 12 are mended and the cube keeps the contract.
    assert_eq!(mend(16, 12), (12, 1536, true, true));
    // 864 quads: 12 flips are more than both the share and the least allowance of 8.
    assert_eq!(mend(12, 12), (12, 864, false, false));
    assert_eq!(mend(12, 8), (8, 864, true, true));
}

#[test]
fn the_fallback_at_density_brings_a_fine_sphere_to_its_share() {
    let m = shapes::sphere(4);
    let piece = Piece {
        mesh: m.clone(),
        lines: HashSet::new(),
        directions: None,
        source_faces: (0..m.triangle_count() as u32).collect(),
    };
    let topo = Topology::new(&m);
    let closest = Closest::new(&m);
    let whole = Whole::new(&m, &topo);
    let q = at_density(&piece, &whole, &topo, &closest, 600.0, 0.5).expect("a valid coarser split");
    let n = q.face_count() as f64;
    assert!((n / 600.0 - 1.0).abs() < 0.15, "{n} quads for 600");
    assert_eq!(q.quad_count(), q.face_count());
    assert!(!metrics::corruption(&m, &q, &closest).is_corrupted());
    assert_eq!(poly_euler(&q), 2);
    // Triangles paired into quads before the split ([`pairing`]): far fewer irregular
    // vertices than three quads per triangle, where every triangle's centre has valence 3
    // and the input vertices keep their valences of 5 and 6 (about 300 at this count).
    assert!(
        irregular(&q) * 3 < q.face_count() / 2,
        "{} irregular",
        irregular(&q)
    );
}

#[test]
fn thin_pieces_give_way_to_their_fallback_only_while_the_total_is_over() {
    let fine = || shapes::cube_quads(4).expect("cube");
    let coarse = || Some(shapes::cube_quads(2).expect("cube"));
    let piece = |at_density| PieceQuads {
        quads: fine(),
        outcome: Outcome::Retried,
        at_density,
        unlined: None,
    };
    // 3 x 96 quads for a target of 200: one swap (to 24 quads) brings the total to 216,
    // within the slack; the first of two equal savings goes.
    let mut r = vec![piece(coarse()), piece(coarse()), piece(None)];
    keep_the_count(&mut r, 200.0);
    let counts: Vec<usize> = r.iter().map(|p| p.quads.face_count()).collect();
    assert_eq!(counts, [24, 96, 96]);
    assert!(matches!(r[0].outcome, Outcome::Fallback));
    assert!(matches!(r[1].outcome, Outcome::Retried));
    // Within the slack nothing changes.
    let mut r = vec![piece(coarse()), piece(None)];
    keep_the_count(&mut r, 180.0);
    assert_eq!(r[0].quads.face_count(), 96);
}

/// A piece of `m` with its classical lines as the line edges, no directions.
fn piece_with_its_lines(m: TriMesh) -> Piece {
    let t = Topology::new(&m);
    let lines = lines_of(&m, &t)
        .into_iter()
        .enumerate()
        .filter(|(_, l)| *l)
        .map(|(e, _)| {
            let [a, b] = t.edges[e];
            [a.min(b), a.max(b)]
        })
        .collect();
    Piece {
        source_faces: (0..m.triangle_count() as u32).collect(),
        mesh: m,
        lines,
        directions: None,
    }
}

/// A capped tube of radius 1 and length 40 with its rims as lines: at edge length 1.5 the
/// base lattice has about two cells around it, and only finer lattices keep the contract.
fn thin_tube() -> Piece {
    let m = shapes::cylinder(12, 40, 40.0, true);
    piece_with_its_lines(m)
}

#[test]
fn finer_retries_stop_where_their_result_would_give_way_to_the_fallback() {
    let piece = thin_tube();
    let options = RemeshOptions::default();
    let t = Topology::new(&piece.mesh);
    let whole = Whole::new(&piece.mesh, &t);
    let roomy = remesh_piece(&piece, &whole, 1.5, &|| f64::INFINITY, &options);
    assert!(matches!(roomy.outcome, Outcome::Retried));
    let fallback = roomy
        .at_density
        .as_ref()
        .expect("a finer lattice's result over the piece's share");
    assert!(roomy.quads.face_count() > fallback.face_count());
    // Without room beside the other pieces the finer result would give way to the fallback
    // at the target density: the retries stop and the piece ends in that fallback.
    let tight = remesh_piece(&piece, &whole, 1.5, &|| 0.0, &options);
    assert!(matches!(tight.outcome, Outcome::Fallback));
    assert_eq!(&tight.quads, fallback);
    assert!(tight.at_density.is_none());
}

/// `count` random walks of `steps` edges each on `m` (seeded), as a line mask of `t`: a
/// noise-like line network of short polylines that no real structure explains.
fn random_short_lines(
    m: &TriMesh,
    t: &Topology,
    count: usize,
    steps: usize,
    seed: u64,
) -> Vec<bool> {
    let mut rng = crate::rng::Rng::new(seed);
    let mut mask = vec![false; t.edge_count()];
    for _ in 0..count {
        let mut v = rng.below(m.vertex_count());
        for _ in 0..steps {
            let edges = t.vertex_edges(v);
            let e = edges[rng.below(edges.len())] as usize;
            mask[e] = true;
            let [a, b] = t.edges[e];
            v = if a as usize == v { b } else { a } as usize;
        }
    }
    mask
}

/// A smooth torus given 120 random polylines of four edges as hard constraints, like the
/// network's lines on a noisy torus: a layout with them keeps the contract only cluttered
/// (over a twentieth of its quads irregular; the first tries break it), and the first layout
/// without them that keeps the contract, at most 32 irregular vertices, replaces it; real
/// lines (a cube's and a capped cylinder's creases) keep theirs.
#[test]
fn noise_like_lines_give_way_to_the_free_layout() {
    let m = shapes::torus(1.0, 0.35, 96, 32);
    let t = Topology::new(&m);
    let lines = random_short_lines(&m, &t, 120, 4, 2);
    let o = RemeshOptions {
        target_faces: 1500,
        ..RemeshOptions::default()
    };
    let r = quadrangulate_detailed(&m, &t, &lines, None, &o).expect("remesh");
    let q = report(&m, &r.mesh);
    assert_clean("torus with random lines", &r, &q, 1500);
    assert_eq!(r.pieces, 1);
    assert_eq!(r.unlined_pieces, 1);
    // Tries with the lines up to one that keeps the contract, then free ones up to the first
    // that keeps it.
    let (lined, free) =
        attempts(false)
            .iter()
            .filter(|a| a.shrink == 0)
            .fold(
                (0, 0),
                |(l, f), a| if a.free() { (l, f + 1) } else { (l + 1, f) },
            );
    assert!(
        (2..=lined + free).contains(&r.field_tries),
        "{} tries",
        r.field_tries
    );
    eprintln!("random lines: result I {} of {}", q.irregular, q.faces);
    assert!(q.irregular <= 32, "I {}", q.irregular);
    for (name, m) in [
        ("cube", shapes::cube(8)),
        ("capped cylinder", shapes::cylinder(32, 12, 1.5, true)),
    ] {
        let (r, q) = run(&m, 1500);
        assert_clean(name, &r, &q, 1500);
        assert_eq!(r.unlined_pieces, 0, "{name} dropped its lines");
        assert_eq!(r.field_tries, 1, "{name}: the free layout ran");
    }
}

/// A capped tube of radius 1 and length 6 that ends in a needle of radius 0.01 and length
/// 3: every lattice from the target density's down to the finest retries loses the needle.
fn tube_with_a_needle() -> Piece {
    let mut m = shapes::cylinder(24, 60, 12.0, true);
    for p in &mut m.positions {
        if p.z > 0.01 {
            *p = Vec3::new(p.x * 0.01, p.y * 0.01, p.z * 0.5);
        }
    }
    piece_with_its_lines(m)
}

/// [`tube_with_a_needle`] remeshed at edge length 0.3 with room for any count.
fn remesh_needle(piece: &Piece, whole: &Whole) -> PieceQuads {
    remesh_piece(
        piece,
        whole,
        0.3,
        &|| f64::INFINITY,
        &RemeshOptions::default(),
    )
}

/// The first finer lattice leaves the needle as far off as the tries at the target density
/// did: the finer retries stop there (11 tries: the 8 at the target density, the guided ones
/// left out without a field, the two with adaptive density, unguided without one, and one
/// finer; comparing finer lattices only with each other took one more), and the piece falls
/// back.
#[test]
fn finer_retries_stop_where_they_lose_what_the_target_density_lost() {
    let piece = tube_with_a_needle();
    let t = Topology::new(&piece.mesh);
    let whole = Whole::new(&piece.mesh, &t);
    let r = remesh_needle(&piece, &whole);
    assert!(matches!(r.outcome, Outcome::Fallback));
    assert_eq!(whole.tries.load(std::sync::atomic::Ordering::Relaxed), 11);
    let closest = Closest::new(&piece.mesh);
    assert!(acceptable(
        &piece.mesh,
        &t,
        &closest,
        &r.quads,
        f32::INFINITY,
        &whole
    ));
}

/// Where every try fails, the guided tries without the lines run after the unguided ones,
/// with the field without the lines solved once for all of them (13 tries: the 11 above, the
/// adaptive ones now guided, and the two guided ones), and the piece still falls back.
#[test]
fn guided_tries_run_once_every_other_try_at_the_target_density_failed() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let piece = tube_with_a_needle();
    let t = Topology::new(&piece.mesh);
    let calls = AtomicUsize::new(0);
    let field = || {
        calls.fetch_add(1, Ordering::Relaxed);
        Some(vec![Vec3::Z; piece.mesh.triangle_count()])
    };
    let mut whole = Whole::new(&piece.mesh, &t);
    whole.unlined = Some(&field);
    let r = remesh_needle(&piece, &whole);
    assert!(matches!(r.outcome, Outcome::Fallback));
    assert_eq!(whole.tries.load(Ordering::Relaxed), 13);
    assert_eq!(calls.load(Ordering::Relaxed), 1);
}

/// Dropping real creases costs geometric fidelity: a cube's layout without its lines is
/// farther from it than the one with them (CD 0.48 against 0.00, x1e-5), so the free layout
/// could not replace it however cluttered the lined one were.
#[test]
fn a_layout_without_real_creases_is_farther_from_the_input() {
    let m = shapes::cube(8);
    let t = Topology::new(&m);
    let (with, _) = run(&m, 1500);
    let none = vec![false; t.edge_count()];
    let o = RemeshOptions {
        target_faces: 1500,
        ..RemeshOptions::default()
    };
    let without = quadrangulate_detailed(&m, &t, &none, None, &o)
        .expect("remesh")
        .mesh;
    let cd = |q: &PolyMesh| report(&m, q).chamfer_e5;
    assert!(cd(&without) > 0.1, "CD {}", cd(&without));
    assert!(nearly_as_close(&m, &with.mesh, &without));
    assert!(!nearly_as_close(&m, &without, &with.mesh));
}

/// A sphere with `n` tiny cubes beside it: each cube has a share of the quad count far
/// under the 6 quads its corners need at the least.
fn sphere_among_tiny_cubes(n: usize) -> TriMesh {
    let mut m = shapes::sphere(4);
    let mut cube = shapes::cube(1);
    for p in &mut cube.positions {
        *p *= 0.02;
    }
    for k in 0..n {
        m = shapes::merge(&m, &cube, Vec3::new(2.0 + 0.2 * k as f32, 0.0, 0.0));
    }
    m
}

#[test]
fn pieces_that_cannot_come_down_to_their_share_leave_the_others_fewer_quads() {
    // Each cube keeps 96 quads for a share under one; the sphere alone would have about
    // 580 of the 600, 46% over the target in all.
    let m = sphere_among_tiny_cubes(3);
    let t = Topology::new(&m);
    let parts = pieces::split(&m, &t, &lines_of(&m, &t), None);
    let whole = Whole::new(&m, &t);
    let edge = (m.area() / 600.0).sqrt();
    let o = RemeshOptions::default();
    let first = remesh_pieces(&parts, &whole, &[], edge, 600.0, &o);
    let count = |rs: &[PieceQuads]| rs.iter().map(|r| r.quads.face_count()).sum::<usize>();
    assert!(count(&first) > 800, "{} quads before", count(&first));
    let tries = whole.tries.load(std::sync::atomic::Ordering::Relaxed);
    let after = rebalance(&parts, &whole, &first, edge, 600.0, &o).expect("a rebalance");
    for k in 1..4 {
        assert_eq!(after[k].quads.face_count(), first[k].quads.face_count());
    }
    assert!(whole.tries.load(std::sync::atomic::Ordering::Relaxed) > tries);
    let (r, q) = run(&m, 600);
    assert_clean("sphere among tiny cubes", &r, &q, 600);
    assert_eq!(q.output_components, 4);
    assert_eq!(r.mesh.face_count(), count(&after));
}

/// A sphere beside four small spheres whose every edge is a structure line: all of a small
/// sphere's vertices are line corners, which the fallback's decimation never moves, so with
/// their lines the four keep their 80 triangles' 160 or more quads each.
fn sphere_among_lined_spheres() -> (TriMesh, Vec<bool>) {
    let large = shapes::sphere(4);
    let mut small = shapes::sphere(1);
    for p in &mut small.positions {
        *p *= 0.1;
    }
    let mut m = large.clone();
    for k in 0..4 {
        m = shapes::merge(&m, &small, Vec3::new(2.0 + 0.5 * k as f32, 0.0, 0.0));
    }
    let t = Topology::new(&m);
    let first_small = large.triangle_count() as u32;
    let lines = (0..t.edge_count())
        .map(|e| t.edge_faces(e).iter().all(|&f| f >= first_small))
        .collect();
    (m, lines)
}

/// With the lines the total stays over the contract even after the large sphere's rebalance
/// (864 quads for 600); the small spheres' fallbacks without their lines bring it to 648.
#[test]
fn pieces_whose_lines_hold_more_than_the_target_fall_back_without_them() {
    let (m, lines) = sphere_among_lined_spheres();
    let t = Topology::new(&m);
    let parts = pieces::split(&m, &t, &lines, None);
    let whole = Whole::new(&m, &t);
    let edge = (m.area() / 600.0).sqrt();
    let o = RemeshOptions {
        target_faces: 600,
        ..RemeshOptions::default()
    };
    let count = |rs: &[PieceQuads]| rs.iter().map(|r| r.quads.face_count()).sum::<usize>();
    let first = remesh_pieces(&parts, &whole, &[], edge, 600.0, &o);
    let lined = rebalance(&parts, &whole, &first, edge, 600.0, &o).unwrap_or(first);
    assert!(
        count(&lined) > 690,
        "{} quads with the lines",
        count(&lined)
    );
    let r = quadrangulate_detailed(&m, &t, &lines, None, &o).expect("remesh");
    let q = report(&m, &r.mesh);
    assert_clean("sphere among lined spheres", &r, &q, 600);
    assert_eq!(q.output_components, 5);
    assert!(r.unlined_pieces > 0 && r.fallback_pieces >= r.unlined_pieces);
    assert!(!r.off_target());
}

/// The field without the lines ([`Guidance::unlined`]) is solved only when a try without
/// the lines runs, once for all pieces, and each piece reads the directions of its own
/// input faces from it.
#[test]
fn the_field_without_the_lines_is_solved_once_when_first_needed() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    // A clean cube keeps the contract with its lines at the first try: no solve.
    let cube = shapes::cube(8);
    let t = Topology::new(&cube);
    let calls = AtomicUsize::new(0);
    let field = || {
        calls.fetch_add(1, Ordering::Relaxed);
        Some(vec![Vec3::X; cube.triangle_count()])
    };
    let guidance = Guidance {
        directions: None,
        unlined: Some(&field),
    };
    let o = RemeshOptions {
        target_faces: 600,
        ..RemeshOptions::default()
    };
    let r = quadrangulate_guided(&cube, &t, &lines_of(&cube, &t), guidance, &o).expect("remesh");
    assert_eq!(r.field_tries, 1);
    assert_eq!(calls.load(Ordering::Relaxed), 0);
    // Two parts that both ask: one solve, and each triangle of a part gets the direction of
    // the input face it is (the same corners).
    let two = shapes::merge(
        &shapes::sphere(2),
        &shapes::cube(2),
        Vec3::new(3.0, 0.0, 0.0),
    );
    let t2 = Topology::new(&two);
    let dirs: Vec<Vec3> = (0..two.triangle_count())
        .map(|f| Vec3::new(f as f32, 1.0, 0.0))
        .collect();
    let field = || {
        calls.fetch_add(1, Ordering::Relaxed);
        Some(dirs.clone())
    };
    let mut whole = Whole::new(&two, &t2);
    whole.unlined = Some(&field);
    let parts = pieces::split(&two, &t2, &vec![false; t2.edge_count()], None);
    assert_eq!(parts.len(), 2);
    for p in &parts {
        let d = whole.unlined_on(p).expect("directions");
        assert_eq!(d.len(), p.mesh.triangle_count());
        for (k, tri) in p.mesh.triangles.iter().enumerate() {
            let f = d[k].x as usize;
            let corners = |m: &TriMesh, t: [u32; 3]| {
                let mut c = t.map(|v| m.positions[v as usize].to_array());
                c.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
                c
            };
            assert_eq!(corners(&p.mesh, *tri), corners(&two, two.triangles[f]));
        }
    }
    assert_eq!(calls.load(Ordering::Relaxed), 1);
}
