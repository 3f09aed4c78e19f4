//! Acceptance tests of issue 3 for the cross-field (solver, singularities, robustness).

use glam::Vec3;

use super::*;
use crate::mesh::{shapes, Topology, TriMesh};

/// Structure lines from the dihedral angle (TopGen Section 4.1's Γ, τ = 30°).
fn sharp_lines(m: &TriMesh, t: &Topology) -> Vec<bool> {
    t.dihedral_angles(m)
        .iter()
        .map(|&a| a >= 30f32.to_radians())
        .collect()
}

fn solve(m: &TriMesh, lines: bool, options: &FieldOptions) -> (Topology, CrossField) {
    let t = Topology::new(m);
    let mask = if lines {
        sharp_lines(m, &t)
    } else {
        vec![false; t.edge_count()]
    };
    let f = solve_field(m, &t, &mask, options).unwrap();
    assert!(f.angles.iter().all(|a| a.is_finite()));
    (t, f)
}

#[test]
fn cube_field_follows_edges_with_eight_corner_singularities() {
    let m = shapes::cube(6);
    let (t, field) = solve(&m, true, &FieldOptions::default());
    let mut worst = 0.0f64;
    for f in 0..m.triangle_count() {
        let n = m.face_normal(f);
        let axis = n.abs().max_position();
        let mut edge_dir = Vec3::ZERO;
        edge_dir[(axis + 1) % 3] = 1.0;
        let want = field.frames[f].angle_of(edge_dir);
        worst = worst.max(rosy_distance(field.angles[f] as f64, want));
    }
    assert!(worst.to_degrees() < 1.0, "worst {}°", worst.to_degrees());
    let s = singularities(&m, &t, &field);
    assert_eq!(s.len(), 8, "{s:?}");
    for x in &s {
        assert_eq!(x.quarters, 1);
        assert_eq!(x.index(), 0.25);
        let p = m.positions[x.vertex as usize];
        assert!(p.abs().cmpgt(Vec3::splat(0.999)).all(), "{p}");
    }
    assert!(field.fixed.iter().any(|&b| b) && field.fixed.iter().any(|&b| !b));
}

#[test]
fn torus_smooth_field_has_no_singularities() {
    let m = shapes::torus(1.0, 0.4, 48, 16);
    let (t, field) = solve(&m, false, &FieldOptions::default());
    let idx = vertex_indices(&m, &t, &field);
    assert!(idx.iter().all(|i| i.is_some()));
    assert_eq!(singularities(&m, &t, &field), vec![]);
    // The pure smoothest field (no curvature fallback) is the eigenvector of Knöppel
    // Section 5.3: smooth but with ± pairs on this torus; indices still sum to 0.
    let options = FieldOptions {
        curvature_fallback: false,
        ..FieldOptions::default()
    };
    let (t, field) = solve(&m, false, &options);
    let s = singularities(&m, &t, &field);
    assert_eq!(s.iter().map(|x| x.quarters).sum::<i32>(), 0);
}

#[test]
fn sphere_indices_sum_to_two() {
    let m = shapes::sphere(3);
    let (t, field) = solve(&m, false, &FieldOptions::default());
    let idx = vertex_indices(&m, &t, &field);
    assert!(idx.iter().all(|i| i.is_some()));
    let sum: i32 = idx.iter().flatten().sum();
    assert_eq!(sum, 8, "sum of indices {} / 4", sum);
    let s = singularities(&m, &t, &field);
    assert!(
        s.len() >= 8 && s.iter().all(|x| x.quarters.abs() == 1),
        "{s:?}"
    );
}

