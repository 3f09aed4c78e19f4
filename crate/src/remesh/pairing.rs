//! Triangle pairing for the fallback split (issue 4's contract on pieces the field pipeline
//! cannot remesh): adjacent triangles are merged into quads before every face is split into
//! quads ([`super::subdivide`]). A triangle's split leaves a valence-3 vertex at its centre
//! and keeps the input's vertex valences (about six); a merged pair's split puts a regular
//! vertex at its centre instead, and each merge takes one edge away from two input vertices,
//! so a triangulation whose triangles are all paired becomes a quad mesh whose vertices have
//! four edges on average. The pairs are a greedy matching of the dual graph, best-shaped
//! quads first, then augmenting paths that pair more of the triangles left alone (the idea
//! of Blossom-Quad, Remacle et al. 2012, without its optimal matching).

use std::collections::{HashMap, HashSet};

use glam::Vec3;

/// Least cosine between the normals of two triangles that may be merged (about 25°): a
/// sharper fold makes a quad whose split leaves its centre off the surface.
const MIN_FOLD_COS: f32 = 0.9;

/// Most deviation (radians) of a merged quad's corner angle from a right angle (75°, i.e.
/// corners of 15° to 165°): flatter or sharper corners are left as triangles. On pyvista's
/// airplane and ant at 5,000 quads, 60° left 157 and 955 irregular vertices, 75° 145 and
/// 857 (the ant's Chamfer distance 0.037 against 0.044, its scaled Jacobian 0.747 against
/// 0.741); folds of up to 45° or 60° instead of 25° did no better on both.
const MAX_CORNER_DEVIATION: f32 = 5.0 * std::f32::consts::PI / 12.0;

/// Most pairs that an alternating path of [`Search::augment`] passes through: the greedy
/// matching leaves triangles unpaired whose neighbours are all paired, and re-pairing along
/// such a path pairs two more triangles.
const AUGMENT_DEPTH: usize = 8;

/// An augmenting-path search on a matching of the triangles: `around` lists each triangle's
/// mergeable neighbours with their candidate; `mate` is the matching (neighbour, candidate);
/// `seen` marks the triangles of the current search (`stamp`).
struct Search<'a> {
    around: &'a [Vec<(usize, usize)>],
    mate: &'a mut [Option<(usize, usize)>],
    seen: Vec<u32>,
    stamp: u32,
}

impl Search<'_> {
    /// Pairs the unpaired triangle `t` by an alternating path through at most `depth`
    /// paired triangles ending at another unpaired one, re-pairing along it; whether it
    /// found one.
    fn augment(&mut self, t: usize, depth: usize) -> bool {
        let around = self.around;
        for &(u, k) in &around[t] {
            if self.seen[u] == self.stamp {
                continue;
            }
            self.seen[u] = self.stamp;
            let free = match self.mate[u] {
                None => true,
                Some((w, _)) if depth > 0 && self.seen[w] != self.stamp => {
                    self.seen[w] = self.stamp;
                    self.augment(w, depth - 1)
                }
                Some(_) => false,
            };
            if free {
                self.mate[t] = Some((u, k));
                self.mate[u] = Some((t, k));
                return true;
            }
        }
        false
    }
}

/// The corner angle at `p` between the edges to `a` and `b`.
fn corner(p: Vec3, a: Vec3, b: Vec3) -> f32 {
    (a - p).angle_between(b - p)
}

/// How far the quad `[a, d, b, c]` (the merge of triangles `(a, b, c)` and `(b, a, d)`) is
/// from a square: its largest corner deviation from a right angle, or `None` when it may not
/// be formed (the triangles fold by more than [`MIN_FOLD_COS`] allows, the quad is not convex
/// across its other diagonal, or a corner deviates more than [`MAX_CORNER_DEVIATION`]).
fn quad_shape(p: &[Vec3], a: u32, b: u32, c: u32, d: u32) -> Option<f32> {
    let [a, b, c, d] = [a, b, c, d].map(|v| p[v as usize]);
    let n1 = (b - a).cross(c - a).normalize_or_zero();
    let n2 = (a - b).cross(d - b).normalize_or_zero();
    if n1.dot(n2) < MIN_FOLD_COS {
        return None;
    }
    // Convex: the other diagonal (c, d) splits the quad into two triangles, (a, d, c) and
    // (d, b, c), facing the same way as the pair.
    let n = n1 + n2;
    if (d - a).cross(c - a).dot(n) <= 0.0 || (b - d).cross(c - d).dot(n) <= 0.0 {
        return None;
    }
    let deviation = [
        corner(a, d, c),
        corner(d, b, a),
        corner(b, c, d),
        corner(c, a, b),
    ]
    .iter()
    .map(|x| (x - std::f32::consts::FRAC_PI_2).abs())
    .fold(0.0f32, f32::max);
    (deviation <= MAX_CORNER_DEVIATION).then_some(deviation)
}

