//! A seamless global parametrisation for orientation fields without singularities (the
//! global alternative to the local position field of Instant Meshes, Jakob et al. 2015
//! Section 4, in the spirit of the integer-consistent repair the issue names after
//! QuadriFlow; TopGen Section 4.3).
//!
//! The position field's Gauss-Seidel sweeps decide each edge's integer lattice offset by
//! local rounding, coarse to fine; on a closed surface with long loops (a torus) the loops'
//! fractional cell counts and the rigid lattices of the coarse levels leave dislocations
//! (position singularities: a triangle whose offsets do not sum to zero), each a triangle /
//! pentagon pair in the extracted mesh, even where the orientation field has none and the
//! conformal scale ([`super::scale`]) makes the field integrable. Here the lattice
//! coordinates are solved globally instead: the field is combed along a spanning tree (every
//! edge then matches without a quarter turn, else the field has holonomy and this does not
//! apply), each edge's displacement in the field's frame, divided by the spacing factor, is
//! the target of a least-squares fit of per-vertex coordinates (cotangent weights), with one
//! unknown jump per homology generator (tree-cotree, Eppstein 2003) across its dual loop.
//! The jumps' least-squares values are the periods of the lattice; rounded to whole cells at
//! a given spacing they make the coordinates single-valued on the lattice torus, so the
//! integer offsets are consistent everywhere by construction: no position singularities.
//! Every spacing reuses the same solves (coordinates scale with 1 / spacing, only the
//! rounding of the periods changes); they share one matrix, factorised once by a sparse
//! Cholesky decomposition ([`solve_all`]; the multigrid-preconditioned CG of
//! [`super::multigrid`] took 46-85 ms per solve on the 14 comparison meshes' torus, its
//! 22,400 refined vertices, against 36-56 ms for the factorisation and about 3 ms per
//! solve, and it stopped at a relative residual of 1e-5, up to 1e-2 off in the
//! solution).

use std::collections::VecDeque;

use glam::{DVec3, Vec3};

use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};

use super::hierarchy::Constraint;
use super::scale::{rotation, triangle_indices};
use crate::mesh::{Topology, TriMesh};

/// Smallest cotangent weight of an edge (obtuse triangles give negative cotangents, and
/// the Cholesky factorisation needs a positive definite matrix).
const MIN_WEIGHT: f64 = 1e-2;

/// The global lattice coordinates of one piece at unit spacing.
pub struct Parametrisation {
    /// Per vertex the field's representative after combing (no quarter turn across any edge).
    q: Vec<Vec3>,
    /// Per coordinate, the fit with all jumps zero (length units).
    base: [Vec<f64>; 2],
    /// Per generator, the coordinates' change for a unit jump across its dual loop.
    response: Vec<Vec<f64>>,
    /// Per generator and coordinate, the least-squares jump (a period, length units).
    periods: Vec<[f64; 2]>,
}

/// The solutions of the weighted graph Laplacian with diagonal `diag` (the edges' weights
/// plus the regularisation) for each of `sources`, by one sparse Cholesky factorisation
/// (faer's supernodal L·Lᵀ) and one solve of all the right-hand sides: the 2 + 2g systems
/// of a genus-g piece share their matrix. `None` where the factorisation fails.
fn solve_all(
    diag: &[f64],
    edges: &[[u32; 2]],
    weight: &[f64],
    sources: &[Vec<f64>],
) -> Option<Vec<Vec<f64>>> {
    let n = diag.len();
    let mut triplets: Vec<Triplet<usize, usize, f64>> = Vec::with_capacity(n + edges.len());
    triplets.extend(diag.iter().enumerate().map(|(i, &d)| Triplet::new(i, i, d)));
    // The lower triangle: row the larger vertex (edges list the smaller first).
    triplets.extend(
        edges
            .iter()
            .zip(weight)
            .map(|(&[i, j], &w)| Triplet::new(j as usize, i as usize, -w)),
    );
    let matrix = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &triplets).ok()?;
    let factor = matrix.sp_cholesky(Side::Lower).ok()?;
    let mut x = Mat::<f64>::from_fn(n, sources.len(), |i, k| sources[k][i]);
    factor.solve_in_place(x.as_mut());
    let solved: Vec<Vec<f64>> = (0..sources.len())
        .map(|k| (0..n).map(|i| x[(i, k)]).collect())
        .collect();
    solved
        .iter()
        .flatten()
        .all(|v| v.is_finite())
        .then_some(solved)
}