#[test]
fn soft_target_is_followed_on_a_closed_surface() {
    let m = shapes::torus(1.0, 0.4, 40, 14);
    let frames = frames(&m);
    // Target: the direction around the z axis (a smooth, singularity-free cross).
    let target: Vec<f32> = (0..m.triangle_count())
        .map(|f| {
            let c = m.face_center(f);
            frames[f].angle_of(Vec3::Z.cross(c)) as f32
        })
        .collect();
    let poly: Vec<[f32; 4]> = target
        .iter()
        .map(|&a| Polyvector::from_angle(a as f64).to_array())
        .collect();
    for tg in [
        FieldTarget::Angle(target.clone()),
        FieldTarget::Polyvector(poly),
    ] {
        let options = FieldOptions {
            target: Some(tg),
            target_weight: 10.0,
            ..FieldOptions::default()
        };
        let (t, field) = solve(&m, false, &options);
        let worst = field
            .angles
            .iter()
            .zip(&target)
            .map(|(&a, &b)| rosy_distance(a as f64, b as f64))
            .fold(0.0, f64::max);
        assert!(worst.to_degrees() < 3.0, "worst {}°", worst.to_degrees());
        assert!(singularities(&m, &t, &field).is_empty());
    }
}

#[test]
fn curvature_aligned_torus_follows_principal_directions() {
    let m = shapes::torus(1.0, 0.4, 48, 16);
    let options = FieldOptions {
        curvature_aligned: true,
        ..FieldOptions::default()
    };
    let (t, field) = solve(&m, false, &options);
    assert!(singularities(&m, &t, &field).is_empty());
    let worst = (0..m.triangle_count())
        .map(|f| {
            let c = m.face_center(f);
            let want = field.frames[f].angle_of(Vec3::Z.cross(c));
            rosy_distance(field.angles[f] as f64, want)
        })
        .fold(0.0, f64::max);
    assert!(worst.to_degrees() < 5.0, "worst {}°", worst.to_degrees());
}

#[test]
fn non_manifold_fin_runs_and_constrains_the_fin_edge() {
    let m = shapes::cube_with_fin(3);
    let (t, field) = solve(&m, true, &FieldOptions::default());
    let e = (0..t.edge_count())
        .find(|&e| t.edge_faces(e).len() == 3)
        .unwrap();
    for &f in t.edge_faces(e) {
        assert!(field.fixed[f as usize]);
    }
    assert!(vertex_indices(&m, &t, &field)[t.edges[e][0] as usize].is_none());
    // The fin edge is not a dihedral line here: the non-manifold edge alone constrains it.
    let none = vec![false; t.edge_count()];
    let f2 = solve_field(&m, &t, &none, &FieldOptions::default()).unwrap();
    assert!(t.edge_faces(e).iter().all(|&f| f2.fixed[f as usize]));
}

#[test]
fn meshes_with_holes_run_and_align_to_their_boundary() {
    let (t, field) = solve(
        &shapes::cylinder(24, 6, 2.0, false),
        false,
        &FieldOptions::default(),
    );
    assert!(!t.edges.is_empty() && field.fixed.iter().any(|&b| b));
    let m = shapes::plane(8);
    let (_, field) = solve(&m, false, &FieldOptions::default());
    for (f, &a) in field.angles.iter().enumerate() {
        let want = field.frames[f].angle_of(Vec3::X);
        assert!(rosy_distance(a as f64, want) < 1e-4);
    }
    let dirs = field.directions();
    assert!(dirs
        .iter()
        .all(|d| (d.length() - 1.0).abs() < 1e-5 && d.z.abs() < 1e-5));
    let poly = field.polyvectors();
    assert!(poly.iter().all(|p| p[0].abs() < 1e-6 && p[1].abs() < 1e-6));
}

