//! The network's proxy of a dense mesh (issue 4's time target). The network decodes one
//! query per edge and one per face (TopGen Section 4.2), so its time grows with the input's
//! triangles, while the quads its lines guide are far fewer. A mesh with many times the
//! triangles that the output's density needs is read by the network as a coarser copy:
//! half-edge collapses, shortest edge first ([`crate::remesh::density::collapse`], the
//! fallback's decimation), so every proxy vertex is an input vertex, the proxy lies on the
//! input surface and its triangles are of about one size; creases (Γ of Section 4.1) only
//! shorten along themselves, and boundary, non-manifold and inconsistently oriented parts
//! never move. A proxy edge's line probability is carried back to the input edges of the
//! shortest path between its two ends.
//!
//! The network's face field is not carried back: on a proxy it is noisier than on the
//! input (a 99,856-triangle torus at 10,000 quads: 26 irregular vertices with the proxy's
//! field, nearest face turned into each input face's frame, as the field's soft target; 0
//! without it, as with the network on the input), so the field of a proxied mesh follows
//! its lines and curvature alone.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap, HashSet};

use crate::mesh::{EdgeKind, Topology, TriMesh};
use crate::remesh::hierarchy::Constraint;
use crate::remesh::{density, par};
use crate::sample::salient_edges;

/// Proxy triangles per quad of the output: at 2.5 a uniform proxy's edges are about as
/// long as the output's quad edges, so every line the quads can follow is an edge chain of
/// it.
pub const TRIANGLES_PER_QUAD: f64 = 2.5;

/// The fewest triangles a proxy has: the network's encoder samples the surface at a fixed
/// size anyway, and below this the whole network takes well under half a second.
pub const MIN_TRIANGLES: usize = 10_000;

/// How many times a proxy's triangles a mesh must have to be read through one. With fewer,
/// the network's saving (under 60%) is not worth the risk that it reads the proxy's
/// tessellation differently: the Stanford bunny that pymeshlab ships (56,172 triangles) at
/// 10,000 quads, through a proxy of 25,000, got 512 line edges instead of 214 and its piece
/// fell back (CD 1.98 instead of 0.015).
pub const MIN_REDUCTION: f64 = 2.5;

/// The longest edge a proxy's collapse may leave, over the edge of equilateral triangles of
/// the proxy's count on the mesh's area. Without it, shortest-edge collapses leave long
/// slivers across curved blends, where the network then sees lines (a 27,648-triangle
/// rounded box at 5,000 quads: 41 irregular vertices instead of 8; at 2.0, 8 but CD 0.062
/// instead of 0.012; at 1.5 the collapses stop early, at 17,230 triangles).
const LONGEST_EDGE: f64 = 1.75;

/// Longest path, relative to the straight distance between a proxy edge's ends, searched for
/// on the input (a proxy edge spans a few input edges; its path is never much longer).
const PATH_STRETCH: f32 = 4.0;

/// Most input vertices one path search settles before it gives up.
const PATH_VISITS: usize = 4096;

/// A coarser copy of a mesh that the network reads instead of it.
#[derive(Debug, Clone)]
pub struct Proxy {
    /// The proxy's triangles, on input vertices (with their input positions).
    pub mesh: TriMesh,
    /// Its edges.
    pub topology: Topology,
    /// The input vertex of each proxy vertex.
    pub sources: Vec<u32>,
}

impl Proxy {
    /// The proxy's triangle count for a mesh of `triangles` remeshed to `target_quads`
    /// quads, or `None` when the mesh is read as it is (fewer than [`MIN_REDUCTION`] times
    /// that count).
    pub fn triangles_for(triangles: usize, target_quads: f64) -> Option<usize> {
        let wanted = (TRIANGLES_PER_QUAD * target_quads).ceil();
        let wanted = if wanted.is_finite() {
            (wanted as usize).max(MIN_TRIANGLES)
        } else {
            usize::MAX
        };
        (triangles as f64 >= MIN_REDUCTION * wanted as f64).then_some(wanted)
    }

