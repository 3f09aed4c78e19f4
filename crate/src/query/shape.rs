//! Local shape descriptors of the decoder's queries: a few numbers per edge or face that say
//! how the surface bends around it, added to the query token of TopGen Section 4.2.
//!
//! The paper's queries carry position and normal only, and its decoder reads a crease from
//! how the neighbours' normals differ. Through a point embedding of absolute coordinates
//! that difference is a tiny change in a wide token, which a network trained for minutes on
//! a CPU does not learn to read (our first run's edge F1 was 0.07). So each query also gets
//! the dihedral angles around it, as rotation- and scale-invariant numbers, and each face
//! the world direction of its sharpest edge (a cross aligns with creases). The network
//! still decides what is a structure line: fillet boundaries, for instance, have no sharp
//! dihedral, and noise has many.

use glam::Vec3;

use crate::field::Frame;
use crate::mesh::{Topology, TriMesh};

/// Floats per query descriptor, for edges and faces alike.
pub const SHAPE_FEATURES: usize = 8;

/// Candidate crosses per face query ([`face_candidates`]).
pub const CANDIDATES: usize = 3;

/// The signed dihedral angle of every edge, in radians: positive where the surface is
/// convex, negative where concave, 0 on boundary and non-manifold edges (those are flagged
/// separately in the descriptors).
pub fn signed_dihedrals(mesh: &TriMesh, topo: &Topology, face_normals: &[Vec3]) -> Vec<f32> {
    (0..topo.edge_count())
        .map(|e| match topo.edge_faces(e) {
            &[f, g] => {
                let (nf, ng) = (face_normals[f as usize], face_normals[g as usize]);
                let angle = nf.dot(ng).clamp(-1.0, 1.0).acos();
                let a = mesh.positions[topo.edges[e][0] as usize];
                let beyond = topo
                    .opposite_vertex(mesh, g as usize, e)
                    .map_or(0.0, |v| (mesh.positions[v as usize] - a).dot(nf));
                if beyond > 0.0 {
                    -angle
                } else {
                    angle
                }
            }
            _ => 0.0,
        })
        .collect()
}

/// The descriptor of edge `e`: its signed and absolute dihedral angle (over π), a boundary
/// flag and a non-manifold flag, then for each of its first two faces, the side with the
/// sharper other edges first, the largest and the mean absolute dihedral (over π) of that
/// face's two other edges.
pub fn edge_descriptor(topo: &Topology, dihedrals: &[f32], e: usize) -> [f32; SHAPE_FEATURES] {
    let pi = std::f32::consts::PI;
    let faces = topo.edge_faces(e);
    let mut sides: Vec<[f32; 2]> = faces
        .iter()
        .take(2)
        .map(|&f| {
            let others: Vec<f32> = topo.face_edges[f as usize]
                .iter()
                .filter(|&&x| x as usize != e)
                .map(|&x| dihedrals[x as usize].abs() / pi)
                .collect();
            let max = others.iter().copied().fold(0.0, f32::max);
            let mean = others.iter().sum::<f32>() / others.len().max(1) as f32;
            [max, mean]
        })
        .collect();
    sides.sort_by(|a, b| b[0].total_cmp(&a[0]).then(b[1].total_cmp(&a[1])));
    sides.resize(2, [0.0, 0.0]);
    let flag = |b: bool| if b { 1.0 } else { 0.0 };
    let d = dihedrals[e] / pi;
    [
        d,
        d.abs(),
        flag(faces.len() == 1),
        flag(faces.len() > 2),
        sides[0][0],
        sides[0][1],
        sides[1][0],
        sides[1][1],
    ]
}

