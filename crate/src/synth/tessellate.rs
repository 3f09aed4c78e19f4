//! Tessellating a posed shape the way real inputs look (issue 6 item 1): its parametric
//! grid, irregular (flipped and jittered) and anisotropic triangulations, marching
//! tetrahedra of its SDF at a random resolution and orientation, decimated marching meshes,
//! and small noise. Face counts are fitted to a target by adjusting the resolution.

use glam::Vec3;

use super::decimate::decimate;
use super::labels::{curve_distance, vertex_spacing};
use super::marching::marching_tetrahedra;
use super::shape::{Pose, Shape};
use super::{SynthOptions, Tessellation};
use crate::error::{Error, Result};
use crate::mesh::{shapes, EdgeKind, Topology, TriMesh};
use crate::rng::Rng;

/// The mesh of `shape` placed by `pose`, made as `tessellation` says, with about `target`
/// triangles (within the options' range).
pub(crate) fn tessellate(
    shape: &Shape,
    pose: &Pose,
    tessellation: Tessellation,
    target: usize,
    options: &SynthOptions,
    rng: &mut Rng,
) -> Result<TriMesh> {
    let world_sdf = |q: Vec3| (shape.sdf)(pose.invert(q)) * pose.scale();
    let bounds = pose.bounds(&shape.bounds);
    let diag = bounds.diagonal();
    let grid = |h: f32, stretch: f32| -> Option<TriMesh> {
        let g = shape.grid.as_ref()?;
        let mut m = g(h / pose.scale(), stretch);
        for p in &mut m.positions {
            *p = pose.apply(*p);
        }
        Some(m)
    };
    let marching =
        |cell: f32, stretch: Vec3| marching_tetrahedra(&world_sdf, &bounds, stretch * cell);
    let mesh = match tessellation {
        Tessellation::Clean => fit(|h| grid(h, 1.0), target, diag),
        Tessellation::Anisotropic => {
            let stretch = 3.0 + 3.0 * rng.next_f32();
            if shape.grid.is_some() {
                fit(|h| grid(h, stretch), target, diag)
            } else {
                let mut s = Vec3::ONE;
                s[rng.below(3)] = 1.8 + 1.2 * rng.next_f32();
                fit(|h| Some(marching(h, s)), target, diag)
            }
        }
        Tessellation::MarchingCubes => fit(|h| Some(marching(h, Vec3::ONE)), target, diag),
        Tessellation::Irregular => {
            let base = if shape.grid.is_some() {
                fit(|h| grid(h, 1.0), target, diag)
            } else {
                fit(|h| Some(marching(h, Vec3::ONE)), target, diag)
            };
            base.map(|m| irregular(m, shape, pose, rng))
        }
        Tessellation::Decimated => {
            let fine = (target as f32 * (2.5 + 1.5 * rng.next_f32())) as usize;
            fit(|h| Some(marching(h, Vec3::ONE)), fine, diag)
                .map(|m| decimate(&m, target.max(options.min_faces / 2)))
        }
    };
    let mesh = mesh.ok_or_else(|| {
        Error::InvalidOption(format!(
            "this shape has no parametric grid for the {} tessellation",
            tessellation.name()
        ))
    })?;
    if mesh.triangles.is_empty() {
        return Err(Error::InvalidMesh(
            "the synthetic shape produced no triangles".into(),
        ));
    }
    Ok(mesh)
}

/// The mesh of `make(h)` whose face count is nearest `target` over three resolutions,
/// each from the last count (faces grow as 1/h^2; one step changes h at most threefold).
fn fit(make: impl Fn(f32) -> Option<TriMesh>, target: usize, diag: f32) -> Option<TriMesh> {
    let mut h = diag / 25.0;
    let mut best: Option<TriMesh> = None;
    for _ in 0..3 {
        let m = make(h)?;
        let faces = m.triangle_count().max(1);
        let off = |m: &TriMesh| (m.triangle_count() as f32 / target as f32).ln().abs();
        h *= (faces as f32 / target as f32).sqrt().clamp(0.3, 3.0);
        let done = off(&m) < 0.2;
        if best.as_ref().is_none_or(|b| off(&m) < off(b)) {
            best = Some(m);
        }
        if done {
            break;
        }
    }
    best
}