    /// The network's proxy of `mesh` (with `topo`, its topology) for an output of
    /// `target_quads` quads, keeping the salient edges at dihedral angle `tau` (TopGen
    /// Section 4.1's Γ: a crease vertex only slides along its crease, crease corners and
    /// ends stay): `None` when the mesh is read as it is, also when the collapses stop
    /// before they save [`MIN_REDUCTION`] (a mesh that is mostly creases, boundary or
    /// non-manifold). Deterministic.
    pub fn of(mesh: &TriMesh, topo: &Topology, target_quads: f64, tau: f32) -> Option<Proxy> {
        let wanted = Proxy::triangles_for(mesh.triangle_count(), target_quads)?;
        let (creases, constraints) = movable(mesh, topo, tau);
        let (collapsed, sources) = density::collapse(
            mesh,
            &creases,
            &constraints,
            wanted,
            density::Cost::Length {
                longest: LONGEST_EDGE * nominal_edge(mesh.area(), wanted),
            },
            &|_| true,
        );
        let saved = mesh.triangle_count() as f64 / collapsed.mesh.triangle_count().max(1) as f64;
        if saved < MIN_REDUCTION {
            return None;
        }
        let topology = Topology::new(&collapsed.mesh);
        Some(Proxy {
            mesh: collapsed.mesh,
            topology,
            sources,
        })
    }

    /// The proxy's edges as pairs of input vertices (each proxy vertex is one), in the
    /// order of its topology's edges.
    pub fn input_edges(&self) -> Vec<[u32; 2]> {
        self.topology
            .edges
            .iter()
            .map(|&[a, b]| [self.sources[a as usize], self.sources[b as usize]])
            .collect()
    }
}

/// The input's per-edge line probabilities from `probabilities` of a proxy's edges, given
/// by their ends as input vertices ([`Proxy::input_edges`]): each input edge on the
/// shortest input path between a proxy edge's ends takes the largest probability of the
/// proxy edges whose path it is on, every other input edge 0 (the network saw no edge
/// there). Each path's search is bounded ([`PATH_VISITS`]), whatever the pairs.
pub fn carried_back(
    mesh: &TriMesh,
    topo: &Topology,
    proxy_edges: &[[u32; 2]],
    probabilities: &[f32],
) -> Vec<f32> {
    let paths = par::map(proxy_edges.len(), |e| {
        let [a, b] = proxy_edges[e];
        shortest_path(mesh, topo, a, b)
    });
    let mut out = vec![0.0f32; topo.edge_count()];
    for (path, &p) in paths.iter().zip(probabilities) {
        for &e in path {
            out[e as usize] = out[e as usize].max(p);
        }
    }
    out
}

/// The edge of `triangles` equilateral triangles covering `area`.
fn nominal_edge(area: f64, triangles: usize) -> f64 {
    (4.0 * area / (3f64.sqrt() * triangles.max(1) as f64)).sqrt()
}

/// The creases (the manifold edges at dihedral angle `tau` or more, as sorted vertex pairs)
/// and the constraint of each input vertex for the proxy's collapses:
/// [`Constraint::Corner`] (never moves) on boundary, non-manifold and inconsistently
/// oriented edges, at vertices whose faces are not one fan and where other than two creases
/// meet; [`Constraint::Line`] (slides along a crease) on two creases; free elsewhere.
fn movable(mesh: &TriMesh, topo: &Topology, tau: f32) -> (HashSet<[u32; 2]>, Vec<Constraint>) {
    let salient = salient_edges(mesh, topo, tau);
    let mut creases = HashSet::new();
    let mut crease_ends: Vec<Vec<u32>> = vec![Vec::new(); mesh.vertex_count()];
    for (e, &sharp) in salient.iter().enumerate() {
        if sharp && topo.edge_kind(e) == EdgeKind::Manifold {
            let [a, b] = topo.edges[e];
            creases.insert([a, b]);
            crease_ends[a as usize].push(b);
            crease_ends[b as usize].push(a);
        }
    }
    let mut fixed = vec![false; mesh.vertex_count()];
    for e in 0..topo.edge_count() {
        if !topo.is_oriented(mesh, e) {
            for v in topo.edges[e] {
                fixed[v as usize] = true;
            }
        }
    }
    let at = |v: u32| mesh.positions[v as usize];
    let constraints = (0..mesh.vertex_count())
        .map(|v| match crease_ends[v].as_slice() {
            _ if fixed[v] || !one_fan(topo, v) => Constraint::Corner,
            [] => Constraint::Free,
            &[a, b] => Constraint::Line((at(b) - at(a)).normalize_or_zero()),
            _ => Constraint::Corner,
        })
        .collect();
    (creases, constraints)
}

