//! Distance from each face to the salient edges Γ and the cross-field loss weight of
//! TopGen eq. 11, D_p = 1 − exp(−ρ·d(p, Γ)), ρ = 10 (after NeurCross).
//!
//! The paper asks for the geodesic distance from the face query point (barycenter) to Γ.
//! It is approximated along the surface by Dijkstra on the face adjacency graph: faces
//! touching a Γ edge start at the Euclidean distance from their barycenter to that edge
//! segment, and a step to a face sharing an edge (manifold or not) costs the distance
//! between the two barycenters. That over-estimates the true geodesic by the zig-zag of
//! the dual graph (a few percent on regular meshes), never crosses gaps in space, and is
//! measured on the unit-diagonal normalized mesh (DESIGN.md metrics convention).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use glam::DVec3;

use crate::error::{Error, Result};
use crate::mesh::{Topology, TriMesh};

/// ρ of TopGen eq. 11.
pub const RHO_FEATURE: f32 = 10.0;

/// The approximate geodesic distance from each face's barycenter to the nearest edge
/// marked in `gamma` (one bool per topology edge), in units of the mesh's bounding-box
/// diagonal. Faces in components without any Γ edge get `f32::INFINITY`.
pub fn distance_to_lines(mesh: &TriMesh, topo: &Topology, gamma: &[bool]) -> Result<Vec<f32>> {
    let nf = mesh.triangle_count();
    if gamma.len() != topo.edge_count() || topo.face_edges.len() != nf {
        return Err(Error::InvalidOption(format!(
            "salient-edge mask has {} entries for {} edges ({} faces, {} in the topology)",
            gamma.len(),
            topo.edge_count(),
            nf,
            topo.face_edges.len()
        )));
    }
    let diagonal = mesh.aabb().map_or(1.0, |b| b.diagonal() as f64);
    let scale = if diagonal > 0.0 { 1.0 / diagonal } else { 1.0 };
    let centers: Vec<DVec3> = (0..nf).map(|f| mesh.face_center(f).as_dvec3()).collect();
    let mut dist = vec![f64::INFINITY; nf];
    let mut heap = BinaryHeap::new();
    for (e, _) in gamma.iter().enumerate().filter(|(_, &g)| g) {
        let [a, b] = topo.edges[e];
        let (pa, pb) = (
            mesh.positions[a as usize].as_dvec3(),
            mesh.positions[b as usize].as_dvec3(),
        );
        for &f in topo.edge_faces(e) {
            let d = point_segment_distance(centers[f as usize], pa, pb) * scale;
            if d < dist[f as usize] {
                dist[f as usize] = d;
                heap.push(Reverse((d.to_bits(), f)));
            }
        }
    }
    // Non-negative f64 bit patterns order like the values, so the heap pops the nearest.
    while let Some(Reverse((bits, f))) = heap.pop() {
        let d = f64::from_bits(bits);
        let f = f as usize;
        if d > dist[f] {
            continue;
        }
        for &e in &topo.face_edges[f] {
            for &g in topo.edge_faces(e as usize) {
                let g = g as usize;
                let nd = d + centers[f].distance(centers[g]) * scale;
                if nd < dist[g] {
                    dist[g] = nd;
                    heap.push(Reverse((nd.to_bits(), g as u32)));
                }
            }
        }
    }
    Ok(dist.into_iter().map(|d| d as f32).collect())
}

/// The loss weight D_p = 1 − exp(−ρ·d) of TopGen eq. 11 for each distance (infinite
/// distance gives 1, negative or NaN distances count as 0).
pub fn loss_weights(distances: &[f32], rho: f32) -> Vec<f32> {
    distances
        .iter()
        .map(|&d| {
            let d = if d.is_nan() { 0.0 } else { d.max(0.0) };
            1.0 - (-rho * d).exp()
        })
        .collect()
}

/// Euclidean distance from `p` to the segment `a`–`b` (a point when they coincide).
fn point_segment_distance(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + ab * t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    #[test]
    fn distance_on_a_plane_grows_from_the_boundary() {
        let m = shapes::plane(20);
        let t = Topology::new(&m);
        let gamma: Vec<bool> = (0..t.edge_count())
            .map(|e| t.edge_faces(e).len() == 1)
            .collect();
        let d = distance_to_lines(&m, &t, &gamma).unwrap();
        let diag = 8f32.sqrt();
        for (f, &df) in d.iter().enumerate() {
            let c = m.face_center(f);
            let exact = (1.0 - c.x.abs()).min(1.0 - c.y.abs()) / diag;
            assert!(
                df >= exact - 1e-6 && df <= exact * 1.3 + 1e-6,
                "{df} vs {exact}"
            );
        }
        let w = loss_weights(&d, RHO_FEATURE);
        assert!(w.iter().all(|x| (0.0..1.0).contains(x)));
        assert_eq!(
            loss_weights(&[f32::INFINITY, f32::NAN, 0.0], 10.0),
            vec![1.0, 0.0, 0.0]
        );
    }

    #[test]
    fn no_lines_means_infinite_distance() {
        let m = shapes::sphere(1);
        let t = Topology::new(&m);
        let d = distance_to_lines(&m, &t, &vec![false; t.edge_count()]).unwrap();
        assert!(d.iter().all(|x| x.is_infinite()));
        assert!(distance_to_lines(&m, &t, &[true]).is_err());
    }
}
