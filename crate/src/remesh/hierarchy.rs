//! The multiresolution hierarchy of Instant Meshes (Jakob et al. 2015, Section 5): each
//! level merges pairs of adjacent vertices of the level below (greedy matching by normal
//! agreement and area balance), halving the vertex count, so that the orientation and
//! position fields can be smoothed coarse to fine in near-linear time. Coarse vertices keep
//! the structure-line constraints of TopGen Section 4.3 where they are: a coarse corner or
//! line vertex sits on its constrained children, and two corners, or two line vertices of
//! lines that cross, never share one.

use glam::{DVec3, Vec3};

use super::par;
use super::sweep::Groups;

/// A hard constraint on a vertex, from the structure lines (TopGen Section 4.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Constraint {
    /// No constraint.
    Free,
    /// On a structure line with this unit tangent: the orientation contains the tangent and
    /// a lattice line passes through the vertex.
    Line(Vec3),
    /// A line junction, line end or sharp line corner: the vertex is a lattice point.
    Corner,
}

/// One level of the hierarchy: vertices with position, unit normal, area, constraint,
/// compressed adjacency and (except on the coarsest level) the parent on the next level.
#[derive(Debug, Clone, Default)]
pub struct Level {
    /// Positions.
    pub p: Vec<Vec3>,
    /// Unit normals.
    pub n: Vec<Vec3>,
    /// Areas (the sum of the fine vertices' areas merged into each vertex).
    pub area: Vec<f32>,
    /// Constraints.
    pub constraint: Vec<Constraint>,
    /// Neighbours of vertex `i`: `adj[adj_off[i]..adj_off[i + 1]]`.
    pub adj_off: Vec<u32>,
    /// Neighbour lists.
    pub adj: Vec<u32>,
    /// Vertex of the next coarser level that each vertex belongs to.
    pub parent: Vec<u32>,
    /// The order of the level's Gauss-Seidel sweeps ([`super::sweep`]).
    pub groups: Groups,
}

impl Level {
    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.p.len()
    }

    /// Whether the level has no vertices.
    pub fn is_empty(&self) -> bool {
        self.p.is_empty()
    }

    /// Neighbours of vertex `i`.
    pub fn neighbours(&self, i: usize) -> &[u32] {
        &self.adj[self.adj_off[i] as usize..self.adj_off[i + 1] as usize]
    }

    /// The mean distance between neighbouring vertices (0 without edges).
    pub fn mean_edge(&self) -> f32 {
        let (mut sum, mut count) = (0.0f64, 0usize);
        for a in 0..self.len() {
            for &b in self.neighbours(a) {
                if a < b as usize {
                    sum += self.p[a].distance(self.p[b as usize]) as f64;
                    count += 1;
                }
            }
        }
        if count == 0 {
            0.0
        } else {
            (sum / count as f64) as f32
        }
    }
}

/// Levels from finest (index 0, the mesh vertices) to coarsest.
#[derive(Debug, Clone, Default)]
pub struct Hierarchy {
    /// The levels, finest first.
    pub levels: Vec<Level>,
}

/// Compressed adjacency from undirected edges (duplicates and loops removed): each
/// vertex's neighbours in increasing order. The directed pairs are bucketed by their first
/// vertex (a counting sort), then each vertex's few neighbours sorted.
fn adjacency(n: usize, edges: &[[u32; 2]]) -> (Vec<u32>, Vec<u32>) {
    let proper = || edges.iter().filter(|e| e[0] != e[1]);
    let mut off = vec![0u32; n + 1];
    for &[a, b] in proper() {
        off[a as usize + 1] += 1;
        off[b as usize + 1] += 1;
    }
    for i in 0..n {
        off[i + 1] += off[i];
    }
    let mut next = off.clone();
    let mut adj = vec![0u32; off[n] as usize];
    for &[a, b] in proper() {
        for (from, to) in [(a, b), (b, a)] {
            let slot = &mut next[from as usize];
            adj[*slot as usize] = to;
            *slot += 1;
        }
    }
    // Each vertex's neighbours sorted and deduplicated, compacted in place.
    let mut kept = 0usize;
    let mut start = 0usize;
    for i in 0..n {
        let end = off[i + 1] as usize;
        adj[start..end].sort_unstable();
        let mut last = None;
        for k in start..end {
            let j = adj[k];
            if last != Some(j) {
                adj[kept] = j;
                kept += 1;
                last = Some(j);
            }
        }
        start = end;
        off[i + 1] = kept as u32;
    }
    adj.truncate(kept);
    (off, adj)
}

