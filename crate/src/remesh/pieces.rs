//! Splitting the input into manifold pieces before remeshing (the contract of TopGen
//! Section 4.3 / issue 4: non-manifold input is remeshed piece by piece): faces are first
//! oriented consistently (the majority orientation of each component wins), then joined
//! only across edges with exactly two consistently oriented faces, and vertices are split
//! into one copy per fan, so every piece is an oriented manifold surface (possibly open).
//! Piece boundaries and the given structure lines become the piece's line edges.

use std::collections::HashSet;

use glam::Vec3;

use crate::mesh::union_find::{find, union};
use crate::mesh::{Topology, TriMesh};

/// One manifold piece of the input.
#[derive(Debug, Clone)]
pub struct Piece {
    /// The piece as its own mesh.
    pub mesh: TriMesh,
    /// Line edges as sorted vertex pairs of `mesh` (structure lines and piece boundaries).
    pub lines: HashSet<[u32; 2]>,
    /// Per-face guidance directions, when given.
    pub directions: Option<Vec<Vec3>>,
    /// The input face of each triangle (to carry other per-face data onto the piece).
    pub source_faces: Vec<u32>,
}

/// Per face of `mesh`, whether the pieces keep it: faces with a repeated vertex, and
/// repeats of an earlier face (the same three vertices in any order or orientation), are
/// left out.
pub(crate) fn kept_faces(mesh: &TriMesh) -> Vec<bool> {
    // The faces sorted by their sorted vertices, then by index: the first of each run of
    // equal vertices is the earliest such face.
    let mut keyed: Vec<([u32; 3], u32)> = mesh
        .triangles
        .iter()
        .enumerate()
        .map(|(f, t)| {
            let mut key = *t;
            key.sort_unstable();
            (key, f as u32)
        })
        .collect();
    keyed.sort_unstable();
    let mut keep = vec![false; mesh.triangles.len()];
    for run in keyed.chunk_by(|a, b| a.0 == b.0) {
        let ([a, b, c], f) = run[0];
        keep[f as usize] = a != b && b != c;
    }
    keep
}

