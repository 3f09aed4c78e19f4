//! The conformal lattice scale: a per-vertex factor on the lattice spacing that makes the
//! position field integrable for the given orientation field, so that it needs no position
//! singularities (the triangle and pentagon pairs that a uniform lattice of Instant Meshes,
//! Jakob et al. 2015 Section 4, leaves wherever the surface is curved: around a torus the
//! outer circle is twice the inner one, so a uniform lattice must insert or drop rows).
//!
//! A smooth cross-field is the frame of a conformal parametrisation with cone points at its
//! singularities; its log scale `u` solves the Poisson equation of conformal flattening,
//! `L u = K - sum of cone angles` (cotangent Laplacian `L`, angle defect `K` per vertex, +/- pi/2
//! at each orientation singularity; Ben-Chen et al. 2008, and the integrability of smoothest
//! fields, Knoppel et al. 2013); it is used where the field has no cones. The lattice spacing at a vertex is then `e^u` times the
//! uniform one, normalised so the face count stays the same (TopGen Section 4.3).

use std::f64::consts::{PI, TAU};

use glam::Vec3;

use super::hierarchy::{Constraint, Hierarchy};
use super::multigrid::Multigrid;
use crate::mesh::TriMesh;

/// Largest change of the spacing either way: near a cone the log scale grows without bound.
const MAX_FACTOR: f64 = 2.5;

/// Relative residual of the Poisson solve.
const TOLERANCE: f64 = 1e-5;

/// The rotation (0 to 3 quarter turns about `nb`) of b's cross that matches a best.
pub(super) fn rotation(qa: Vec3, qb: Vec3, nb: Vec3) -> i32 {
    let mut best = (0, f32::NEG_INFINITY);
    let mut r = qb;
    for k in 0..4 {
        let d = qa.dot(r);
        if d > best.1 {
            best = (k, d);
        }
        r = nb.cross(r);
    }
    best.0
}

/// The orientation-field index of each triangle in quarter turns (-1, 0, +1; +1 is a
/// valence-3 cone), 0 on triangles that touch a corner (a corner's cross means nothing).
pub fn triangle_indices(m: &TriMesh, q: &[Vec3], n: &[Vec3], cons: &[Constraint]) -> Vec<i32> {
    m.triangles
        .iter()
        .map(|t| {
            let v = t.map(|v| v as usize);
            if v.iter().any(|&i| cons[i] == Constraint::Corner) {
                return 0;
            }
            let s = rotation(q[v[0]], q[v[1]], n[v[1]])
                + rotation(q[v[1]], q[v[2]], n[v[2]])
                + rotation(q[v[2]], q[v[0]], n[v[0]]);
            match s.rem_euclid(4) {
                1 => 1,
                3 => -1,
                _ => 0,
            }
        })
        .collect()
}