/// The faces of `triangles` (counter-clockwise, over `positions`) with adjacent pairs merged
/// into quads `[a, d, b, c]` (triangles `(a, b, c)` and `(b, a, d)`), best-shaped first; the
/// shared edge is never a structure line (`lines`, sorted pairs) nor an edge of more or
/// fewer than two triangles. Merged quads come first, in the order of their first triangle,
/// then the triangles left unpaired, in input order.
pub fn pair_triangles(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    lines: &HashSet<[u32; 2]>,
) -> Vec<Vec<u32>> {
    let mut uses: HashMap<[u32; 2], u32> = HashMap::new();
    let mut half: HashMap<(u32, u32), usize> = HashMap::new();
    for (t, f) in triangles.iter().enumerate() {
        for i in 0..3 {
            let (a, b) = (f[i], f[(i + 1) % 3]);
            *uses.entry([a.min(b), a.max(b)]).or_insert(0) += 1;
            half.insert((a, b), t);
        }
    }
    // (shape, first triangle, second triangle, the merged quad)
    let mut candidates: Vec<(f32, usize, usize, [u32; 4])> = Vec::new();
    for (t, f) in triangles.iter().enumerate() {
        for i in 0..3 {
            let (a, b, c) = (f[i], f[(i + 1) % 3], f[(i + 2) % 3]);
            let key = [a.min(b), a.max(b)];
            if uses.get(&key) != Some(&2) || lines.contains(&key) {
                continue;
            }
            let Some(&u) = half.get(&(b, a)) else {
                continue;
            };
            if u <= t {
                continue;
            }
            let Some(&d) = triangles[u].iter().find(|&&v| v != a && v != b) else {
                continue;
            };
            if d == c {
                continue;
            }
            if let Some(shape) = quad_shape(positions, a, b, c, d) {
                candidates.push((shape, t, u, [a, d, b, c]));
            }
        }
    }
    candidates.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    // Each triangle's mergeable neighbours, best-shaped first: (neighbour, candidate).
    let mut around: Vec<Vec<(usize, usize)>> = vec![Vec::new(); triangles.len()];
    for (k, &(_, t, u, _)) in candidates.iter().enumerate() {
        around[t].push((u, k));
        around[u].push((t, k));
    }
    let mut mate: Vec<Option<(usize, usize)>> = vec![None; triangles.len()];
    for (k, &(_, t, u, _)) in candidates.iter().enumerate() {
        if mate[t].is_none() && mate[u].is_none() {
            mate[t] = Some((u, k));
            mate[u] = Some((t, k));
        }
    }
    let mut search = Search {
        around: &around,
        mate: &mut mate,
        seen: vec![0; triangles.len()],
        stamp: 0,
    };
    for (t, options) in around.iter().enumerate() {
        if search.mate[t].is_none() && !options.is_empty() {
            search.stamp += 1;
            search.seen[t] = search.stamp;
            search.augment(t, AUGMENT_DEPTH);
        }
    }
    // The pairs in the order of their first triangle, then the triangles left unpaired.
    let mut faces: Vec<Vec<u32>> = mate
        .iter()
        .enumerate()
        .filter_map(|(t, m)| {
            m.filter(|&(u, _)| t < u)
                .map(|(_, k)| candidates[k].3.to_vec())
        })
        .collect();
    faces.extend(
        triangles
            .iter()
            .zip(&mate)
            .filter(|(_, m)| m.is_none())
            .map(|(f, _)| f.to_vec()),
    );
    faces
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    #[test]
    fn a_square_of_two_triangles_becomes_one_quad() {
        let p = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let faces = pair_triangles(&p, &[[0, 1, 2], [0, 2, 3]], &HashSet::new());
        assert_eq!(faces, vec![vec![2, 3, 0, 1]]);
        // A structure line on the diagonal keeps the two triangles.
        let lined = HashSet::from([[0, 2]]);
        assert_eq!(pair_triangles(&p, &[[0, 1, 2], [0, 2, 3]], &lined).len(), 2);
    }

    #[test]
    fn a_sharp_fold_is_not_merged() {
        let p = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
        ];
        let faces = pair_triangles(&p, &[[0, 1, 2], [0, 3, 1]], &HashSet::new());
        assert_eq!(faces.len(), 2);
    }

    #[test]
    fn a_sphere_keeps_every_triangle_once_and_pairs_most_of_them() {
        let m = shapes::sphere(3);
        let faces = pair_triangles(&m.positions, &m.triangles, &HashSet::new());
        let quads = faces.iter().filter(|f| f.len() == 4).count();
        let left = faces.iter().filter(|f| f.len() == 3).count();
        assert_eq!(2 * quads + left, m.triangle_count());
        assert!(2 * quads >= m.triangle_count() * 3 / 4, "{quads} pairs");
        // Every undirected edge is still used by two faces, in opposite directions.
        let mut directed = HashSet::new();
        for f in &faces {
            for i in 0..f.len() {
                assert!(directed.insert((f[i], f[(i + 1) % f.len()])));
            }
        }
        assert!(directed.iter().all(|&(a, b)| directed.contains(&(b, a))));
    }
}