impl Hierarchy {
    /// Builds the hierarchy over vertices `p` (normals `n`, areas, constraints) joined by
    /// `edges`, down to a few dozen vertices (at most 24 levels).
    pub fn new(
        p: Vec<Vec3>,
        n: Vec<Vec3>,
        area: Vec<f32>,
        constraint: Vec<Constraint>,
        edges: &[[u32; 2]],
    ) -> Hierarchy {
        let (adj_off, adj) = adjacency(p.len(), edges);
        let mut levels = vec![Level {
            p,
            n,
            area,
            constraint,
            adj_off,
            adj,
            parent: Vec::new(),
            groups: Groups::default(),
        }];
        while levels.len() < 24 {
            let fine = levels.last_mut().expect("at least one level");
            if fine.len() <= 32 {
                break;
            }
            let coarse = downsample(fine);
            if coarse.len() as f64 > 0.9 * fine.len() as f64 {
                fine.parent.clear();
                break;
            }
            levels.push(coarse);
        }
        let groups = par::map_each(levels.len(), |l| {
            Groups::new(&levels[l].adj_off, &levels[l].adj)
        });
        for (lev, g) in levels.iter_mut().zip(groups) {
            lev.groups = g;
        }
        Hierarchy { levels }
    }
}

/// The constraint of a coarse vertex holding vertices constrained by `a` and `b`: the
/// stronger one (a corner over a line over none).
fn merged(a: Constraint, b: Constraint) -> Constraint {
    match (a, b) {
        (Constraint::Corner, _) | (_, Constraint::Corner) => Constraint::Corner,
        (Constraint::Line(t), _) | (_, Constraint::Line(t)) => Constraint::Line(t),
        _ => Constraint::Free,
    }
}

/// Whether vertices constrained by `a` and `b` may share a coarse vertex: not two corners
/// (one coarse lattice point cannot sit on both) and not two line vertices whose tangents
/// differ by more than 45 degrees (lines meeting at a corner: no one lattice line runs
/// along both).
fn compatible(a: Constraint, b: Constraint) -> bool {
    match (a, b) {
        (Constraint::Corner, Constraint::Corner) => false,
        (Constraint::Line(s), Constraint::Line(t)) => {
            s.dot(t).abs() >= std::f32::consts::FRAC_1_SQRT_2
        }
        _ => true,
    }
}

