//! Cleanup of a raw edge selection into structure lines (TopGen Section 4.3): bridging of
//! one-edge gaps, removal of short spurs and of short isolated pieces.

use glam::Vec3;

use super::graph::LineGraph;

/// Selects every unselected edge whose two vertices are both line ends (degree 1), so a
/// line broken by one missing edge is whole again. With `direction` (one cross-field
/// representative tangent per face) an edge is bridged only if, on one of its faces, it is
/// within `tolerance` radians of one of the cross's four directions (u, n × u and their
/// opposites); faces with a zero direction give no support. Edges are tried in index order.
pub(super) fn bridge_gaps(graph: &mut LineGraph, direction: Option<&[Vec3]>, tolerance: f32) {
    let cos = tolerance.cos();
    for e in 0..graph.mask.len() {
        let [a, b] = graph.topo.edges[e];
        if graph.mask[e] || a == b || graph.degree[a as usize] != 1 || graph.degree[b as usize] != 1
        {
            continue;
        }
        let aligned = direction.is_none_or(|dir| {
            let d = (graph.mesh.positions[b as usize] - graph.mesh.positions[a as usize])
                .normalize_or_zero();
            graph.topo.edge_faces(e).iter().any(|&f| {
                let u = dir[f as usize].normalize_or_zero();
                let v = graph.mesh.face_normal(f as usize).cross(u);
                u != Vec3::ZERO && d.dot(u).abs().max(d.dot(v).abs()) >= cos
            })
        });
        if aligned {
            graph.select(e);
        }
    }
}

/// Removes spurs (chains from a line end of degree 1 to a junction of degree ≥ 3) shorter
/// than `min_length`, repeatedly, until none is left.
pub(super) fn drop_spurs(graph: &mut LineGraph, min_length: f64) {
    loop {
        let spurs: Vec<Vec<u32>> = graph
            .chains()
            .into_iter()
            .filter(|c| {
                let (s, t) = (c.vertices[0], c.vertices[c.vertices.len() - 1]);
                let (ds, dt) = (graph.degree[s as usize], graph.degree[t as usize]);
                (ds == 1 && dt >= 3 || ds >= 3 && dt == 1)
                    && graph.chain_length(&c.edges) < min_length
            })
            .map(|c| c.edges)
            .collect();
        if spurs.is_empty() {
            return;
        }
        for e in spurs.into_iter().flatten() {
            graph.unselect(e as usize);
        }
    }
}

/// Removes every connected piece of the selection whose total length is below
/// `min_length`.
pub(super) fn drop_isolated(graph: &mut LineGraph, min_length: f64) {
    let n = graph.degree.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn root(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    let selected: Vec<usize> = (0..graph.mask.len()).filter(|&e| graph.mask[e]).collect();
    for &e in &selected {
        let [a, b] = graph.topo.edges[e];
        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
        parent[ra.max(rb) as usize] = ra.min(rb);
    }
    let mut total = vec![0f64; n];
    for &e in &selected {
        let r = root(&mut parent, graph.topo.edges[e][0]);
        total[r as usize] += graph.length(e);
    }
    for e in selected {
        if total[root(&mut parent, graph.topo.edges[e][0]) as usize] < min_length {
            graph.unselect(e);
        }
    }
}