/// Quarter turns of `q` about `n`.
fn turn(mut q: Vec3, n: Vec3, k: i32) -> Vec3 {
    for _ in 0..k.rem_euclid(4) {
        q = n.cross(q);
    }
    q
}

impl Parametrisation {
    /// The parametrisation of the closed piece `m` for the orientation field `q` (normals
    /// `n`) with spacing factors `factor`, or `None` where it does not apply: an open
    /// boundary, a structure line or corner, a field singularity or holonomy (a field that
    /// turns by a quarter around a loop), a disconnected piece, or a system that cannot
    /// be factorised.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        m: &TriMesh,
        topo: &Topology,
        q: &[Vec3],
        n: &[Vec3],
        factor: &[f32],
        cons: &[Constraint],
        boundary: &[bool],
    ) -> Option<Parametrisation> {
        let nv = m.vertex_count();
        let ne = topo.edge_count();
        if nv == 0
            || boundary.contains(&true)
            || cons.iter().any(|c| *c != Constraint::Free)
            || (0..ne).any(|e| topo.edge_faces(e).len() != 2)
            || triangle_indices(m, q, n, cons).iter().any(|&i| i != 0)
        {
            return None;
        }
        // Combing along a breadth-first spanning tree of the vertices.
        let mut combed = q.to_vec();
        let mut reached = vec![false; nv];
        let mut tree = vec![false; ne];
        let mut queue = VecDeque::from([0usize]);
        reached[0] = true;
        while let Some(a) = queue.pop_front() {
            for &e in topo.vertex_edges(a) {
                let [i, j] = topo.edges[e as usize];
                let b = if i as usize == a { j } else { i } as usize;
                if reached[b] {
                    continue;
                }
                reached[b] = true;
                tree[e as usize] = true;
                combed[b] = turn(q[b], n[b], rotation(combed[a], q[b], n[b]));
                queue.push_back(b);
            }
        }
        if reached.contains(&false)
            || topo.edges.iter().any(|&[i, j]| {
                let (i, j) = (i as usize, j as usize);
                rotation(combed[i], combed[j], n[j]) != 0
            })
        {
            return None;
        }
        // Per edge: the displacement in the field's frame over the spacing factor, and the
        // cotangent weight.
        let mut omega = [vec![0.0f64; ne], vec![0.0f64; ne]];
        for (e, &[i, j]) in topo.edges.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            let nm = (n[i] + n[j]).normalize_or_zero();
            let qm = super::orientation::tangent(combed[i] + combed[j], nm);
            let tm = nm.cross(qm);
            let d = m.positions[j] - m.positions[i];
            let f = ((factor[i] * factor[j]) as f64).sqrt().max(1e-12);
            omega[0][e] = qm.dot(d) as f64 / f;
            omega[1][e] = tm.dot(d) as f64 / f;
        }
        let mut weight = vec![0.0f64; ne];
        let mut area = vec![0.0f64; nv];
        for (f, t) in m.triangles.iter().enumerate() {
            let p = t.map(|v| m.positions[v as usize].as_dvec3());
            let a = (p[1] - p[0]).cross(p[2] - p[0]).length() / 2.0;
            for k in 0..3 {
                area[t[k] as usize] += a / 3.0;
                // The angle at corner k weighs the opposite edge (k + 1, k + 2).
                let (u, w): (DVec3, DVec3) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
                let cot = u.dot(w) / u.cross(w).length().max(1e-30);
                weight[topo.face_edges[f][(k + 1) % 3] as usize] += cot / 2.0;
            }
        }
        for w in &mut weight {
            *w = w.clamp(MIN_WEIGHT, 1e3);
        }
        // Tree-cotree: a spanning tree of the faces across the edges off the vertex tree;
        // the edges in neither are the homology generators.
        let nf = m.triangle_count();
        let mut parent: Vec<Option<(usize, usize)>> = vec![None; nf];
        let mut depth = vec![usize::MAX; nf];
        let mut cotree = vec![false; ne];
        depth[0] = 0;
        let mut queue = VecDeque::from([0usize]);
        while let Some(f) = queue.pop_front() {
            for &e in &topo.face_edges[f] {
                let e = e as usize;
                if tree[e] {
                    continue;
                }
                let fs = topo.edge_faces(e);
                let g = if fs[0] as usize == f { fs[1] } else { fs[0] } as usize;
                if depth[g] != usize::MAX {
                    continue;
                }
                depth[g] = depth[f] + 1;
                parent[g] = Some((f, e));
                cotree[e] = true;
                queue.push_back(g);
            }
        }
        if depth.contains(&usize::MAX) {
            return None;
        }
        // Whether triangle f runs along edge e from its smaller to its larger vertex.
        let forward = |f: usize, e: usize| {
            let [i, j] = topo.edges[e];
            let t = m.triangles[f];
            (0..3).any(|k| t[k] == i && t[(k + 1) % 3] == j)
        };
        // Each generator's jump per edge: +1 where its dual loop crosses an edge from the
        // face on its left (running smaller to larger vertex) to the right, -1 the other way.
        let mut jumps: Vec<Vec<f64>> = Vec::new();
        for e in (0..ne).filter(|&e| !tree[e] && !cotree[e]) {
            let mut c = vec![0.0f64; ne];
            let mut cross = |from: usize, edge: usize| {
                c[edge] += if forward(from, edge) { 1.0 } else { -1.0 };
            };
            let fs = topo.edge_faces(e);
            let (fa, fb) = (fs[0] as usize, fs[1] as usize);
            // fa -> fb across the generator, then back from fb to fa in the cotree.
            cross(fa, e);
            let (mut x, mut y) = (fb, fa);
            let mut down: Vec<(usize, usize)> = Vec::new();
            while x != y {
                if depth[x] >= depth[y] {
                    let (p, pe) = parent[x]?;
                    cross(x, pe);
                    x = p;
                } else {
                    let (p, pe) = parent[y]?;
                    down.push((p, pe));
                    y = p;
                }
            }
            for &(from, edge) in down.iter().rev() {
                cross(from, edge);
            }
            jumps.push(c);
        }
        // Normal equations D^T W D x = D^T W (omega - C J), (D x)_e = x_j - x_i.
        let mut diag = vec![0.0f64; nv];
        for (&[i, j], &w) in topo.edges.iter().zip(&weight) {
            diag[i as usize] += w;
            diag[j as usize] += w;
        }
        let divergence = |v: &[f64]| -> Vec<f64> {
            let mut b = vec![0.0f64; nv];
            for (e, &[i, j]) in topo.edges.iter().enumerate() {
                let s = weight[e] * v[e];
                b[i as usize] -= s;
                b[j as usize] += s;
            }
            b
        };
        let gradient = |x: &[f64]| -> Vec<f64> {
            topo.edges
                .iter()
                .map(|&[i, j]| x[j as usize] - x[i as usize])
                .collect()
        };
        // The two coordinates' fits and the generators' responses are independent solves.
        let mut sources = vec![divergence(&omega[0]), divergence(&omega[1])];
        sources.extend(jumps.iter().map(|c| divergence(c)));
        // A small multiple of the vertex areas on the diagonal removes the constant null space.
        let mean_area = area.iter().sum::<f64>() / nv as f64;
        let eps = 1e-6 / mean_area.max(1e-30);
        for (d, a) in diag.iter_mut().zip(&area) {
            *d += eps * a;
        }
        let mut solved = solve_all(&diag, &topo.edges, &weight, &sources)?;
        let response = solved.split_off(2);
        let base = [solved.swap_remove(0), solved.swap_remove(0)];
        // The jumps' least squares with the coordinates eliminated: the residual is
        // (D base - omega) + sum_g J_g (C_g - D response_g).
        let k = jumps.len();
        let b: Vec<Vec<f64>> = jumps
            .iter()
            .zip(&response)
            .map(|(c, r)| c.iter().zip(gradient(r)).map(|(c, g)| c - g).collect())
            .collect();
        let mut normal = vec![vec![0.0f64; k]; k];
        for g in 0..k {
            for h in 0..k {
                normal[g][h] = (0..ne).map(|e| weight[e] * b[g][e] * b[h][e]).sum();
            }
        }
        let mut periods = vec![[0.0f64; 2]; k];
        for c in 0..2 {
            let r0: Vec<f64> = gradient(&base[c])
                .iter()
                .zip(&omega[c])
                .map(|(g, o)| g - o)
                .collect();
            let rhs: Vec<f64> = (0..k)
                .map(|g| -(0..ne).map(|e| weight[e] * b[g][e] * r0[e]).sum::<f64>())
                .collect();
            let j = solve_dense(normal.clone(), rhs)?;
            for g in 0..k {
                periods[g][c] = j[g];
            }
        }
        Some(Parametrisation {
            q: combed,
            base,
            response,
            periods,
        })
    }

    /// Lattice points (the position field) at lattice `spacing`: each vertex's nearest point
    /// of the global lattice, whose periods are the least-squares ones rounded to whole cells.
    pub fn lattice(&self, p: &[Vec3], n: &[Vec3], factor: &[f32], spacing: f32) -> Vec<Vec3> {
        let s = spacing as f64;
        let whole: Vec<[f64; 2]> = self
            .periods
            .iter()
            .map(|j| [(j[0] / s).round() * s, (j[1] / s).round() * s])
            .collect();
        (0..p.len())
            .map(|v| {
                let mut x = [0.0f64; 2];
                for (c, xc) in x.iter_mut().enumerate() {
                    let shift: f64 = whole
                        .iter()
                        .zip(&self.response)
                        .map(|(j, r)| j[c] * r[v])
                        .sum();
                    let cells = (self.base[c][v] - shift) / s;
                    *xc = cells - cells.round();
                }
                let t = n[v].cross(self.q[v]);
                let step = spacing * factor[v];
                p[v] - (self.q[v] * x[0] as f32 + t * x[1] as f32) * step
            })
            .collect()
    }
}

