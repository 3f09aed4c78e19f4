//! Conjugate gradients preconditioned by an aggregation multigrid V-cycle on the remesher's
//! hierarchy ([`super::hierarchy`]: each coarse vertex aggregates its children), for the
//! Laplacian system of the conformal lattice scale ([`super::scale`]; TopGen Section 4.3),
//! one right-hand side (the seamless lattice's several solves of one matrix are factorised
//! instead, [`super::seamless`]).
//! Jacobi-preconditioned CG needs iterations in proportion to the square root of the
//! condition number, which grows with the mesh and is worst on long thin parts; the V-cycle
//! removes the smooth error on the coarse levels, so a few dozen iterations do on any size.
//! Coarse operators are Galerkin products with piecewise-constant prolongation; the
//! smoother is Gauss-Seidel, forward before and backward after the coarse correction, so
//! the cycle is symmetric as CG needs; the coarse correction is over-corrected
//! ([`OVERCORRECTION`]).

/// One level's symmetric matrix in compressed rows: `diag[i]` on the diagonal and `-w[k]`
/// at (i, `col[k]`) for `k` in `off[i]..off[i + 1]`; `parent` maps each vertex to its
/// aggregate on the next level (empty on the coarsest).
struct Level {
    diag: Vec<f64>,
    off: Vec<usize>,
    col: Vec<u32>,
    w: Vec<f64>,
    parent: Vec<u32>,
}

impl Level {
    fn from_rows(diag: Vec<f64>, rows: &[Vec<(u32, f64)>]) -> Level {
        let mut off = Vec::with_capacity(rows.len() + 1);
        let (mut col, mut w) = (Vec::new(), Vec::new());
        off.push(0);
        for row in rows {
            for &(j, x) in row {
                col.push(j);
                w.push(x);
            }
            off.push(col.len());
        }
        Level {
            diag,
            off,
            col,
            w,
            parent: Vec::new(),
        }
    }

    fn len(&self) -> usize {
        self.diag.len()
    }

    /// `out = A x`.
    fn apply(&self, x: &[f64], out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            let mut s = self.diag[i] * x[i];
            for k in self.off[i]..self.off[i + 1] {
                s -= self.w[k] * x[self.col[k] as usize];
            }
            *o = s;
        }
    }

    /// One Gauss-Seidel update of `x[i]` for right-hand side `b`.
    #[inline]
    fn relax(&self, b: &[f64], x: &mut [f64], i: usize) {
        if self.diag[i] > 0.0 {
            let mut s = b[i];
            for k in self.off[i]..self.off[i + 1] {
                s += self.w[k] * x[self.col[k] as usize];
            }
            x[i] = s / self.diag[i];
        }
    }

    /// The Galerkin coarse matrix over the aggregates `parent` (`count` of them).
    fn coarsen(&self, count: usize) -> Level {
        let mut diag = vec![0.0f64; count];
        let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); count];
        for i in 0..self.len() {
            let c = self.parent[i];
            diag[c as usize] += self.diag[i];
            for k in self.off[i]..self.off[i + 1] {
                let d = self.parent[self.col[k] as usize];
                if d == c {
                    diag[c as usize] -= self.w[k];
                } else {
                    rows[c as usize].push((d, self.w[k]));
                }
            }
        }
        for row in &mut rows {
            row.sort_unstable_by_key(|e| e.0);
            let mut merged: Vec<(u32, f64)> = Vec::with_capacity(row.len());
            for &(d, x) in row.iter() {
                match merged.last_mut() {
                    Some((last, s)) if *last == d => *s += x,
                    _ => merged.push((d, x)),
                }
            }
            *row = merged;
        }
        Level::from_rows(diag, &rows)
    }
}

/// Factor on the coarse-grid correction. Piecewise-constant prolongation makes the
/// correction too weak for smooth error (an aggregate's mean, not its slope), and the pairwise
/// aggregates of the hierarchy compound that over its levels; scaling it up (over-correction,
/// Blaheta 1986, "A multilevel method with overcorrection by aggregation") keeps the cycle
/// symmetric and positive for factors below 2. On the 100K-triangle torus 1.7 halved the CG
/// iterations of the scale and seamless solves (94 and 42-81 with 1, 39-49 and 25-35 with
/// 1.4-1.8).
const OVERCORRECTION: f64 = 1.7;

/// Gauss-Seidel sweeps before and after each coarse correction.
const SMOOTHING: usize = 1;

/// Symmetric Gauss-Seidel sweeps on the coarsest level.
const COARSEST_SWEEPS: usize = 40;

/// Largest number of CG iterations.
const MAX_ITERATIONS: usize = 400;

/// The preconditioned solver for one matrix.
pub struct Multigrid {
    levels: Vec<Level>,
}

