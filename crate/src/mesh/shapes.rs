//! Procedural shapes for tests, benchmarks and the embedded sample: cubes, spheres,
//! cylinders, tori, rounded boxes, open grids, noisy, multi-component and non-manifold
//! variants. All are closed and outward-oriented unless their doc says otherwise.

use std::f32::consts::TAU;

use glam::Vec3;

use super::{weld, PolyMesh, TriMesh};
use crate::error::Result;
use crate::rng::Rng;

/// Welds coincident vertices of generated geometry and builds the mesh.
fn welded(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> TriMesh {
    let (p, map) = weld(&positions, &triangles, 1e-5);
    let t = triangles
        .iter()
        .map(|t| t.map(|v| map[v as usize]))
        .collect();
    TriMesh {
        positions: p,
        triangles: t,
    }
}

/// Appends an `n` x `n` grid of quads (two triangles each) spanning `origin + s*du + t*dv`,
/// s, t in [0, 1]; oriented along `du x dv`.
fn push_patch(
    pos: &mut Vec<Vec3>,
    tris: &mut Vec<[u32; 3]>,
    origin: Vec3,
    du: Vec3,
    dv: Vec3,
    n: usize,
) {
    let base = pos.len() as u32;
    for j in 0..=n {
        for i in 0..=n {
            pos.push(origin + du * (i as f32 / n as f32) + dv * (j as f32 / n as f32));
        }
    }
    let id = |i: usize, j: usize| base + (j * (n + 1) + i) as u32;
    for j in 0..n {
        for i in 0..n {
            tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
}

/// The cube [-1, 1]^3, each side split into `n` x `n` quads of two triangles.
pub fn cube(n: usize) -> TriMesh {
    let n = n.max(1);
    let mut pos = Vec::new();
    let mut tris = Vec::new();
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let mut normal = Vec3::ZERO;
            normal[axis] = sign;
            let mut u = Vec3::ZERO;
            u[(axis + 1) % 3] = 2.0;
            let mut v = Vec3::ZERO;
            v[(axis + 2) % 3] = 2.0;
            let (du, dv) = if sign > 0.0 { (u, v) } else { (v, u) };
            push_patch(&mut pos, &mut tris, normal - (du + dv) * 0.5, du, dv, n);
        }
    }
    welded(pos, tris)
}

/// The cube of [`cube`] as a quad mesh: each pair of grid triangles merged back into its
/// quad (`6 n²` quads; the exact answer a quad remesher's metrics are checked against).
pub fn cube_quads(n: usize) -> Result<PolyMesh> {
    let m = cube(n);
    let faces: Vec<Vec<u32>> = m
        .triangles
        .chunks(2)
        .map(|t| vec![t[0][0], t[0][1], t[0][2], t[1][2]])
        .collect();
    PolyMesh::new(m.positions, &faces)
}

/// A box with rounded edges and corners: the cube grid with `n` x `n` quads per side,
/// pushed onto the surface at distance `radius` from the inner box `[-1 + radius, 1 - radius]^3`.
/// The fillets meet the flat sides tangentially (no dihedral crease), as bevelled CAD does.
pub fn rounded_box(n: usize, radius: f32) -> TriMesh {
    let mut m = cube(n);
    let inner = 1.0 - radius;
    for p in &mut m.positions {
        let core = p.clamp(Vec3::splat(-inner), Vec3::splat(inner));
        let d = *p - core;
        *p = core + d.normalize_or_zero() * radius;
    }
    m
}

/// The unit sphere as an icosahedron subdivided `levels` times (20 * 4^levels triangles).
pub fn sphere(levels: usize) -> TriMesh {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut pos: Vec<Vec3> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|&p| Vec3::from_array(p).normalize())
    .collect();
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::with_capacity(tris.len() * 4);
        let mut midpoint = |a: u32, b: u32, pos: &mut Vec<Vec3>| -> u32 {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                pos.push(((pos[a as usize] + pos[b as usize]) * 0.5).normalize());
                pos.len() as u32 - 1
            })
        };
        for [a, b, c] in tris {
            let ab = midpoint(a, b, &mut pos);
            let bc = midpoint(b, c, &mut pos);
            let ca = midpoint(c, a, &mut pos);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    TriMesh {
        positions: pos,
        triangles: tris,
    }
}