/// The spacing factor per vertex of `m` for the orientation field `q` (normals `n`),
/// normalised to keep the area-weighted quad count; the Poisson equation is solved by
/// conjugate gradients preconditioned with a multigrid V-cycle on `hierarchy` (over the
/// vertices of `m`, [`Multigrid`]). `boundary` marks open-boundary vertices
/// (their source is the turning angle, so the lattice runs straight along them); corners
/// absorb their own angle defect.
///
/// Only a field without singularities on a piece without corners gets a varying factor (all
/// ones otherwise): then the conformal scale is that of a seamless flat parametrisation (a
/// torus of revolution), while next to a cone (a field singularity, or a corner whose angle
/// defect the lines do not take up exactly) the log scale is unbounded, and clamped it is no
/// longer integrable (on a sphere, a capped cylinder and a noisy cube it added position
/// singularities in our measurements).
pub fn lattice_factors(
    m: &TriMesh,
    hierarchy: &Hierarchy,
    q: &[Vec3],
    n: &[Vec3],
    cons: &[Constraint],
    boundary: &[bool],
) -> Vec<f32> {
    let nv = m.vertex_count();
    let indices = triangle_indices(m, q, n, cons);
    if indices.iter().any(|&i| i != 0) || cons.contains(&Constraint::Corner) {
        return vec![1.0; nv];
    }
    let mut angle = vec![0.0f64; nv];
    let mut area = vec![0.0f64; nv];
    let mut diag = vec![0.0f64; nv];
    let mut off: Vec<((u32, u32), f64)> = Vec::with_capacity(m.triangle_count() * 6);
    for t in &m.triangles {
        let p = t.map(|v| m.positions[v as usize].as_dvec3());
        let a = (p[1] - p[0]).cross(p[2] - p[0]).length() / 2.0;
        if a.is_nan() || a <= 1e-30 {
            continue;
        }
        for k in 0..3 {
            let (i, j, l) = (k, (k + 1) % 3, (k + 2) % 3);
            let (u, w) = (p[j] - p[i], p[l] - p[i]);
            let cos = u.dot(w);
            let sin = u.cross(w).length();
            angle[t[i] as usize] += sin.atan2(cos);
            area[t[i] as usize] += a / 3.0;
            // The angle at i weighs the opposite edge j-l.
            let cot = (cos / sin.max(1e-30)).clamp(-1e3, 1e3) / 2.0;
            let (vj, vl) = (t[j], t[l]);
            off.push(((vj, vl), cot));
            off.push(((vl, vj), cot));
            diag[vj as usize] += cot;
            diag[vl as usize] += cot;
        }
    }
    off.sort_unstable_by_key(|e| e.0);
    let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); nv];
    for ((a, b), w) in off {
        match rows[a as usize].last_mut() {
            Some((last, s)) if *last == b => *s += w,
            _ => rows[a as usize].push((b, w)),
        }
    }
    let mut rhs: Vec<f64> = (0..nv)
        .map(|v| match (cons[v], boundary[v]) {
            (Constraint::Corner, _) => 0.0,
            (_, true) => PI - angle[v],
            _ if area[v] > 0.0 => TAU - angle[v],
            _ => 0.0,
        })
        .collect();
    // The Poisson problem is solvable when the sources sum to zero (Gauss-Bonnet with the
    // cones): what the discretisation leaves over is spread by area.
    let total_area: f64 = area.iter().sum();
    if total_area.is_nan() || total_area <= 0.0 {
        return vec![1.0; nv];
    }
    let excess: f64 = rhs.iter().sum::<f64>() / total_area;
    for (r, a) in rhs.iter_mut().zip(&area) {
        *r -= excess * a;
    }
    // A small multiple of the vertex areas on the diagonal removes the constant null space.
    let eps = 1e-6 / (total_area / nv as f64).max(1e-30);
    for (d, a) in diag.iter_mut().zip(&area) {
        *d += eps * a;
    }
    let parents: Vec<&[u32]> = hierarchy.levels.iter().map(|l| &l.parent[..]).collect();
    let u = Multigrid::new(diag, &rows, &parents).solve(&rhs, TOLERANCE);
    let weighted: f64 = u
        .iter()
        .zip(&area)
        .map(|(u, a)| a * (-2.0 * u.clamp(-MAX_FACTOR.ln(), MAX_FACTOR.ln())).exp())
        .sum::<f64>()
        / total_area;
    let shift = 0.5 * weighted.ln();
    u.iter()
        .map(|u| (u.clamp(-MAX_FACTOR.ln(), MAX_FACTOR.ln()) + shift).exp() as f32)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    /// The remesher's hierarchy of `m` with normals `n`, every vertex free.
    fn free_hierarchy(m: &TriMesh, n: &[Vec3]) -> Hierarchy {
        Hierarchy::new(
            m.positions.clone(),
            n.to_vec(),
            vec![1.0; m.vertex_count()],
            vec![Constraint::Free; m.vertex_count()],
            &crate::mesh::Topology::new(m).edges,
        )
    }

    #[test]
    fn torus_spacing_grows_with_the_distance_from_the_axis() {
        let m = shapes::torus(1.0, 0.35, 64, 24);
        let n = m.vertex_normals();
        // The field along the major circles has no singularity.
        let q: Vec<Vec3> = m
            .positions
            .iter()
            .map(|p| Vec3::new(-p.y, p.x, 0.0).normalize())
            .collect();
        let cons = vec![Constraint::Free; m.vertex_count()];
        let boundary = vec![false; m.vertex_count()];
        assert!(triangle_indices(&m, &q, &n, &cons).iter().all(|&i| i == 0));
        let h = free_hierarchy(&m, &n);
        let f = lattice_factors(&m, &h, &q, &n, &cons, &boundary);
        let rho = |v: usize| m.positions[v].truncate().length();
        let outer = (0..m.vertex_count())
            .max_by(|&a, &b| rho(a).total_cmp(&rho(b)))
            .unwrap();
        let inner = (0..m.vertex_count())
            .min_by(|&a, &b| rho(a).total_cmp(&rho(b)))
            .unwrap();
        // A conformal flat torus: spacing proportional to the radius, 1.35 / 0.65.
        let ratio = f[outer] / f[inner];
        assert!((ratio / (1.35 / 0.65) - 1.0).abs() < 0.15, "{ratio}");
    }

    #[test]
    fn a_field_with_cones_keeps_the_uniform_lattice() {
        let m = shapes::sphere(3);
        let n = m.vertex_normals();
        let q: Vec<Vec3> = n
            .iter()
            .map(|n| super::super::orientation::tangent(Vec3::Z, *n))
            .collect();
        let cons = vec![Constraint::Free; m.vertex_count()];
        let boundary = vec![false; m.vertex_count()];
        assert!(triangle_indices(&m, &q, &n, &cons).iter().any(|&i| i != 0));
        let h = free_hierarchy(&m, &n);
        let f = lattice_factors(&m, &h, &q, &n, &cons, &boundary);
        assert!(f.iter().all(|&x| x == 1.0));
    }
}