#[test]
fn components_and_degenerate_faces_are_handled() {
    let mut m = shapes::merge(
        &shapes::sphere(2),
        &shapes::cube(3),
        Vec3::new(4.0, 0.0, 0.0),
    );
    // A zero-area face and a needle glued onto the cube as an extra component.
    let base = m.positions.len() as u32;
    m.positions
        .extend([Vec3::splat(9.0), Vec3::splat(9.0), Vec3::new(9.0, 9.0, 9.5)]);
    m.triangles.push([base, base + 1, base + 2]);
    m.triangles.push([base, base + 2, base + 1]);
    let (t, field) = solve(&m, true, &FieldOptions::default());
    assert_eq!(t.component_count, 3);
    let sphere_faces = shapes::sphere(2).triangle_count();
    let sum: i32 = vertex_indices(&m, &t, &field)[..shapes::sphere(2).vertex_count()]
        .iter()
        .flatten()
        .sum();
    assert_eq!(sum, 8);
    assert!(field.fixed[sphere_faces..].iter().any(|&b| b));
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let m = shapes::cube(2);
    let t = Topology::new(&m);
    let mask = vec![false; t.edge_count()];
    assert!(solve_field(&m, &t, &mask[1..], &FieldOptions::default()).is_err());
    let short = FieldOptions {
        target: Some(FieldTarget::Angle(vec![0.0; 3])),
        ..FieldOptions::default()
    };
    assert!(solve_field(&m, &t, &mask, &short).is_err());
    let negative = FieldOptions {
        target_weight: -1.0,
        ..FieldOptions::default()
    };
    assert!(solve_field(&m, &t, &mask, &negative).is_err());
    let nan_target = FieldOptions {
        target: Some(FieldTarget::Polyvector(vec![
            [f32::NAN; 4];
            m.triangle_count()
        ])),
        ..FieldOptions::default()
    };
    assert!(solve_field(&m, &t, &mask, &nan_target).is_ok());
    assert!(CrossField::from_angles(&m, vec![0.0; 2]).is_err());
    let empty = TriMesh::default();
    let te = Topology::new(&empty);
    assert!(solve_field(&empty, &te, &[], &FieldOptions::default())
        .unwrap()
        .angles
        .is_empty());
}

#[test]
fn a_face_on_two_lines_follows_the_longer_one() {
    // One triangle with a long edge along x and a shorter one at 60 degrees.
    let p = vec![
        Vec3::ZERO,
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.5, 0.866, 0.0),
    ];
    let m = TriMesh::new(p, vec![[0, 1, 2]]).unwrap();
    let t = Topology::new(&m);
    let field = solve_field(&m, &t, &[true; 3], &FieldOptions::default()).unwrap();
    let want = field.frames[0].angle_of(Vec3::X);
    assert!(rosy_distance(field.angles[0] as f64, want) < 1e-6);
    assert!(field.fixed[0]);
}

#[test]
fn directions_round_trip_through_the_field() {
    let m = shapes::sphere(2);
    let dirs: Vec<Vec3> = (0..m.triangle_count())
        .map(|f| {
            let n = m.face_normal(f);
            n.cross(Vec3::new(0.3, 1.0, -0.2)).normalize_or_zero()
        })
        .collect();
    let field = CrossField::from_directions(&m, &dirs).unwrap();
    for (f, d) in field.directions().iter().enumerate() {
        let back = field.frames[f].angle_of(dirs[f]);
        assert!(rosy_distance(field.angles[f] as f64, back) < 1e-5);
        assert!((d.length() - 1.0).abs() < 1e-5);
        assert!(d.dot(m.face_normal(f)).abs() < 1e-5);
    }
    assert!(CrossField::from_directions(&m, &dirs[1..]).is_err());
}

#[test]
fn rounded_and_noisy_boxes_keep_eight_corner_singularities() {
    // Rounded box: no sharp edge at all, the curvature fallback aligns the fillets.
    // Noisy cube: lines from the dihedral threshold on a jittered mesh.
    for (m, corner) in [
        (shapes::rounded_box(8, 0.3), 0.7),
        (shapes::jitter(&shapes::cube(8), 0.005, 3), 0.98),
    ] {
        let (t, field) = solve(&m, true, &FieldOptions::default());
        let s = singularities(&m, &t, &field);
        assert_eq!(s.len(), 8, "{s:?}");
        for x in &s {
            assert_eq!(x.quarters, 1);
            let p = m.positions[x.vertex as usize];
            assert!(p.abs().cmpgt(Vec3::splat(corner)).all(), "{p}");
        }
    }
}
