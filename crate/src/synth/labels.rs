//! Label transfer (issue 6 item 1): from the exact structure curves and cross-field of a
//! shape to the per-edge line flags and per-face directions of its tessellation, the
//! supervision of TopGen Sections 4.1-4.2.
//!
//! Lines: along each curve, waypoints about three edges apart snap to the nearest mesh
//! vertices near the curve (curve ends to the vertex nearest the end, so curves that meet
//! share it), and consecutive waypoints are joined by the cheapest path of mesh edges in a
//! corridor around the curve, an edge costing its length more the farther it strays from
//! the curve and the more it turns across it. On a grid whose lines follow the curve this
//! picks exactly those edges; on a marching mesh, where the curve is staircased, it picks
//! one connected chain. Open boundaries are lines by definition.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use glam::Vec3;

use super::shape::{tangent, Pose, Shape};
use crate::mesh::{EdgeKind, Topology, TriMesh};

/// Distance from `p` to polyline `curve` and the unit tangent of its nearest segment.
pub(crate) fn curve_distance(p: Vec3, curve: &[Vec3]) -> (f32, Vec3) {
    let mut best = (f32::MAX, Vec3::X);
    for w in curve.windows(2) {
        let ab = w[1] - w[0];
        let l2 = ab.length_squared();
        if l2 == 0.0 {
            continue;
        }
        let t = ((p - w[0]).dot(ab) / l2).clamp(0.0, 1.0);
        let d = (p - w[0] - ab * t).length();
        if d < best.0 {
            best = (d, ab / l2.sqrt());
        }
    }
    best
}

/// The longest edge at each vertex (the reach of the local mesh spacing).
pub(crate) fn vertex_spacing(mesh: &TriMesh, topo: &Topology) -> Vec<f32> {
    let mut s = vec![0f32; mesh.vertex_count()];
    for &[a, b] in &topo.edges {
        let l = mesh.positions[a as usize].distance(mesh.positions[b as usize]);
        s[a as usize] = s[a as usize].max(l);
        s[b as usize] = s[b as usize].max(l);
    }
    s
}

/// The median edge length at each vertex (the typical local spacing, robust to the long
/// edges of anisotropic triangles and the short ones of slivers).
fn vertex_median_spacing(mesh: &TriMesh, topo: &Topology) -> Vec<f32> {
    (0..mesh.vertex_count())
        .map(|v| {
            let mut l: Vec<f32> = topo
                .vertex_edges(v)
                .iter()
                .map(|&e| {
                    let [a, b] = topo.edges[e as usize];
                    mesh.positions[a as usize].distance(mesh.positions[b as usize])
                })
                .collect();
            l.sort_by(f32::total_cmp);
            l.get(l.len() / 2).copied().unwrap_or(0.0)
        })
        .collect()
}

/// The local spacings of a mesh: the longest and the median edge at each vertex.
struct Spacing {
    reach: Vec<f32>,
    typical: Vec<f32>,
}

/// One flag per edge of `topo`: true where the edge is on a structure line of `curves`
/// (polylines in the mesh's frame) or on an open boundary.
pub(crate) fn transfer(mesh: &TriMesh, topo: &Topology, curves: &[Vec<Vec3>]) -> Vec<bool> {
    let mut labels: Vec<bool> = (0..topo.edge_count())
        .map(|e| topo.edge_kind(e) == EdgeKind::Boundary)
        .collect();
    let spacing = Spacing {
        reach: vertex_spacing(mesh, topo),
        typical: vertex_median_spacing(mesh, topo),
    };
    let reach = spacing.reach.iter().copied().fold(0.0, f32::max) * 1.5;
    let mut search = PathSearch::new(mesh.vertex_count());
    for curve in curves.iter().filter(|c| c.len() >= 2) {
        label_curve(mesh, topo, &spacing, reach, curve, &mut labels, &mut search);
    }
    labels
}

/// Vertices near one curve: distance and curve tangent per vertex, `f32::MAX` when far.
struct Corridor {
    distance: Vec<f32>,
    tangent: Vec<Vec3>,
    members: Vec<u32>,
}

fn label_curve(
    mesh: &TriMesh,
    topo: &Topology,
    spacing: &Spacing,
    reach: f32,
    curve: &[Vec3],
    labels: &mut [bool],
    search: &mut PathSearch,
) {
    let (lo, hi) = curve.iter().fold((Vec3::MAX, Vec3::MIN), |(lo, hi), p| {
        (lo.min(*p), hi.max(*p))
    });
    let (lo, hi) = (lo - Vec3::splat(reach), hi + Vec3::splat(reach));
    let nv = mesh.vertex_count();
    let mut corridor = Corridor {
        distance: vec![f32::MAX; nv],
        tangent: vec![Vec3::ZERO; nv],
        members: Vec::new(),
    };
    for (v, p) in mesh.positions.iter().enumerate() {
        if p.cmpge(lo).all() && p.cmple(hi).all() {
            let (d, t) = curve_distance(*p, curve);
            if d < 1.5 * spacing.reach[v] {
                corridor.distance[v] = d;
                corridor.tangent[v] = t;
                corridor.members.push(v as u32);
            }
        }
    }
    if corridor.members.is_empty() {
        return;
    }
    let mut members_spacing: Vec<f32> = corridor
        .members
        .iter()
        .map(|&v| spacing.typical[v as usize])
        .collect();
    members_spacing.sort_by(f32::total_cmp);
    let step = 2.0 * members_spacing[members_spacing.len() / 2];
    // A closed curve needs waypoints on both sides, or its ends would be one vertex.
    let closed = curve[0].distance(curve[curve.len() - 1]) < 1e-3 * step;
    let waypoints = resample(curve, step, if closed { 6 } else { 1 });
    let last = waypoints.len() - 1;
    let mut previous: Option<u32> = None;
    for (i, q) in waypoints.iter().enumerate() {
        let end = i == 0 || i == last;
        let snapped = corridor
            .members
            .iter()
            .copied()
            .filter(|&v| mesh.positions[v as usize].distance(*q) < 1.5 * spacing.reach[v as usize])
            .min_by(|&a, &b| {
                let score = |v: u32| {
                    let d = mesh.positions[v as usize].distance(*q);
                    if end {
                        d
                    } else {
                        d + 2.0 * corridor.distance[v as usize]
                    }
                };
                score(a).total_cmp(&score(b))
            });
        let Some(v) = snapped else {
            continue;
        };
        if let Some(u) = previous.filter(|&u| u != v) {
            if let Some(path) = search.path(mesh, topo, spacing, &corridor, u, v) {
                for e in path {
                    labels[e as usize] = true;
                }
            }
        }
        previous = Some(v);
    }
}