/// A cylinder of radius 1 along z from -h/2 to h/2, `segments` around, `rings` along;
/// `capped` closes both ends with fans (sharp rims), otherwise the two rims are open boundaries.
pub fn cylinder(segments: usize, rings: usize, height: f32, capped: bool) -> TriMesh {
    let (s, r) = (segments.max(3), rings.max(1));
    let mut pos = Vec::new();
    let mut tris = Vec::new();
    for j in 0..=r {
        let z = -height / 2.0 + height * j as f32 / r as f32;
        for i in 0..s {
            let a = TAU * i as f32 / s as f32;
            pos.push(Vec3::new(a.cos(), a.sin(), z));
        }
    }
    let id = |i: usize, j: usize| (j * s + i % s) as u32;
    for j in 0..r {
        for i in 0..s {
            tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    if capped {
        let bottom = pos.len() as u32;
        pos.push(Vec3::new(0.0, 0.0, -height / 2.0));
        let top = pos.len() as u32;
        pos.push(Vec3::new(0.0, 0.0, height / 2.0));
        for i in 0..s {
            tris.push([bottom, id(i + 1, 0), id(i, 0)]);
            tris.push([top, id(i, r), id(i + 1, r)]);
        }
    }
    TriMesh {
        positions: pos,
        triangles: tris,
    }
}

/// A torus around z with tube centre radius `major` and tube radius `minor`, `nu` segments
/// around the axis and `nv` around the tube.
pub fn torus(major: f32, minor: f32, nu: usize, nv: usize) -> TriMesh {
    let (nu, nv) = (nu.max(3), nv.max(3));
    let mut pos = Vec::new();
    for i in 0..nu {
        let u = TAU * i as f32 / nu as f32;
        for j in 0..nv {
            let v = TAU * j as f32 / nv as f32;
            let r = major + minor * v.cos();
            pos.push(Vec3::new(r * u.cos(), r * u.sin(), minor * v.sin()));
        }
    }
    let id = |i: usize, j: usize| ((i % nu) * nv + j % nv) as u32;
    let mut tris = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    TriMesh {
        positions: pos,
        triangles: tris,
    }
}

/// An open square grid in the z = 0 plane, [-1, 1]^2, `n` x `n` quads (one open boundary).
pub fn plane(n: usize) -> TriMesh {
    let mut pos = Vec::new();
    let mut tris = Vec::new();
    let n = n.max(1);
    push_patch(
        &mut pos,
        &mut tris,
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::X * 2.0,
        Vec3::Y * 2.0,
        n,
    );
    welded(pos, tris)
}

/// `mesh` with every vertex moved by a random offset of at most `amplitude` along each axis,
/// reproducible for `seed` (a scan-like noisy variant).
pub fn jitter(mesh: &TriMesh, amplitude: f32, seed: u64) -> TriMesh {
    let mut rng = Rng::new(seed);
    let mut m = mesh.clone();
    for p in &mut m.positions {
        *p += Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * (2.0 * amplitude)
            - Vec3::splat(amplitude);
    }
    m
}

/// `b` translated by `offset` and appended to `a` as a separate component.
pub fn merge(a: &TriMesh, b: &TriMesh, offset: Vec3) -> TriMesh {
    let base = a.positions.len() as u32;
    let mut m = a.clone();
    m.positions.extend(b.positions.iter().map(|p| *p + offset));
    m.triangles
        .extend(b.triangles.iter().map(|t| t.map(|v| v + base)));
    m
}

/// A cube of `n` x `n` quads per side with one extra triangle ("fin") on one of its edges,
/// so that edge has three incident faces: the canonical non-manifold case.
pub fn cube_with_fin(n: usize) -> TriMesh {
    let mut m = cube(n);
    let a = m
        .positions
        .iter()
        .position(|p| *p == Vec3::new(1.0, 1.0, 1.0));
    let step = 2.0 / n.max(1) as f32;
    let b = m
        .positions
        .iter()
        .position(|p| p.distance(Vec3::new(1.0, 1.0, 1.0 - step)) < 1e-5);
    if let (Some(a), Some(b)) = (a, b) {
        m.positions.push(Vec3::new(1.7, 1.7, 1.0 - step * 0.5));
        let c = m.positions.len() as u32 - 1;
        m.triangles.push([a as u32, b as u32, c]);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Topology;

    fn euler(m: &TriMesh) -> i64 {
        let t = Topology::new(m);
        m.vertex_count() as i64 - t.edge_count() as i64 + m.triangle_count() as i64
    }

    #[test]
    fn closed_shapes_have_expected_euler_characteristic() {
        assert_eq!(euler(&cube(4)), 2);
        assert_eq!(euler(&sphere(2)), 2);
        assert_eq!(euler(&cylinder(16, 3, 2.0, true)), 2);
        assert_eq!(euler(&torus(1.0, 0.3, 24, 12)), 0);
        assert_eq!(euler(&rounded_box(6, 0.2)), 2);
        for m in [
            cube(3),
            sphere(1),
            torus(1.0, 0.3, 12, 8),
            cylinder(8, 2, 1.0, true),
        ] {
            assert_eq!(Topology::new(&m).edge_kind_counts(), (0, 0));
            assert!(m.area() > 0.0);
        }
    }

    #[test]
    fn outward_orientation() {
        for m in [
            cube(2),
            sphere(1),
            cylinder(12, 2, 1.0, true),
            torus(1.0, 0.3, 12, 8),
        ] {
            let c = m.aabb().unwrap().center();
            let flux: f64 = (0..m.triangle_count())
                .map(|f| m.face_area_vector(f).dot((m.face_center(f) - c).as_dvec3()))
                .sum();
            assert!(flux > 0.0);
        }
    }

    #[test]
    fn special_cases() {
        let open = cylinder(8, 2, 1.0, false);
        assert_eq!(Topology::new(&open).edge_kind_counts().0, 16);
        assert_eq!(Topology::new(&plane(3)).edge_kind_counts().0, 12);
        assert_eq!(Topology::new(&cube_with_fin(2)).edge_kind_counts(), (2, 1));
        let two = merge(&cube(1), &sphere(0), Vec3::splat(4.0));
        assert_eq!(Topology::new(&two).component_count, 2);
        assert_ne!(jitter(&cube(1), 0.01, 1), cube(1));
        assert_eq!(jitter(&cube(1), 0.01, 1), jitter(&cube(1), 0.01, 1));
    }
}