impl Multigrid {
    /// The solver for the symmetric matrix with diagonal `diag` and off-diagonal `rows`
    /// (`-w` at (i, j) for `(j, w)` in row i), coarsened along `parents` (each level's
    /// vertex-to-aggregate map, finest first; it stops at an empty or mismatched one).
    pub fn new(diag: Vec<f64>, rows: &[Vec<(u32, f64)>], parents: &[&[u32]]) -> Multigrid {
        let mut levels = vec![Level::from_rows(diag, rows)];
        for p in parents {
            let last = levels.last_mut().expect("one level");
            if p.is_empty() || p.len() != last.len() {
                break;
            }
            let count = p.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
            last.parent = p.to_vec();
            let coarse = last.coarsen(count);
            levels.push(coarse);
        }
        Multigrid { levels }
    }

    /// One V-cycle from level `l`: `x` (zeroed here) approximates A^-1 `b`; `scratch`
    /// holds a residual buffer for level `l` and each coarser one.
    fn cycle(&self, l: usize, b: &[f64], x: &mut [f64], scratch: &mut [Vec<f64>]) {
        let lev = &self.levels[l];
        let n = lev.len();
        x.iter_mut().for_each(|v| *v = 0.0);
        if l + 1 == self.levels.len() {
            for _ in 0..COARSEST_SWEEPS {
                for i in 0..n {
                    lev.relax(b, x, i);
                }
                for i in (0..n).rev() {
                    lev.relax(b, x, i);
                }
            }
            return;
        }
        for _ in 0..SMOOTHING {
            for i in 0..n {
                lev.relax(b, x, i);
            }
        }
        let Some((r, below)) = scratch.split_first_mut() else {
            return;
        };
        lev.apply(x, r);
        let nc = self.levels[l + 1].len();
        let mut coarse_b = vec![0.0f64; nc];
        for i in 0..n {
            coarse_b[lev.parent[i] as usize] += b[i] - r[i];
        }
        let mut e = vec![0.0f64; nc];
        self.cycle(l + 1, &coarse_b, &mut e, below);
        for i in 0..n {
            x[i] += OVERCORRECTION * e[lev.parent[i] as usize];
        }
        for _ in 0..SMOOTHING {
            for i in (0..n).rev() {
                lev.relax(b, x, i);
            }
        }
    }

    /// Solves the system for `b` to a relative residual of `tolerance`.
    pub fn solve(&self, b: &[f64], tolerance: f64) -> Vec<f64> {
        let fine = &self.levels[0];
        let n = b.len();
        let mut x = vec![0.0f64; n];
        let norm_b = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm_b == 0.0 || n != fine.len() {
            return x;
        }
        let mut scratch: Vec<Vec<f64>> = self.levels.iter().map(|l| vec![0.0; l.len()]).collect();
        let mut r = b.to_vec();
        let mut z = vec![0.0f64; n];
        self.cycle(0, &r, &mut z, &mut scratch);
        let mut p = z.clone();
        let mut ap = vec![0.0f64; n];
        let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        for _ in 0..MAX_ITERATIONS {
            fine.apply(&p, &mut ap);
            let pap: f64 = p.iter().zip(&ap).map(|(a, b)| a * b).sum();
            if pap.is_nan() || pap <= 0.0 {
                break;
            }
            let alpha = rz / pap;
            for i in 0..n {
                x[i] += alpha * p[i];
                r[i] -= alpha * ap[i];
            }
            if r.iter().map(|v| v * v).sum::<f64>().sqrt() < tolerance * norm_b {
                break;
            }
            self.cycle(0, &r, &mut z, &mut scratch);
            let rz_next: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
            let beta = rz_next / rz;
            rz = rz_next;
            for i in 0..n {
                p[i] = z[i] + beta * p[i];
            }
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{shapes, Topology};
    use crate::remesh::hierarchy::{Constraint, Hierarchy};

    #[test]
    fn solves_a_graph_laplacian_on_the_hierarchy() {
        let m = shapes::torus(1.0, 0.35, 96, 32);
        let topo = Topology::new(&m);
        let nv = m.vertex_count();
        let h = Hierarchy::new(
            m.positions.clone(),
            m.vertex_normals(),
            vec![1.0; nv],
            vec![Constraint::Free; nv],
            &topo.edges,
        );
        let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); nv];
        let mut diag = vec![1e-6; nv];
        for &[i, j] in &topo.edges {
            rows[i as usize].push((j, 1.0));
            rows[j as usize].push((i, 1.0));
            diag[i as usize] += 1.0;
            diag[j as usize] += 1.0;
        }
        // A smooth source with zero sum (the Laplacian's range).
        let b: Vec<f64> = m.positions.iter().map(|p| p.z as f64).collect();
        let parents: Vec<&[u32]> = h.levels.iter().map(|l| &l.parent[..]).collect();
        let solver = Multigrid::new(diag.clone(), &rows, &parents);
        assert!(solver.levels.len() > 3);
        let x = solver.solve(&b, 1e-8);
        let residual: f64 = (0..nv)
            .map(|i| {
                let ax =
                    diag[i] * x[i] - rows[i].iter().map(|&(j, w)| w * x[j as usize]).sum::<f64>();
                (ax - b[i]).powi(2)
            })
            .sum::<f64>()
            .sqrt();
        let norm: f64 = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(residual < 1e-7 * norm, "{residual} {norm}");
    }
}