/// `mesh` made irregular: vertices away from structure curves and boundaries jittered
/// along the surface (re-projected onto the SDF's zero set), then random edge flips between
/// nearly coplanar triangles that keep every triangle reasonably shaped.
fn irregular(mut mesh: TriMesh, shape: &Shape, pose: &Pose, rng: &mut Rng) -> TriMesh {
    let topo = Topology::new(&mesh);
    let spacing = vertex_spacing(&mesh, &topo);
    let curves: Vec<Vec<Vec3>> = shape
        .curves
        .iter()
        .map(|c| c.iter().map(|p| pose.apply(*p)).collect())
        .collect();
    let mut fixed = vec![false; mesh.vertex_count()];
    for (e, &[a, b]) in topo.edges.iter().enumerate() {
        if topo.edge_kind(e) != EdgeKind::Manifold {
            fixed[a as usize] = true;
            fixed[b as usize] = true;
        }
    }
    let normals = mesh.vertex_normals();
    let eps = 1e-4 * shape.bounds.diagonal();
    for v in 0..mesh.vertex_count() {
        let p = mesh.positions[v];
        let near = curves
            .iter()
            .any(|c| curve_distance(p, c).0 < 0.75 * spacing[v]);
        if fixed[v] || near || normals[v] == Vec3::ZERO {
            continue;
        }
        let u = normals[v].any_orthonormal_vector();
        let w = normals[v].cross(u);
        let a = std::f32::consts::TAU * rng.next_f32();
        let r = 0.2 * spacing[v] * rng.next_f32();
        let moved = p + (u * a.cos() + w * a.sin()) * r;
        mesh.positions[v] = pose.apply(shape.project(pose.invert(moved), eps));
    }
    for _ in 0..2 {
        flip_pass(&mut mesh, rng);
    }
    mesh
}

/// Smallest angle (radians) of the triangle `a`, `b`, `c`.
fn min_angle(a: Vec3, b: Vec3, c: Vec3) -> f32 {
    let angle = |p: Vec3, q: Vec3, r: Vec3| (q - p).angle_between(r - p);
    angle(a, b, c).min(angle(b, c, a)).min(angle(c, a, b))
}

/// One pass of random flips (each face at most once), see [`irregular`].
fn flip_pass(mesh: &mut TriMesh, rng: &mut Rng) {
    let topo = Topology::new(mesh);
    let mut touched = vec![false; mesh.triangle_count()];
    let mut added = std::collections::HashSet::new();
    for e in 0..topo.edge_count() {
        if rng.next_f32() > 0.35 {
            continue;
        }
        let &[f0, f1] = topo.edge_faces(e) else {
            continue;
        };
        let (f0, f1) = (f0 as usize, f1 as usize);
        if touched[f0] || touched[f1] {
            continue;
        }
        let [mut a, mut b] = topo.edges[e];
        let t0 = mesh.triangles[f0];
        let i = t0.iter().position(|&x| x == a).unwrap_or(0);
        if t0[(i + 1) % 3] != b {
            std::mem::swap(&mut a, &mut b);
        }
        let (Some(c), Some(d)) = (
            topo.opposite_vertex(mesh, f0, e),
            topo.opposite_vertex(mesh, f1, e),
        ) else {
            continue;
        };
        if c == d || topo.find_edge(c, d).is_some() || added.contains(&(c.min(d), c.max(d))) {
            continue;
        }
        let p = |v: u32| mesh.positions[v as usize];
        let (n0, n1) = (mesh.face_normal(f0), mesh.face_normal(f1));
        if n0.dot(n1) < 15f32.to_radians().cos() {
            continue;
        }
        let (new0, new1) = ([a, d, c], [d, b, c]);
        let normal = |t: [u32; 3]| (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0]));
        let ok = [new0, new1].iter().all(|t| {
            normal(*t).dot(n0 + n1) > 0.0
                && min_angle(p(t[0]), p(t[1]), p(t[2])) > 12f32.to_radians()
        });
        if !ok {
            continue;
        }
        mesh.triangles[f0] = new0;
        mesh.triangles[f1] = new1;
        touched[f0] = true;
        touched[f1] = true;
        added.insert((c.min(d), c.max(d)));
    }
}

/// `mesh` with every vertex moved by up to `noise` times its bounding-box diagonal along
/// each axis (uniform).
pub(crate) fn add_noise(mesh: &TriMesh, noise: f32, rng: &mut Rng) -> TriMesh {
    if noise <= 0.0 {
        return mesh.clone();
    }
    let diag = mesh.aabb().map_or(0.0, |b| b.diagonal());
    shapes::jitter(mesh, noise * diag, rng.next_u64())
}
