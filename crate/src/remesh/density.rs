//! The fallback's density (TopGen Section 4.3; issue 4: the face count lands within ±15% of
//! the target): a piece that the field pipeline cannot remesh is split into quads, three per
//! triangle and four per pair of triangles merged into a quad ([`super::pairing`]), so its
//! quad count follows its triangle count whatever the target. Before the split, the piece's
//! triangles are brought to the count whose split lands near its target quad count:
//! fewer by half-edge collapses (a vertex merged into a neighbour, which keeps its position,
//! so every vertex stays an input vertex), more by splitting long edges ([`refine`]).
//!
//! A collapse is refused when it would break the manifold (the link condition, a repeated
//! face), move a vertex off its structure line (a line vertex only slides along a line edge,
//! corners and open-boundary ends never move), turn a triangle by more than [`MAX_TURN`] or
//! leave a sliver; the cheapest collapse by its quadric error (Garland and Heckbert 1997)
//! goes first, ties by vertex index, so the result is deterministic.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashSet};

use glam::{DVec3, Vec3};

use super::hierarchy::Constraint;
use super::refine;
use crate::mesh::collapse::{ring, Quadric};
use crate::mesh::TriMesh;

/// Most turn of a triangle's normal in one collapse (cosine): 40 degrees.
const MAX_TURN: f64 = 0.766;

/// Smallest angle (radians) of a triangle that a collapse may leave (about 3 degrees), unless
/// the triangle already had a smaller one.
const MIN_ANGLE: f64 = 0.05;

/// Relative count difference under which a piece is left as it is.
const TOLERANCE: f64 = 0.1;

/// A triangle mesh with its structure lines (sorted vertex pairs).
#[derive(Debug, Clone)]
pub struct Lined {
    /// The triangles.
    pub mesh: TriMesh,
    /// Line edges as sorted vertex pairs of `mesh`.
    pub lines: HashSet<[u32; 2]>,
}

/// `mesh` (an oriented manifold piece, possibly open; open-boundary edges must be among
/// `lines`) with about `target` triangles: collapsed when it has more, refined when it has
/// fewer, unchanged within [`TOLERANCE`]. `constraints` are the vertices' line constraints;
/// `keeps` says whether a triangle with these corners may stand after a collapse (the
/// caller's check against the input surface: a face turned over against the surface nearest
/// to it, as on a folded sheet where that is the other side).
pub fn to_triangle_count(
    mesh: &TriMesh,
    lines: &HashSet<[u32; 2]>,
    constraints: &[Constraint],
    target: usize,
    keeps: &dyn Fn([Vec3; 3]) -> bool,
) -> Lined {
    let target = target.max(1);
    let n = mesh.triangle_count();
    let off = n as f64 / target as f64 - 1.0;
    if off > TOLERANCE {
        collapse(mesh, lines, constraints, target, Cost::Quadric, keeps).0
    } else if off < -TOLERANCE {
        split(mesh, lines, target)
    } else {
        Lined {
            mesh: mesh.clone(),
            lines: lines.clone(),
        }
    }
}

/// The longest-edge bound whose refinement ([`refine::refine`]) gives the triangle count
/// nearest to `target`, found by bisection between the shortest and the longest edge.
fn split(mesh: &TriMesh, lines: &HashSet<[u32; 2]>, target: usize) -> Lined {
    let lengths: Vec<f32> = mesh
        .triangles
        .iter()
        .flat_map(|t| {
            (0..3).map(move |k| {
                mesh.positions[t[k] as usize].distance(mesh.positions[t[(k + 1) % 3] as usize])
            })
        })
        .collect();
    let (mut lo, mut hi) = lengths
        .iter()
        .fold((f32::INFINITY, 0.0f32), |(a, b), &l| (a.min(l), b.max(l)));
    let refined = |max_len: f32| {
        let mut positions = mesh.positions.clone();
        let mut triangles = mesh.triangles.clone();
        let mut lines = lines.clone();
        refine::refine(&mut positions, &mut triangles, &mut lines, max_len);
        Lined {
            mesh: TriMesh {
                positions,
                triangles,
            },
            lines,
        }
    };
    let mut best = Lined {
        mesh: mesh.clone(),
        lines: lines.clone(),
    };
    if !(lo > 0.0 && hi.is_finite()) {
        return best;
    }
    lo *= 0.5;
    let miss = |l: &Lined| l.mesh.triangle_count().abs_diff(target);
    for _ in 0..16 {
        let mid = 0.5 * (lo + hi);
        let r = refined(mid);
        let count = r.mesh.triangle_count();
        if miss(&r) < miss(&best) {
            best = r;
        }
        if count > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    best
}

/// How a vertex may move in a collapse.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Mobility {
    /// Into any neighbour.
    Free,
    /// Only along one of its line edges.
    AlongLine,
    /// Never.
    Fixed,
}