/// Whether the faces around vertex `v` are one fan: each reaches the others across the
/// edges at `v`.
fn one_fan(topo: &Topology, v: usize) -> bool {
    let faces = topo.vertex_faces(v);
    let Some(&first) = faces.first() else {
        return true;
    };
    let mut seen = vec![first];
    let mut stack = vec![first];
    while let Some(f) = stack.pop() {
        for &e in &topo.face_edges[f as usize] {
            if !topo.edges[e as usize].contains(&(v as u32)) {
                continue;
            }
            for &g in topo.edge_faces(e as usize) {
                if !seen.contains(&g) {
                    seen.push(g);
                    stack.push(g);
                }
            }
        }
    }
    seen.len() == faces.len()
}

/// The edges of the shortest path along `mesh`'s edges from vertex `from` to `to` (A* with
/// the straight distance as its estimate; ties by vertex index), or none when it is longer
/// than [`PATH_STRETCH`] times that distance or takes more than [`PATH_VISITS`] vertices.
fn shortest_path(mesh: &TriMesh, topo: &Topology, from: u32, to: u32) -> Vec<u32> {
    if let Some(e) = topo.find_edge(from, to) {
        return vec![e];
    }
    let at = |v: u32| mesh.positions[v as usize];
    let goal = at(to);
    let limit = PATH_STRETCH * at(from).distance(goal);
    // Per reached vertex: its distance from `from` and the edge it was reached by.
    let mut reached: HashMap<u32, (f32, u32)> = HashMap::from([(from, (0.0, u32::MAX))]);
    let mut heap = BinaryHeap::from([Reverse((at(from).distance(goal).to_bits(), from))]);
    let mut settled = 0;
    while let Some(Reverse((_, v))) = heap.pop() {
        if v == to {
            let mut path = Vec::new();
            let mut w = to;
            while w != from {
                let e = reached[&w].1;
                path.push(e);
                let [a, b] = topo.edges[e as usize];
                w = if a == w { b } else { a };
            }
            path.reverse();
            return path;
        }
        settled += 1;
        if settled > PATH_VISITS {
            break;
        }
        let g = reached[&v].0;
        for &e in topo.vertex_edges(v as usize) {
            let [a, b] = topo.edges[e as usize];
            let w = if a == v { b } else { a };
            let d = g + at(v).distance(at(w));
            let estimate = d + at(w).distance(goal);
            if estimate > limit || reached.get(&w).is_some_and(|&(old, _)| old <= d) {
                continue;
            }
            reached.insert(w, (d, e));
            heap.push(Reverse((estimate.to_bits(), w)));
        }
    }
    Vec::new()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    /// The salient edges of `mesh` at 30 degrees as probabilities (1 on them, else 0).
    fn crease_probabilities(mesh: &TriMesh, topo: &Topology) -> Vec<f32> {
        salient_edges(mesh, topo, 30f32.to_radians())
            .iter()
            .map(|&s| f32::from(u8::from(s)))
            .collect()
    }

    #[test]
    fn a_dense_cube_is_read_through_a_closed_proxy_that_keeps_its_creases() {
        let mesh = shapes::cube(60);
        let topo = Topology::new(&mesh);
        assert_eq!(mesh.triangle_count(), 43_200);
        let proxy = Proxy::of(&mesh, &topo, 2000.0, 30f32.to_radians()).unwrap();
        let n = proxy.mesh.triangle_count();
        assert!((9_000..=MIN_TRIANGLES).contains(&n), "{n} triangles");
        for (v, &s) in proxy.sources.iter().enumerate() {
            assert_eq!(proxy.mesh.positions[v], mesh.positions[s as usize]);
        }
        assert_eq!(proxy.topology.edge_kind_counts(), (0, 0));
        assert_eq!(proxy.topology.component_count, 1);
        // The proxy's creases carried back are exactly the input's.
        let on_proxy = crease_probabilities(&proxy.mesh, &proxy.topology);
        assert!(on_proxy.iter().filter(|&&p| p == 1.0).count() < 12 * 60);
        let carried = carried_back(&mesh, &topo, &proxy.input_edges(), &on_proxy);
        assert_eq!(carried, crease_probabilities(&mesh, &topo));
    }

    #[test]
    fn a_smooth_mesh_gets_a_smooth_proxy_of_even_edges() {
        let mesh = shapes::rounded_box(48, 0.3);
        let topo = Topology::new(&mesh);
        let proxy = Proxy::of(&mesh, &topo, 2000.0, 30f32.to_radians()).unwrap();
        let longest = LONGEST_EDGE * nominal_edge(mesh.area(), MIN_TRIANGLES);
        for [a, b] in &proxy.topology.edges {
            let length =
                proxy.mesh.positions[*a as usize].distance(proxy.mesh.positions[*b as usize]);
            assert!(
                f64::from(length) <= longest * 1.0001,
                "{length} > {longest}"
            );
        }
        let creases = crease_probabilities(&proxy.mesh, &proxy.topology);
        assert_eq!(crease_probabilities(&mesh, &topo).iter().sum::<f32>(), 0.0);
        assert_eq!(
            creases.iter().sum::<f32>(),
            0.0,
            "the proxy has no creases either"
        );
    }

    #[test]
    fn boundary_and_non_manifold_vertices_stay_in_the_proxy() {
        let open = shapes::plane(120);
        let fin = shapes::cube_with_fin(60);
        for mesh in [open, fin] {
            let topo = Topology::new(&mesh);
            let proxy = Proxy::of(&mesh, &topo, 1000.0, 30f32.to_radians()).unwrap();
            assert!(proxy.mesh.triangle_count() <= MIN_TRIANGLES);
            assert_eq!(
                proxy.topology.edge_kind_counts(),
                topo.edge_kind_counts(),
                "boundary and non-manifold edges"
            );
            let kept: HashSet<u32> = proxy.sources.iter().copied().collect();
            for e in 0..topo.edge_count() {
                if topo.edge_kind(e) != EdgeKind::Manifold {
                    assert!(topo.edges[e].iter().all(|v| kept.contains(v)), "edge {e}");
                }
            }
        }
    }

    #[test]
    fn a_mesh_that_cannot_shrink_enough_is_read_as_it_is() {
        // A fine grid of triangle strips: almost every vertex is on the boundary.
        let strips: Vec<TriMesh> = (0..400).map(|_| shapes::plane(1)).collect();
        let mut mesh = shapes::plane(1);
        for (k, s) in strips.iter().enumerate() {
            mesh = shapes::merge(&mesh, s, glam::Vec3::new(3.0 * k as f32, 0.0, 0.0));
        }
        let many = (0..40).fold(mesh.clone(), |m, k| {
            shapes::merge(&m, &mesh, glam::Vec3::new(0.0, 3.0 * k as f32 + 3.0, 0.0))
        });
        let topo = Topology::new(&many);
        assert!(many.triangle_count() >= 25_000);
        assert!(Proxy::of(&many, &topo, 100.0, 30f32.to_radians()).is_none());
    }

    #[test]
    fn small_meshes_are_read_as_they_are() {
        assert_eq!(Proxy::triangles_for(30_000, 5000.0), None);
        assert_eq!(Proxy::triangles_for(31_250, 5000.0), Some(12_500));
        assert_eq!(Proxy::triangles_for(24_000, 100.0), None);
        assert_eq!(Proxy::triangles_for(25_000, 100.0), Some(MIN_TRIANGLES));
        assert_eq!(Proxy::triangles_for(1_000_000, f64::INFINITY), None);
    }
}
