//! Mesh extraction of Instant Meshes (Jakob et al. 2015, Section 5.3): input vertices whose
//! lattice points coincide are collapsed into one output vertex, edges with a unit lattice
//! offset become output edges, and faces are traced from the rotation order of the edges
//! around each vertex in its tangent plane. Tracing a rotation system always yields a closed,
//! oriented surface (every edge used once in each direction), which is what the contract needs;
//! faces that span an open boundary of the input are dropped again.

use std::collections::HashMap;

use glam::{DVec3, Vec3};

use super::hierarchy::Constraint;
use super::orientation::compat_orientation;
use super::par;
use super::position::{compat_position, Frame};
use crate::mesh::union_find::find;

/// What the lattice offset across one input edge makes of it.
enum Verdict {
    /// Same lattice point: collapse, nearest pairs first (squared distance).
    Collapse(f32),
    /// One unit apart: an output edge.
    Link,
    /// Further apart: nothing.
    Apart,
}

/// What an extracted vertex stands for, for projection and relaxation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// On the surface.
    Free,
    /// On a structure line (slides along it).
    Line,
    /// Pinned to an input corner.
    Corner,
}

/// The extracted polygon mesh at the lattice scale.
#[derive(Debug, Clone, Default)]
pub struct Extracted {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Vertex normals.
    pub normals: Vec<Vec3>,
    /// Vertex kinds.
    pub kinds: Vec<Kind>,
    /// Faces, counter-clockwise around the normals.
    pub faces: Vec<Vec<u32>>,
}

/// Input vertices with their fields, as extraction reads them.
pub struct Fields<'a> {
    /// Positions.
    pub p: &'a [Vec3],
    /// Normals.
    pub n: &'a [Vec3],
    /// Orientation field.
    pub q: &'a [Vec3],
    /// Position field (lattice points).
    pub o: &'a [Vec3],
    /// Constraints.
    pub constraint: &'a [Constraint],
    /// Whether the vertex is on an open boundary.
    pub boundary: &'a [bool],
    /// Lattice spacing factor per vertex ([`super::scale`]).
    pub factor: &'a [f32],
}