/// Which collapse goes first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cost {
    /// The least quadric error of the merged vertex (Garland and Heckbert 1997): the shape
    /// kept at any density, triangles large where it is flat.
    Quadric,
    /// The shortest edge, and no collapse that leaves an edge longer than `longest`:
    /// triangles of about one size and shape, the look of the meshes the network reads best
    /// ([`crate::proxy`]).
    Length {
        /// The longest edge a collapse may leave.
        longest: f64,
    },
}

/// Half-edge collapses, cheapest by `cost` first, until `target` triangles remain or none is
/// allowed, with the input vertex of each vertex of the result (every vertex stays an input
/// vertex). Vertices whose constraint is [`Constraint::Corner`] never move, nor do
/// open-boundary ones; `mesh` must be manifold and oriented where the other vertices are.
pub fn collapse(
    mesh: &TriMesh,
    lines: &HashSet<[u32; 2]>,
    constraints: &[Constraint],
    target: usize,
    cost: Cost,
    keeps: &dyn Fn([Vec3; 3]) -> bool,
) -> (Lined, Vec<u32>) {
    let pos: Vec<DVec3> = mesh.positions.iter().map(|p| p.as_dvec3()).collect();
    let nv = pos.len();
    let mut tris = mesh.triangles.clone();
    let mut lines = lines.clone();
    let mut alive = vec![true; tris.len()];
    let mut faces_of: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for (f, t) in tris.iter().enumerate() {
        for &v in t {
            faces_of[v as usize].push(f as u32);
        }
    }
    // Every face's edges, sorted: an edge that appears once is on the open boundary.
    let mut edges: Vec<[u32; 2]> = tris
        .iter()
        .flat_map(|t| (0..3).map(move |k| sorted_pair(t[k], t[(k + 1) % 3])))
        .collect();
    edges.sort_unstable();
    let mut on_boundary = vec![false; nv];
    for run in edges.chunk_by(|a, b| a == b) {
        if let [[a, b]] = run {
            on_boundary[*a as usize] = true;
            on_boundary[*b as usize] = true;
        }
    }
    edges.dedup();
    let mobility: Vec<Mobility> = (0..nv)
        .map(|v| match constraints.get(v) {
            Some(Constraint::Free) if !on_boundary[v] => Mobility::Free,
            Some(Constraint::Line(_)) => Mobility::AlongLine,
            _ => Mobility::Fixed,
        })
        .collect();
    let mut q = vec![Quadric::default(); nv];
    for t in &tris {
        let [a, b, c] = t.map(|v| pos[v as usize]);
        let n = (b - a).cross(c - a);
        let area = n.length();
        if area > 0.0 {
            let plane = Quadric::plane(n / area, a, area);
            for &v in t {
                q[v as usize] = q[v as usize].add(&plane);
            }
        }
    }
    let mut version = vec![0u32; nv];
    // The heap entry of collapsing `u` into `v`, where `u` may move there.
    let entry = |q: &[Quadric], version: &[u32], lines: &HashSet<[u32; 2]>, u: u32, v: u32| {
        let ok = match mobility[u as usize] {
            Mobility::Free => true,
            Mobility::AlongLine => lines.contains(&sorted_pair(u, v)),
            Mobility::Fixed => false,
        };
        ok.then(|| {
            let cost = match cost {
                Cost::Quadric => q[u as usize].error(pos[v as usize]),
                Cost::Length { .. } => pos[u as usize].distance_squared(pos[v as usize]),
            };
            Reverse((
                cost.to_bits(),
                u,
                v,
                version[u as usize],
                version[v as usize],
            ))
        })
    };
    // Each edge once, both ways, heapified at once: the entries are totally ordered, so
    // the pops come in the same order as after pushes one by one.
    let first: Vec<_> = edges
        .iter()
        .flat_map(|&[a, b]| {
            [
                entry(&q, &version, &lines, a, b),
                entry(&q, &version, &lines, b, a),
            ]
        })
        .flatten()
        .collect();
    let mut heap = BinaryHeap::from(first);
    // Buffers of each collapse's tests, reused.
    let (mut shared, mut common, mut opposite) = (Vec::new(), Vec::new(), Vec::new());
    let (mut ru, mut rv, mut keys_of_v, mut along) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut count = tris.len();
    while count > target {
        let Some(Reverse((_, u, v, vu, vv))) = heap.pop() else {
            break;
        };
        let (uu, vi) = (u as usize, v as usize);
        if version[uu] != vu || version[vi] != vv || faces_of[uu].is_empty() {
            continue;
        }
        shared.clear();
        shared.extend(
            faces_of[uu]
                .iter()
                .copied()
                .filter(|f| faces_of[vi].contains(f)),
        );
        let expected = if on_boundary[uu] && on_boundary[vi] {
            1
        } else {
            2
        };
        if shared.len() != expected {
            continue;
        }
        // The link condition: the common neighbours of u and v are exactly the opposite
        // vertices of their shared faces.
        ring(&faces_of, &tris, uu, &mut ru);
        ring(&faces_of, &tris, vi, &mut rv);
        common.clear();
        common.extend(ru.iter().copied().filter(|w| rv.binary_search(w).is_ok()));
        opposite.clear();
        opposite.extend(
            shared
                .iter()
                .flat_map(|&f| tris[f as usize])
                .filter(|&w| w != u && w != v),
        );
        opposite.sort_unstable();
        if common != opposite {
            continue;
        }
        if let Cost::Length { longest } = cost {
            if ru
                .iter()
                .any(|&w| w != v && pos[vi].distance_squared(pos[w as usize]) > longest * longest)
            {
                continue;
            }
        }
        keys_of_v.clear();
        keys_of_v.extend(faces_of[vi].iter().map(|&f| sorted(tris[f as usize])));
        let valid = faces_of[uu].iter().all(|&f| {
            if shared.contains(&f) {
                return true;
            }
            let t = tris[f as usize];
            let moved = t.map(|w| if w == u { v } else { w });
            if keys_of_v.contains(&sorted(moved)) {
                return false;
            }
            let old = t.map(|w| pos[w as usize]);
            let new = moved.map(|w| pos[w as usize]);
            let n0 = (old[1] - old[0]).cross(old[2] - old[0]).normalize_or_zero();
            let n1 = (new[1] - new[0]).cross(new[2] - new[0]).normalize_or_zero();
            n0.dot(n1) > MAX_TURN
                && min_angle(new) > MIN_ANGLE.min(min_angle(old))
                && keeps(new.map(|p| p.as_vec3()))
        });
        if !valid {
            continue;
        }
        for &f in &shared {
            alive[f as usize] = false;
            count -= 1;
        }
        // A line vertex's two line edges become one.
        if mobility[uu] == Mobility::AlongLine {
            along.clear();
            along.extend(
                ru.iter()
                    .copied()
                    .filter(|&w| lines.contains(&sorted_pair(u, w))),
            );
            for &w in &along {
                lines.remove(&sorted_pair(u, w));
            }
            for &w in &along {
                if w != v {
                    lines.insert(sorted_pair(v, w));
                }
            }
        }
        let moved = std::mem::take(&mut faces_of[uu]);
        for f in moved {
            if !alive[f as usize] {
                continue;
            }
            for w in &mut tris[f as usize] {
                if *w == u {
                    *w = v;
                }
            }
            faces_of[vi].push(f);
        }
        for &w in ru.iter().chain(&rv) {
            faces_of[w as usize].retain(|f| alive[*f as usize]);
        }
        faces_of[vi].sort_unstable();
        faces_of[vi].dedup();
        q[vi] = q[vi].add(&q[uu]);
        version[uu] += 1;
        version[vi] += 1;
        ring(&faces_of, &tris, vi, &mut rv);
        for &w in &rv {
            heap.extend(entry(&q, &version, &lines, v, w));
            heap.extend(entry(&q, &version, &lines, w, v));
        }
    }
    let mut remap = vec![u32::MAX; nv];
    let mut positions = Vec::new();
    let mut origins = Vec::new();
    let mut triangles = Vec::with_capacity(count);
    for (f, t) in tris.iter().enumerate() {
        if !alive[f] {
            continue;
        }
        triangles.push(t.map(|v| {
            if remap[v as usize] == u32::MAX {
                remap[v as usize] = positions.len() as u32;
                positions.push(mesh.positions[v as usize]);
                origins.push(v);
            }
            remap[v as usize]
        }));
    }
    let lines = lines
        .into_iter()
        .filter_map(|[a, b]| {
            let (a, b) = (remap[a as usize], remap[b as usize]);
            (a != u32::MAX && b != u32::MAX).then(|| sorted_pair(a, b))
        })
        .collect();
    let lined = Lined {
        mesh: TriMesh {
            positions,
            triangles,
        },
        lines,
    };
    (lined, origins)
}