/// Merges matched pairs of `fine` into the next level and fills `fine.parent`.
fn downsample(fine: &mut Level) -> Level {
    let nv = fine.len();
    let mut cand: Vec<(f32, u32, u32)> = Vec::new();
    for i in 0..nv {
        for &j in fine.neighbours(i) {
            if (i as u32) < j {
                let j = j as usize;
                let (ai, aj) = (fine.area[i].max(1e-30), fine.area[j].max(1e-30));
                let score = fine.n[i].dot(fine.n[j]) * (ai / aj).min(aj / ai);
                cand.push((score, i as u32, j as u32));
            }
        }
    }
    // Each edge once, so the keys are unique: an unstable sort gives the stable order (and
    // the parallel sort the sequential one's).
    par::sort_unstable_by(&mut cand, |a, b| {
        b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2))
    });
    let mut parent = vec![u32::MAX; nv];
    // The constraint of each coarse vertex so far.
    let mut joint: Vec<Constraint> = Vec::new();
    let mut count = 0u32;
    for &(_, i, j) in &cand {
        let (a, b) = (fine.constraint[i as usize], fine.constraint[j as usize]);
        if parent[i as usize] == u32::MAX && parent[j as usize] == u32::MAX && compatible(a, b) {
            parent[i as usize] = count;
            parent[j as usize] = count;
            joint.push(merged(a, b));
            count += 1;
        }
    }
    // A vertex left unmatched has only matched or incompatible neighbours (the matching is
    // maximal): it joins the best-aligned compatible coarse vertex, so every level about
    // halves the vertex count.
    let matched = parent.clone();
    for i in 0..nv {
        if matched[i] != u32::MAX {
            continue;
        }
        let c = fine.constraint[i];
        let best = fine
            .neighbours(i)
            .iter()
            .filter(|&&j| {
                let m = matched[j as usize];
                m != u32::MAX && compatible(c, joint[m as usize])
            })
            .max_by(|&&a, &&b| {
                let (da, db) = (
                    fine.n[i].dot(fine.n[a as usize]),
                    fine.n[i].dot(fine.n[b as usize]),
                );
                da.total_cmp(&db).then(b.cmp(&a))
            });
        parent[i] = match best {
            Some(&j) => {
                let m = matched[j as usize];
                joint[m as usize] = merged(joint[m as usize], c);
                m
            }
            None => {
                joint.push(c);
                count += 1;
                count - 1
            }
        };
    }
    let nc = count as usize;
    let mut n = vec![DVec3::ZERO; nc];
    let mut area = vec![0.0f64; nc];
    let mut constraint = joint;
    for (i, &c) in parent.iter().enumerate() {
        let c = c as usize;
        let a = fine.area[i].max(1e-30) as f64;
        n[c] += fine.n[i].as_dvec3() * a;
        area[c] += a;
    }
    // A constrained vertex sits where its constraint is: a corner is a lattice point and a
    // line vertex carries a lattice line, both at the vertex position, so a merged vertex
    // takes the area-weighted mean of only its children with the same kind of constraint
    // (the plain mean of a corner and a free neighbour pins the coarse lattice off the
    // corner, and the finest level's few sweeps cannot shift a whole side back).
    let rank = |c: Constraint| match c {
        Constraint::Free => 0,
        Constraint::Line(_) => 1,
        Constraint::Corner => 2,
    };
    let mut sum = vec![DVec3::ZERO; nc];
    let mut weight = vec![0.0f64; nc];
    for (i, &c) in parent.iter().enumerate() {
        let c = c as usize;
        if rank(fine.constraint[i]) == rank(constraint[c]) {
            let a = fine.area[i].max(1e-30) as f64;
            sum[c] += fine.p[i].as_dvec3() * a;
            weight[c] += a;
        }
    }
    let p: Vec<Vec3> = sum
        .iter()
        .zip(&weight)
        .map(|(s, w)| (*s / *w).as_vec3())
        .collect();
    let n: Vec<Vec3> = n.iter().map(|v| v.normalize_or_zero().as_vec3()).collect();
    for (c, k) in constraint.iter_mut().enumerate() {
        if let Constraint::Line(t) = *k {
            let t = (t - n[c] * n[c].dot(t)).normalize_or_zero();
            *k = if t == Vec3::ZERO {
                Constraint::Free
            } else {
                Constraint::Line(t)
            };
        }
    }
    let mut edges: Vec<[u32; 2]> = Vec::with_capacity(fine.adj.len());
    for i in 0..nv {
        let pi = parent[i];
        edges.extend(fine.neighbours(i).iter().map(|&j| [pi, parent[j as usize]]));
    }
    let (adj_off, adj) = adjacency(nc, &edges);
    fine.parent = parent;
    Level {
        p,
        n,
        area: area.into_iter().map(|a| a as f32).collect(),
        constraint,
        adj_off,
        adj,
        parent: Vec::new(),
        groups: Groups::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{shapes, Topology};

    /// Every coarse vertex that holds a corner sits exactly on an input corner, and every
    /// coarse line vertex on a line of the input (the cube's edges: two coordinates ±1).
    #[test]
    fn constrained_coarse_vertices_stay_on_their_constraints() {
        let m = shapes::cube(8);
        let topo = Topology::new(&m);
        let on_edge = |p: Vec3| {
            p.abs()
                .to_array()
                .iter()
                .filter(|c| (**c - 1.0).abs() < 1e-4)
                .count()
                >= 2
        };
        let is_corner = |p: Vec3| (p.abs() - Vec3::ONE).abs().max_element() < 1e-4;
        let cons: Vec<Constraint> = m
            .positions
            .iter()
            .map(|&p| {
                if is_corner(p) {
                    Constraint::Corner
                } else if on_edge(p) {
                    let axis = Vec3::select(
                        p.abs().cmplt(Vec3::splat(1.0 - 1e-4)),
                        Vec3::ONE,
                        Vec3::ZERO,
                    );
                    Constraint::Line(axis)
                } else {
                    Constraint::Free
                }
            })
            .collect();
        let normals = m.vertex_normals();
        let h = Hierarchy::new(
            m.positions.clone(),
            normals,
            vec![1.0; m.vertex_count()],
            cons,
            &topo.edges,
        );
        assert!(h.levels.len() > 3);
        for level in &h.levels {
            for (p, c) in level.p.iter().zip(&level.constraint) {
                match c {
                    Constraint::Corner => assert!(is_corner(*p), "corner at {p}"),
                    Constraint::Line(_) => assert!(on_edge(*p), "line vertex at {p}"),
                    Constraint::Free => {}
                }
            }
        }
    }
}