/// Splits `mesh` into manifold pieces, in order of their first face. Faces with a repeated
/// vertex and duplicated faces are left out.
pub fn split(
    mesh: &TriMesh,
    topo: &Topology,
    line_edges: &[bool],
    directions: Option<&[Vec3]>,
) -> Vec<Piece> {
    let nf = mesh.triangles.len();
    let keep = kept_faces(mesh);
    let valid = |f: usize| keep[f];
    // The two faces of edge `e` that the pieces keep, where it has exactly two.
    let valid_pair = |e: usize| -> Option<[u32; 2]> {
        let mut kept = topo
            .edge_faces(e)
            .iter()
            .copied()
            .filter(|&f| valid(f as usize));
        match (kept.next(), kept.next(), kept.next()) {
            (Some(a), Some(b), None) => Some([a, b]),
            _ => None,
        }
    };
    let raw_dir = |f: usize, e: usize| {
        let k = topo.face_edges[f].iter().position(|&x| x as usize == e);
        k.map(|k| (mesh.triangles[f][k], mesh.triangles[f][(k + 1) % 3]))
    };
    // Consistent orientation: faces are flipped to agree with their neighbours across
    // two-face edges, keeping the majority orientation of each component.
    let mut flip = vec![false; nf];
    let mut visited = vec![false; nf];
    for s in 0..nf {
        if !valid(s) || visited[s] {
            continue;
        }
        visited[s] = true;
        let mut stack = vec![s];
        let mut members = Vec::new();
        while let Some(f) = stack.pop() {
            members.push(f);
            for &e in &topo.face_edges[f] {
                let e = e as usize;
                let Some([a, b]) = valid_pair(e) else {
                    continue;
                };
                let g = if a as usize == f { b } else { a } as usize;
                if visited[g] {
                    continue;
                }
                let agree = matches!((raw_dir(f, e), raw_dir(g, e)),
                    (Some((p, q)), Some((r, t))) if p == t && q == r);
                flip[g] = if agree { flip[f] } else { !flip[f] };
                visited[g] = true;
                stack.push(g);
            }
        }
        if 2 * members.iter().filter(|&&f| flip[f]).count() > members.len() {
            for f in members {
                flip[f] = !flip[f];
            }
        }
    }
    let joining = |e: usize| -> bool {
        match valid_pair(e) {
            Some([f1, f2]) => {
                let dir = |f: u32| {
                    let f = f as usize;
                    raw_dir(f, e).map(|(a, b)| if flip[f] { (b, a) } else { (a, b) })
                };
                matches!((dir(f1), dir(f2)), (Some((a, b)), Some((c, d))) if a == d && b == c)
            }
            _ => false,
        }
    };
    let join: Vec<bool> = (0..topo.edge_count()).map(joining).collect();
    let mut fparent: Vec<u32> = (0..nf as u32).collect();
    // Corner (f, k) has index 3 f + k.
    let mut cparent: Vec<u32> = (0..3 * nf as u32).collect();
    let corner_of = |f: u32, v: u32| -> u32 {
        let k = mesh.triangles[f as usize]
            .iter()
            .position(|&x| x == v)
            .unwrap_or(0);
        3 * f + k as u32
    };
    for (e, _) in join.iter().enumerate().filter(|(_, j)| **j) {
        let fs = topo.edge_faces(e);
        union(&mut fparent, fs[0], fs[1]);
        for v in topo.edges[e] {
            union(&mut cparent, corner_of(fs[0], v), corner_of(fs[1], v));
        }
    }
    let mut piece_of_root = vec![u32::MAX; nf];
    // Per piece: positions, triangles and the input face of each triangle.
    type Parts = (Vec<Vec3>, Vec<[u32; 3]>, Vec<usize>);
    let mut pieces: Vec<Parts> = Vec::new();
    let mut local = vec![u32::MAX; 3 * nf];
    for f in 0..nf {
        if !valid(f) {
            continue;
        }
        let r = find(&mut fparent, f as u32) as usize;
        if piece_of_root[r] == u32::MAX {
            piece_of_root[r] = pieces.len() as u32;
            pieces.push((Vec::new(), Vec::new(), Vec::new()));
        }
        let pc = &mut pieces[piece_of_root[r] as usize];
        let mut tri = [0u32; 3];
        for (k, corner) in tri.iter_mut().enumerate() {
            let cr = find(&mut cparent, (3 * f + k) as u32) as usize;
            if local[cr] == u32::MAX {
                local[cr] = pc.0.len() as u32;
                pc.0.push(mesh.positions[mesh.triangles[f][k] as usize]);
            }
            *corner = local[cr];
        }
        pc.1.push(tri);
        pc.2.push(f);
    }
    pieces
        .into_iter()
        .map(|(positions, triangles, faces)| {
            let mut lines = HashSet::new();
            for (lf, &f) in faces.iter().enumerate() {
                for k in 0..3 {
                    let e = topo.face_edges[f][k] as usize;
                    if !join[e] || line_edges.get(e).copied().unwrap_or(false) {
                        let (a, b) = (triangles[lf][k], triangles[lf][(k + 1) % 3]);
                        lines.insert([a.min(b), a.max(b)]);
                    }
                }
            }
            let triangles = triangles
                .iter()
                .zip(&faces)
                .map(|(&[a, b, c], &f)| if flip[f] { [a, c, b] } else { [a, b, c] })
                .collect();
            Piece {
                mesh: TriMesh {
                    positions,
                    triangles,
                },
                lines,
                directions: directions.map(|d| {
                    faces
                        .iter()
                        .map(|&f| d.get(f).copied().unwrap_or(Vec3::ZERO))
                        .collect()
                }),
                source_faces: faces.iter().map(|&f| f as u32).collect(),
            }
        })
        .collect()
}