/// An edge's two vertices in ascending order.
fn sorted_pair(a: u32, b: u32) -> [u32; 2] {
    [a.min(b), a.max(b)]
}

/// A triangle's vertices in ascending order (a key for repeated faces).
fn sorted(mut t: [u32; 3]) -> [u32; 3] {
    t.sort_unstable();
    t
}

/// Smallest angle (radians) of a triangle; zero for a degenerate one.
fn min_angle(t: [DVec3; 3]) -> f64 {
    let angle = |p: DVec3, q: DVec3, r: DVec3| {
        let (a, b) = (q - p, r - p);
        if a.length_squared() == 0.0 || b.length_squared() == 0.0 {
            0.0
        } else {
            a.angle_between(b)
        }
    };
    angle(t[0], t[1], t[2])
        .min(angle(t[1], t[2], t[0]))
        .min(angle(t[2], t[0], t[1]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{shapes, Topology};

    fn free(m: &TriMesh) -> Vec<Constraint> {
        vec![Constraint::Free; m.vertex_count()]
    }

    fn euler(m: &TriMesh) -> i64 {
        let topo = Topology::new(m);
        m.vertex_count() as i64 - topo.edge_count() as i64 + m.triangle_count() as i64
    }

    #[test]
    fn a_sphere_collapses_to_the_count_and_stays_a_closed_sphere() {
        let m = shapes::sphere(3);
        let out = to_triangle_count(&m, &HashSet::new(), &free(&m), 100, &|_| true);
        let n = out.mesh.triangle_count();
        assert!((90..=110).contains(&n), "{n} triangles");
        assert_eq!(euler(&out.mesh), 2);
        let topo = Topology::new(&out.mesh);
        assert!((0..topo.edge_count()).all(|e| topo.edge_faces(e).len() == 2));
        // Every kept vertex is an input vertex.
        let input: HashSet<[u32; 3]> = m
            .positions
            .iter()
            .map(|p| p.to_array().map(f32::to_bits))
            .collect();
        assert!(out
            .mesh
            .positions
            .iter()
            .all(|p| input.contains(&p.to_array().map(f32::to_bits))));
    }

    #[test]
    fn a_coarse_mesh_is_refined_to_the_count() {
        let m = shapes::cube(1);
        let out = to_triangle_count(&m, &HashSet::new(), &free(&m), 120, &|_| true);
        let n = out.mesh.triangle_count() as i64;
        assert!((n - 120).abs() <= 40, "{n} triangles");
        assert_eq!(euler(&out.mesh), 2);
    }

    #[test]
    fn corners_do_not_move() {
        let m = shapes::sphere(2);
        let mut cons = free(&m);
        cons[0] = Constraint::Corner;
        let out = to_triangle_count(&m, &HashSet::new(), &cons, 40, &|_| true);
        assert!(out.mesh.positions.contains(&m.positions[0]));
    }
}