/// The descriptor of face `f`: the absolute dihedral angles (over π) of its three edges,
/// largest first, the signed angle of the sharpest one, the fraction of its edges on a
/// boundary or a non-manifold junction, and the world direction of its sharpest edge
/// (sign chosen so the largest component is positive) scaled by that edge's sharpness
/// (length 1 from a right angle up, 0 on a flat face).
pub fn face_descriptor(
    mesh: &TriMesh,
    topo: &Topology,
    dihedrals: &[f32],
    f: usize,
) -> [f32; SHAPE_FEATURES] {
    let pi = std::f32::consts::PI;
    let edges = topo.face_edges[f];
    let sharpest = edges
        .iter()
        .copied()
        .max_by(|&a, &b| {
            dihedrals[a as usize]
                .abs()
                .total_cmp(&dihedrals[b as usize].abs())
        })
        .unwrap_or(edges[0]) as usize;
    let mut angles = edges.map(|e| dihedrals[e as usize].abs() / pi);
    angles.sort_by(|a, b| b.total_cmp(a));
    let open = edges
        .iter()
        .filter(|&&e| topo.edge_faces(e as usize).len() != 2)
        .count() as f32
        / 3.0;
    let [a, b] = topo.edges[sharpest].map(|v| mesh.positions[v as usize]);
    let sharpness = (2.0 * angles[0]).min(1.0);
    let mut dir = (b - a).normalize_or_zero() * sharpness;
    let largest = if dir.x.abs() >= dir.y.abs() && dir.x.abs() >= dir.z.abs() {
        dir.x
    } else if dir.y.abs() >= dir.z.abs() {
        dir.y
    } else {
        dir.z
    };
    if largest < 0.0 {
        dir = -dir;
    }
    [
        angles[0],
        angles[1],
        angles[2],
        dihedrals[sharpest] / pi,
        open,
        dir.x,
        dir.y,
        dir.z,
    ]
}