/// Extracts the polygon mesh of lattice `scale` from the fields over the mesh `edges`.
pub fn extract(f: &Fields, edges: &[[u32; 2]], scale: f32) -> Extracted {
    let nv = f.p.len();
    let mut parent: Vec<u32> = (0..nv as u32).collect();
    let mut links: Vec<[u32; 2]> = Vec::new();
    let mut collapse: Vec<(f32, u32, u32)> = Vec::new();
    // Each edge's verdict is independent of the others: computed in parallel, gathered in
    // edge order.
    let verdicts = par::map(edges.len(), |e| {
        let [i, j] = edges[e];
        let (iu, ju) = (i as usize, j as usize);
        let corner = |v: usize| f.constraint[v] == Constraint::Corner;
        if corner(iu) || corner(ju) {
            // A corner's tangent plane fits none of the sheets meeting there: measure the
            // offset in the lattice of the other vertex only.
            let (c, b) = if corner(iu) { (iu, ju) } else { (ju, iu) };
            let d = f.p[c] - f.o[b];
            let t = f.n[b].cross(f.q[b]);
            let s = scale * f.factor[b];
            let k = [(f.q[b].dot(d) / s).round(), (t.dot(d) / s).round()];
            return match (k[0].abs() + k[1].abs()) as i32 {
                0 => Verdict::Collapse(f.p[c].distance_squared(f.o[b])),
                1 => Verdict::Link,
                _ => Verdict::Apart,
            };
        }
        let (qi, qj) = compat_orientation(f.q[iu], f.n[iu], f.q[ju], f.n[ju]);
        let a = Frame {
            p: f.p[iu],
            n: f.n[iu],
            q: qi,
            o: f.o[iu],
        };
        let b = Frame {
            p: f.p[ju],
            n: f.n[ju],
            q: qj,
            o: f.o[ju],
        };
        let pair = scale * (f.factor[iu] * f.factor[ju]).sqrt();
        let (pa, pb, ia, ib) = compat_position(&a, &b, pair);
        let d = [(ia[0] - ib[0]).abs(), (ia[1] - ib[1]).abs()];
        match d[0] + d[1] {
            0 => Verdict::Collapse(pa.distance_squared(pb)),
            1 => Verdict::Link,
            _ => Verdict::Apart,
        }
    });
    for (&[i, j], v) in edges.iter().zip(verdicts) {
        match v {
            Verdict::Collapse(d) => collapse.push((d, i, j)),
            Verdict::Link => links.push([i, j]),
            Verdict::Apart => {}
        }
    }
    // Each edge once, so the keys are unique: an unstable sort gives the stable order (and
    // the parallel sort the sequential one's).
    par::sort_unstable_by(&mut collapse, |a, b| {
        a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2))
    });
    for &(_, i, j) in &collapse {
        let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
        if ri != rj {
            parent[ri.max(rj) as usize] = ri.min(rj);
        }
    }
    // Clusters numbered in order of their smallest vertex.
    let mut id = vec![u32::MAX; nv];
    let mut count = 0u32;
    let mut cluster = vec![0u32; nv];
    for (v, cl) in cluster.iter_mut().enumerate() {
        let r = find(&mut parent, v as u32) as usize;
        if id[r] == u32::MAX {
            id[r] = count;
            count += 1;
        }
        *cl = id[r];
    }
    let nc = count as usize;
    let mut pos = vec![DVec3::ZERO; nc];
    let mut nor = vec![DVec3::ZERO; nc];
    let mut cnt = vec![0u32; nc];
    let mut corner: Vec<Option<Vec3>> = vec![None; nc];
    let mut kinds = vec![Kind::Free; nc];
    let mut bnd = vec![false; nc];
    for (v, &c) in cluster.iter().enumerate() {
        let c = c as usize;
        pos[c] += f.o[v].as_dvec3();
        nor[c] += f.n[v].as_dvec3();
        cnt[c] += 1;
        bnd[c] |= f.boundary[v];
        match f.constraint[v] {
            Constraint::Corner => {
                kinds[c] = Kind::Corner;
                corner[c].get_or_insert(f.p[v]);
            }
            Constraint::Line(_) if kinds[c] == Kind::Free => kinds[c] = Kind::Line,
            _ => {}
        }
    }
    let positions: Vec<Vec3> = (0..nc)
        .map(|c| corner[c].unwrap_or_else(|| (pos[c] / cnt[c] as f64).as_vec3()))
        .collect();
    let normals: Vec<Vec3> = nor
        .iter()
        .map(|n| n.normalize_or_zero().as_vec3())
        .collect();
    // Output graph.
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); nc];
    for [i, j] in links {
        let (a, b) = (cluster[i as usize], cluster[j as usize]);
        if a != b {
            adj[a as usize].push(b);
            adj[b as usize].push(a);
        }
    }
    for l in &mut adj {
        l.sort_unstable();
        l.dedup();
    }
    prune(&mut adj, &kinds);
    keep_largest_component(&mut adj);
    let mut faces = trace(&adj, &positions, &normals);
    // A face that runs along both sides of an edge (a bridge) would be split into quads that
    // meet four times at that edge: remove such edges and trace again (bounded rounds).
    for _ in 0..8 {
        let bridges = bridges(&faces);
        if bridges.is_empty() {
            break;
        }
        for [a, b] in bridges {
            adj[a as usize].retain(|&x| x != b);
            adj[b as usize].retain(|&x| x != a);
        }
        prune(&mut adj, &kinds);
        keep_largest_component(&mut adj);
        faces = trace(&adj, &positions, &normals);
    }
    let faces = faces
        .into_iter()
        .filter(|face| !is_hole(face, &positions, &normals, &bnd))
        .collect();
    Extracted {
        positions,
        normals,
        kinds,
        faces,
    }
}