/// Solves the small dense system `a x = b` by Gaussian elimination with partial pivoting
/// (`None` when it is singular).
fn solve_dense(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let k = b.len();
    for col in 0..k {
        let pivot = (col..k).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))?;
        if a[pivot][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        let pivot_row = a[col].clone();
        for row in col + 1..k {
            let f = a[row][col] / pivot_row[col];
            for (x, p) in a[row][col..].iter_mut().zip(&pivot_row[col..]) {
                *x -= f * p;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = vec![0.0f64; k];
    for row in (0..k).rev() {
        let s: f64 = (row + 1..k).map(|c| a[row][c] * x[c]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;
    use crate::remesh::hierarchy::Hierarchy;
    use crate::remesh::position::{compat_position, Frame};
    use crate::remesh::scale::lattice_factors;

    /// Triangles whose lattice offsets (closest lattice points of each edge, the frames
    /// matched to the first corner's) do not sum to zero: the position singularities.
    fn position_singularities(
        m: &TriMesh,
        q: &[Vec3],
        n: &[Vec3],
        o: &[Vec3],
        f: &[f32],
        s: f32,
    ) -> usize {
        m.triangles
            .iter()
            .filter(|t| {
                let v = t.map(|v| v as usize);
                let qs = v.map(|k| turn(q[k], n[k], rotation(q[v[0]], q[k], n[k])));
                let mut sum = [0i32; 2];
                for k in 0..3 {
                    let (a, b) = (v[k], v[(k + 1) % 3]);
                    let frame = |i: usize, c: usize| Frame {
                        p: m.positions[i],
                        n: n[i],
                        q: qs[c],
                        o: o[i],
                    };
                    let pair = s * (f[a] * f[b]).sqrt();
                    let (_, _, ia, ib) =
                        compat_position(&frame(a, k), &frame(b, (k + 1) % 3), pair);
                    sum[0] += ia[0] - ib[0];
                    sum[1] += ia[1] - ib[1];
                }
                sum != [0, 0]
            })
            .count()
    }

    /// The topology, normals, free constraints and boundary flags of `m`.
    fn setup(m: &TriMesh) -> (Topology, Vec<Vec3>, Vec<Constraint>, Vec<bool>) {
        let topo = Topology::new(m);
        let n = m.vertex_normals();
        let cons = vec![Constraint::Free; m.vertex_count()];
        let mut boundary = vec![false; m.vertex_count()];
        for e in 0..topo.edge_count() {
            if topo.edge_faces(e).len() == 1 {
                for v in topo.edges[e] {
                    boundary[v as usize] = true;
                }
            }
        }
        (topo, n, cons, boundary)
    }

    #[test]
    fn a_torus_lattice_has_no_position_singularities_at_any_spacing() {
        let m = shapes::torus(1.0, 0.35, 64, 24);
        let (topo, n, cons, boundary) = setup(&m);
        // The field along the major circles, turned by a quarter on every other vertex: the
        // combing must undo that.
        let q: Vec<Vec3> = m
            .positions
            .iter()
            .zip(&n)
            .enumerate()
            .map(|(v, (p, n))| {
                let t = Vec3::new(-p.y, p.x, 0.0).normalize();
                if v % 2 == 0 {
                    t
                } else {
                    n.cross(t)
                }
            })
            .collect();
        let area = vec![1.0; m.vertex_count()];
        let h = Hierarchy::new(
            m.positions.clone(),
            n.clone(),
            area,
            cons.clone(),
            &topo.edges,
        );
        let f = lattice_factors(&m, &h, &q, &n, &cons, &boundary);
        let param = Parametrisation::new(&m, &topo, &q, &n, &f, &cons, &boundary).expect("applies");
        // The two periods span the flat torus, whose area is the surface's (the factors keep
        // the quad count): 4 pi^2 R r.
        assert_eq!(param.periods.len(), 2);
        let [a, b] = [param.periods[0], param.periods[1]];
        let area = (a[0] * b[1] - a[1] * b[0]).abs();
        let expected = 4.0 * std::f64::consts::PI.powi(2) * 0.35;
        assert!((area / expected - 1.0).abs() < 0.03, "{area} {expected}");
        for spacing in [0.12f32, 0.2, 0.31] {
            let o = param.lattice(&m.positions, &n, &f, spacing);
            let count = position_singularities(&m, &q, &n, &o, &f, spacing);
            assert_eq!(count, 0, "spacing {spacing}");
        }
    }

    #[test]
    fn fields_with_singularities_and_open_pieces_are_left_to_the_local_solve() {
        let sphere = shapes::sphere(3);
        let (topo, n, cons, boundary) = setup(&sphere);
        let q: Vec<Vec3> = n
            .iter()
            .map(|n| super::super::orientation::tangent(Vec3::Z, *n))
            .collect();
        let f = vec![1.0; sphere.vertex_count()];
        assert!(Parametrisation::new(&sphere, &topo, &q, &n, &f, &cons, &boundary).is_none());
        let tube = shapes::cylinder(32, 8, 2.0, false);
        let (topo, n, cons, boundary) = setup(&tube);
        let q = vec![Vec3::Z; tube.vertex_count()];
        let f = vec![1.0; tube.vertex_count()];
        assert!(Parametrisation::new(&tube, &topo, &q, &n, &f, &cons, &boundary).is_none());
    }
}