/// Points along `curve` about `step` apart (evenly by arc length, at least `min_pieces`
/// pieces), its two ends included.
fn resample(curve: &[Vec3], step: f32, min_pieces: usize) -> Vec<Vec3> {
    let lengths: Vec<f32> = curve.windows(2).map(|w| w[0].distance(w[1])).collect();
    let total: f32 = lengths.iter().sum();
    let n = ((total / step.max(1e-12)).round() as usize).max(min_pieces);
    let mut out = Vec::with_capacity(n + 1);
    let (mut seg, mut start) = (0usize, 0.0f32);
    for i in 0..=n {
        let s = total * i as f32 / n as f32;
        while seg + 1 < lengths.len() && start + lengths[seg] < s {
            start += lengths[seg];
            seg += 1;
        }
        let t = if lengths[seg] > 0.0 {
            ((s - start) / lengths[seg]).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push(curve[seg].lerp(curve[seg + 1], t));
    }
    out
}

/// Dijkstra on mesh edges inside a corridor, with scratch arrays reused between calls.
struct PathSearch {
    cost: Vec<f32>,
    via: Vec<u32>,
    touched: Vec<u32>,
}

impl PathSearch {
    fn new(nv: usize) -> PathSearch {
        PathSearch {
            cost: vec![f32::MAX; nv],
            via: vec![u32::MAX; nv],
            touched: Vec::new(),
        }
    }

    /// The edges of the cheapest corridor path from `from` to `to`, if there is one.
    fn path(
        &mut self,
        mesh: &TriMesh,
        topo: &Topology,
        spacing: &Spacing,
        corridor: &Corridor,
        from: u32,
        to: u32,
    ) -> Option<Vec<u32>> {
        for &v in &self.touched {
            self.cost[v as usize] = f32::MAX;
            self.via[v as usize] = u32::MAX;
        }
        self.touched.clear();
        let mut heap = BinaryHeap::new();
        self.cost[from as usize] = 0.0;
        self.touched.push(from);
        heap.push(Reverse((0u32, from)));
        while let Some(Reverse((bits, v))) = heap.pop() {
            let c = f32::from_bits(bits);
            if c > self.cost[v as usize] {
                continue;
            }
            if v == to {
                break;
            }
            for &e in topo.vertex_edges(v as usize) {
                let [a, b] = topo.edges[e as usize];
                let w = if a == v { b } else { a };
                if corridor.distance[w as usize] == f32::MAX {
                    continue;
                }
                let (pv, pw) = (mesh.positions[v as usize], mesh.positions[w as usize]);
                let len = pv.distance(pw);
                let h = 0.5 * (spacing.typical[v as usize] + spacing.typical[w as usize]);
                let off = 0.5 * (corridor.distance[v as usize] + corridor.distance[w as usize])
                    / h.max(1e-12);
                let along = if len > 0.0 {
                    ((pw - pv) / len).dot(corridor.tangent[w as usize]).abs()
                } else {
                    1.0
                };
                let next = c + len * (1.0 + 4.0 * off * off + 2.0 * (1.0 - along));
                if next < self.cost[w as usize] {
                    if self.cost[w as usize] == f32::MAX {
                        self.touched.push(w);
                    }
                    self.cost[w as usize] = next;
                    self.via[w as usize] = e;
                    heap.push(Reverse((next.to_bits(), w)));
                }
            }
        }
        if self.cost[to as usize] == f32::MAX {
            return None;
        }
        let mut edges = Vec::new();
        let mut v = to;
        while v != from {
            let e = self.via[v as usize];
            edges.push(e);
            let [a, b] = topo.edges[e as usize];
            v = if a == v { b } else { a };
        }
        Some(edges)
    }
}

/// One direction of the exact cross-field per face of `mesh` (in the world frame of
/// `pose`): the shape's field at the face centre, projected onto the face plane, unit.
pub(crate) fn face_directions(mesh: &TriMesh, shape: &Shape, pose: &Pose) -> Vec<Vec3> {
    (0..mesh.triangle_count())
        .map(|f| {
            let n = mesh.face_normal(f);
            if n == Vec3::ZERO {
                return Vec3::X;
            }
            let c = mesh.face_center(f);
            let d = pose.rotate((shape.field)(pose.invert(c), pose.unrotate(n)));
            tangent(d, n).unwrap_or_else(|| n.any_orthonormal_vector())
        })
        .collect()
}