/// Edges whose two directions both belong to the same face.
fn bridges(faces: &[Vec<u32>]) -> Vec<[u32; 2]> {
    let mut out = Vec::new();
    for f in faces {
        let k = f.len();
        let half: std::collections::HashSet<(u32, u32)> =
            (0..k).map(|i| (f[i], f[(i + 1) % k])).collect();
        for i in 0..k {
            let (a, b) = (f[i], f[(i + 1) % k]);
            if a < b && half.contains(&(b, a)) {
                out.push([a, b]);
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// Keeps only the largest connected part of the graph (each piece is connected, so any
/// other part is debris of the extraction).
fn keep_largest_component(adj: &mut [Vec<u32>]) {
    let n = adj.len();
    let mut comp = vec![u32::MAX; n];
    let mut sizes: Vec<usize> = Vec::new();
    for s in 0..n {
        if comp[s] != u32::MAX || adj[s].is_empty() {
            continue;
        }
        let id = sizes.len() as u32;
        let mut stack = vec![s];
        comp[s] = id;
        let mut size = 0;
        while let Some(v) = stack.pop() {
            size += 1;
            for &u in &adj[v] {
                if comp[u as usize] == u32::MAX {
                    comp[u as usize] = id;
                    stack.push(u as usize);
                }
            }
        }
        sizes.push(size);
    }
    let Some(best) = (0..sizes.len()).max_by(|&a, &b| sizes[a].cmp(&sizes[b]).then(b.cmp(&a)))
    else {
        return;
    };
    for v in 0..n {
        if comp[v] != best as u32 {
            adj[v].clear();
        }
    }
}

/// Removes dangling vertices (valence 0 or 1) and bypasses valence-2 vertices that are not
/// corners, until none is left (each step removes a vertex, so it ends).
fn prune(adj: &mut [Vec<u32>], kinds: &[Kind]) {
    let mut stack: Vec<u32> = (0..adj.len() as u32).rev().collect();
    while let Some(v) = stack.pop() {
        let vu = v as usize;
        let deg = adj[vu].len();
        if deg == 0 || deg > 2 || (deg == 2 && kinds[vu] == Kind::Corner) {
            continue;
        }
        let nbrs = std::mem::take(&mut adj[vu]);
        for &u in &nbrs {
            adj[u as usize].retain(|&x| x != v);
        }
        if let [a, b] = nbrs[..] {
            if !adj[a as usize].contains(&b) {
                adj[a as usize].push(b);
                adj[a as usize].sort_unstable();
                adj[b as usize].push(a);
                adj[b as usize].sort_unstable();
            }
        }
        stack.extend(nbrs.iter().rev());
    }
}

/// Angle of `d` in the tangent frame (x, y) of a vertex.
fn angle(d: Vec3, x: Vec3, y: Vec3) -> f32 {
    d.dot(y).atan2(d.dot(x))
}

/// Faces of the rotation system: neighbours sorted counter-clockwise around each vertex
/// normal; the face left of u -> v continues to the neighbour of v just before u.
fn trace(adj: &[Vec<u32>], pos: &[Vec3], nor: &[Vec3]) -> Vec<Vec<u32>> {
    let n = adj.len();
    let mut rot: Vec<Vec<u32>> = Vec::with_capacity(n);
    for v in 0..n {
        let (x, y) = nor[v].any_orthonormal_pair();
        let mut l: Vec<(f32, u32)> = adj[v]
            .iter()
            .map(|&u| {
                let d = pos[u as usize] - pos[v];
                (angle(d - nor[v] * nor[v].dot(d), x, y), u)
            })
            .collect();
        l.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        rot.push(l.into_iter().map(|(_, u)| u).collect());
    }
    let mut used: HashMap<(u32, u32), ()> = HashMap::new();
    let mut faces = Vec::new();
    for v in 0..n {
        for &u in &rot[v] {
            let start = (v as u32, u);
            if used.contains_key(&start) {
                continue;
            }
            let mut face = Vec::new();
            let (mut a, mut b) = start;
            loop {
                used.insert((a, b), ());
                face.push(a);
                let r = &rot[b as usize];
                let k = r.iter().position(|&x| x == a).unwrap_or(0);
                let c = r[(k + r.len() - 1) % r.len()];
                a = b;
                b = c;
                if (a, b) == start || face.len() > 4 * n {
                    break;
                }
            }
            faces.push(face);
        }
    }
    faces
}

/// Whether a traced face is the outside of an open boundary: all its vertices lie on the
/// boundary and its corner angles sum to more than (k - 1) pi, where a real face has (k - 2) pi.
fn is_hole(face: &[u32], pos: &[Vec3], nor: &[Vec3], bnd: &[bool]) -> bool {
    if !face.iter().all(|&v| bnd[v as usize]) {
        return false;
    }
    let k = face.len();
    let mut sum = 0.0f32;
    for i in 0..k {
        let v = face[i] as usize;
        let a = pos[face[(i + k - 1) % k] as usize] - pos[v];
        let b = pos[face[(i + 1) % k] as usize] - pos[v];
        let (x, y) = nor[v].any_orthonormal_pair();
        let mut t = angle(a, x, y) - angle(b, x, y);
        if t < 0.0 {
            t += std::f32::consts::TAU;
        }
        sum += t;
    }
    sum > (k as f32 - 1.0) * std::f32::consts::PI
}