/// The candidate crosses of face `f` that the face head weighs (`model::net`,
/// `Decoder::face_coeffs`), each as its unit 4-RoSy value e^{4iφ} (re, im) in the face's
/// own frame ([`Frame::of_face`]): the cross along the face's sharpest edge, along its
/// second sharpest, and along the sharpest edge of the faces beside it (their edges that
/// are not `f`'s, projected into `f`'s plane). Zero where there is no such edge (no
/// neighbour face, or one normal to the face). An edge's direction measured in the
/// face's own frame does not change when the mesh is rotated, so neither do the
/// candidates: what they give the head is the local geometry's directions, the thing a
/// network reading world coordinates cannot learn to rotate along with the mesh.
pub fn face_candidates(
    mesh: &TriMesh,
    topo: &Topology,
    dihedrals: &[f32],
    f: usize,
) -> [f32; 2 * CANDIDATES] {
    let sharpness = |e: u32| dihedrals[e as usize].abs();
    let own = topo.face_edges[f];
    let mut by_sharpness = own;
    by_sharpness.sort_by(|&a, &b| sharpness(b).total_cmp(&sharpness(a)));
    let beside = own
        .iter()
        .flat_map(|&e| topo.edge_faces(e as usize).iter().copied())
        .filter(|&g| g as usize != f)
        .flat_map(|g| topo.face_edges[g as usize])
        .filter(|e| !own.contains(e))
        .fold(None, |best: Option<u32>, e| match best {
            Some(b) if sharpness(b) >= sharpness(e) => Some(b),
            _ => Some(e),
        });
    let frame = Frame::of_face(mesh, f);
    let rosy = |e: u32| {
        let [a, b] = topo.edges[e as usize].map(|v| mesh.positions[v as usize]);
        let d = (b - a).as_dvec3();
        frame
            .to_local(d)
            .normalized(1e-3 * d.length())
            .map_or([0.0; 2], |u| {
                let u4 = (u * u) * (u * u);
                [u4.re as f32, u4.im as f32]
            })
    };
    let mut out = [0.0; 2 * CANDIDATES];
    for (slot, edge) in
        out.chunks_exact_mut(2)
            .zip([Some(by_sharpness[0]), Some(by_sharpness[1]), beside])
    {
        if let Some(e) = edge {
            slot.copy_from_slice(&rosy(e));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    fn setup(m: &TriMesh) -> (Topology, Vec<f32>) {
        let t = Topology::new(m);
        let normals: Vec<Vec3> = (0..m.triangle_count()).map(|f| m.face_normal(f)).collect();
        let d = signed_dihedrals(m, &t, &normals);
        (t, d)
    }

    #[test]
    fn cube_edges_are_convex_right_angles_and_flat_inside() {
        let m = shapes::cube(2);
        let (t, d) = setup(&m);
        let half = std::f32::consts::FRAC_PI_2;
        let sharp = d.iter().filter(|a| (**a - half).abs() < 1e-4).count();
        let flat = d.iter().filter(|a| a.abs() < 1e-4).count();
        assert_eq!(sharp + flat, d.len());
        // 12 cube edges of 2 segments each.
        assert_eq!(sharp, 24);
        let e = d.iter().position(|a| *a > 1.0).unwrap();
        let desc = edge_descriptor(&t, &d, e);
        assert!((desc[0] - 0.5).abs() < 1e-4 && (desc[1] - 0.5).abs() < 1e-4);
        assert_eq!(&desc[2..4], &[0.0, 0.0]);
    }

    #[test]
    fn inside_of_a_box_corner_is_concave() {
        let mut m = shapes::cube(2);
        for tri in &mut m.triangles {
            tri.swap(1, 2);
        }
        let (_, d) = setup(&m);
        assert!(d.iter().all(|a| *a <= 1e-4));
        assert!(d.iter().any(|a| *a < -1.5));
    }

    #[test]
    fn boundary_edges_are_flagged_and_faces_count_them() {
        let m = shapes::plane(3);
        let (t, d) = setup(&m);
        let e = (0..t.edge_count())
            .find(|&e| t.edge_faces(e).len() == 1)
            .unwrap();
        let desc = edge_descriptor(&t, &d, e);
        assert_eq!(desc[2], 1.0);
        assert_eq!(desc[6..8], [0.0, 0.0]);
        let f = t.edge_faces(e)[0] as usize;
        let fd = face_descriptor(&m, &t, &d, f);
        assert!(fd[4] >= 1.0 / 3.0 - 1e-6);
        assert_eq!(fd[5..8], [0.0, 0.0, 0.0]);
    }

    #[test]
    fn a_face_on_a_cube_edge_points_along_it() {
        let m = shapes::cube(2);
        let (t, d) = setup(&m);
        let f = (0..m.triangle_count())
            .find(|&f| t.face_edges[f].iter().any(|&e| d[e as usize] > 1.0))
            .unwrap();
        let fd = face_descriptor(&m, &t, &d, f);
        let dir = Vec3::new(fd[5], fd[6], fd[7]);
        assert!((dir.length() - 1.0).abs() < 1e-5);
        assert!(dir.dot(m.face_normal(f)).abs() < 1e-5);
        assert!((fd[0] - 0.5).abs() < 1e-4 && (fd[3] - 0.5).abs() < 1e-4);
    }

    /// The 4-RoSy value of world direction `dir` in face `f`'s frame.
    fn rosy_of(m: &TriMesh, f: usize, dir: Vec3) -> [f32; 2] {
        let theta = 4.0 * Frame::of_face(m, f).angle_of(dir);
        [theta.cos() as f32, theta.sin() as f32]
    }

    #[test]
    fn cube_faces_have_the_cube_cross_as_their_first_two_candidates() {
        let m = shapes::cube(2);
        let (t, d) = setup(&m);
        let (mut checked, mut beside) = (0, 0);
        for f in 0..m.triangle_count() {
            let c = face_candidates(&m, &t, &d, f);
            let n = m.face_normal(f);
            let axis = [Vec3::X, Vec3::Y, Vec3::Z]
                .into_iter()
                .find(|a| a.dot(n).abs() < 0.5)
                .unwrap();
            let want = rosy_of(&m, f, axis);
            let sharp = t.face_edges[f].iter().any(|&e| d[e as usize] > 1.0);
            if sharp {
                assert!((c[0] - want[0]).abs() < 1e-5 && (c[1] - want[1]).abs() < 1e-5);
                checked += 1;
            }
            // A cube edge beside the face runs along its cross, or normal to its plane.
            let along = (c[4] - want[0]).abs() < 1e-5 && (c[5] - want[1]).abs() < 1e-5;
            assert!(along || c[4..] == [0.0, 0.0], "{c:?}");
            beside += usize::from(along);
        }
        assert!(checked > 0 && beside > 0);
    }

    #[test]
    fn candidates_do_not_change_when_the_mesh_turns() {
        let m = shapes::jitter(&shapes::rounded_box(3, 0.2), 0.01, 7);
        let turn = glam::Quat::from_euler(glam::EulerRot::XYZ, 0.7, -1.1, 2.3);
        let turned = TriMesh {
            positions: m.positions.iter().map(|&p| turn * p * 3.0).collect(),
            triangles: m.triangles.clone(),
        };
        let (t, d) = setup(&m);
        let (_, dt) = setup(&turned);
        for f in 0..m.triangle_count() {
            let (a, b) = (
                face_candidates(&m, &t, &d, f),
                face_candidates(&turned, &t, &dt, f),
            );
            for (x, y) in a.iter().zip(b) {
                assert!((x - y).abs() < 1e-3, "face {f}: {a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn a_lone_face_has_no_neighbour_candidate() {
        let m = TriMesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            triangles: vec![[0, 1, 2]],
        };
        let (t, d) = setup(&m);
        let c = face_candidates(&m, &t, &d, 0);
        assert_eq!(c[4..], [0.0, 0.0]);
        assert!((c[0].hypot(c[1]) - 1.0).abs() < 1e-6);
    }
}
