//! Nearest-point queries on a triangle mesh through a uniform grid of triangle buckets.
//! Used by the metrics (Chamfer/Hausdorff distances, the input normal of the scaled
//! Jacobian, flip checks; DESIGN.md "Metrics") and by the remesher's projection step
//! (Instant Meshes, Jakob et al. 2015, Section 6: vertices are moved back onto the input).

use glam::Vec3;

use crate::mesh::TriMesh;

/// The nearest surface point found by [`Closest::query`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// The nearest point on the mesh.
    pub point: Vec3,
    /// The triangle it lies on.
    pub face: u32,
    /// Squared distance from the query point.
    pub distance_squared: f32,
}

/// A uniform grid over the bounding box of a mesh; each cell lists the triangles whose
/// bounding boxes overlap it. Queries search rings of cells outwards, so a query costs a
/// few cells near the surface.
#[derive(Debug, Clone)]
pub struct Closest {
    corners: Vec<[Vec3; 3]>,
    min: Vec3,
    cell: f32,
    dims: [usize; 3],
    offsets: Vec<u32>,
    items: Vec<u32>,
}

impl Closest {
    /// Builds the grid for `mesh` (about one triangle per cell on average).
    pub fn new(mesh: &TriMesh) -> Closest {
        let corners: Vec<[Vec3; 3]> = (0..mesh.triangles.len()).map(|f| mesh.corners(f)).collect();
        let (min, max) = match mesh.aabb() {
            Some(b) => (b.min, b.max),
            None => (Vec3::ZERO, Vec3::ZERO),
        };
        let ext = (max - min).max(Vec3::splat(1e-6));
        let target = (corners.len().max(1) as f32).clamp(1.0, 2.0e6);
        let volume = ext.x * ext.y * ext.z;
        let mut cell = (volume / target).cbrt();
        // Flat or thin meshes: bound the cell count along the longest axis.
        let longest = ext.max_element();
        cell = cell.max(longest / 256.0).max(1e-9);
        let dims = [0, 1, 2].map(|a| ((ext[a] / cell).ceil() as usize).clamp(1, 256));
        let cell_of = |p: Vec3| -> [usize; 3] {
            [0, 1, 2].map(|a| (((p[a] - min[a]) / cell).floor().max(0.0) as usize).min(dims[a] - 1))
        };
        let ncell = dims[0] * dims[1] * dims[2];
        let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(corners.len() * 2);
        for (f, c) in corners.iter().enumerate() {
            let lo = cell_of(c[0].min(c[1]).min(c[2]));
            let hi = cell_of(c[0].max(c[1]).max(c[2]));
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    for x in lo[0]..=hi[0] {
                        pairs.push(((x + dims[0] * (y + dims[1] * z)) as u32, f as u32));
                    }
                }
            }
        }
        let mut offsets = vec![0u32; ncell + 1];
        for &(c, _) in &pairs {
            offsets[c as usize + 1] += 1;
        }
        for i in 0..ncell {
            offsets[i + 1] += offsets[i];
        }
        let mut fill = offsets.clone();
        let mut items = vec![0u32; pairs.len()];
        for &(c, f) in &pairs {
            items[fill[c as usize] as usize] = f;
            fill[c as usize] += 1;
        }
        Closest {
            corners,
            min,
            cell,
            dims,
            offsets,
            items,
        }
    }

    /// The nearest point of the mesh to `p`; `None` for a mesh without triangles.
    pub fn query(&self, p: Vec3) -> Option<Hit> {
        self.query_where(p, |_| true)
    }

    /// The nearest point to `p` on the triangles that `accept` takes (by triangle index);
    /// `None` when it takes none.
    pub fn query_where(&self, p: Vec3, accept: impl Fn(u32) -> bool) -> Option<Hit> {
        if self.corners.is_empty() {
            return None;
        }
        let c = [0, 1, 2].map(|a| {
            (((p[a] - self.min[a]) / self.cell).floor().max(0.0) as usize).min(self.dims[a] - 1)
        });
        let mut best: Option<Hit> = None;
        let max_r = self.dims.iter().copied().max().unwrap_or(1);
        for r in 0..=max_r {
            let lo = c.map(|x| x.saturating_sub(r));
            let hi = [0, 1, 2].map(|a| (c[a] + r).min(self.dims[a] - 1));
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    for x in lo[0]..=hi[0] {
                        let ring = x.abs_diff(c[0]).max(y.abs_diff(c[1])).max(z.abs_diff(c[2]));
                        if ring != r {
                            continue;
                        }
                        let id = x + self.dims[0] * (y + self.dims[1] * z);
                        for &f in
                            &self.items[self.offsets[id] as usize..self.offsets[id + 1] as usize]
                        {
                            if !accept(f) {
                                continue;
                            }
                            let [a, b, cc] = self.corners[f as usize];
                            // The triangle's box is nearer than the triangle: a box no nearer
                            // than the best hit cannot hold a nearer point.
                            if let Some(h) = best {
                                let lo = a.min(b).min(cc);
                                let hi = a.max(b).max(cc);
                                let gap = (lo - p).max(p - hi).max(Vec3::ZERO);
                                if gap.length_squared() >= h.distance_squared {
                                    continue;
                                }
                            }
                            let q = closest_on_triangle(p, a, b, cc);
                            let d = q.distance_squared(p);
                            if best.is_none_or(|h| d < h.distance_squared) {
                                best = Some(Hit {
                                    point: q,
                                    face: f,
                                    distance_squared: d,
                                });
                            }
                        }
                    }
                }
            }
            if let Some(h) = best {
                // Cells outside this block are at least as far from p as the block's nearest
                // side (its cells span lo..=hi; sides at the grid's edge bound nothing).
                let mut reach = f32::INFINITY;
                for a in 0..3 {
                    if lo[a] > 0 {
                        reach = reach.min(p[a] - (self.min[a] + lo[a] as f32 * self.cell));
                    }
                    if hi[a] + 1 < self.dims[a] {
                        reach = reach.min(self.min[a] + (hi[a] + 1) as f32 * self.cell - p[a]);
                    }
                }
                let reach = reach.max(r as f32 * self.cell);
                if h.distance_squared <= reach * reach {
                    break;
                }
            }
        }
        best
    }
}

/// The point of triangle (a, b, c) nearest to p (Ericson, Real-Time Collision Detection 5.1.5),
/// computed in double precision: on a needle triangle (two long edges almost parallel) the
/// region tests and barycentric ratios cancel, and in single precision a point lying on the
/// triangle came out 1e-5 off it (of edges 0.047), so that a folded neighbour looked nearer
/// and the flip check called a face in the needle flipped.
pub fn closest_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    let (p, a, b, c) = (p.as_dvec3(), a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a.as_vec3();
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b.as_vec3();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v).as_vec3();
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c.as_vec3();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w).as_vec3();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w).as_vec3();
    }
    let denom = va + vb + vc;
    if denom.abs() < 1e-300 {
        return a.as_vec3();
    }
    let v = vb / denom;
    let w = vc / denom;
    (a + ab * v + ac * w).as_vec3()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;
    use crate::rng::Rng;

    #[test]
    fn a_point_on_a_needle_triangle_is_on_it() {
        // A needle of edges 0.047, 0.047 and 0.00085 and a point inside it (barycentric 0.58,
        // 0.21, 0.21): single precision put the nearest point 1.1e-5 away.
        let a = Vec3::new(0.18836474, -0.1839058, -0.09680813);
        let b = Vec3::new(0.21845731, -0.15422028, -0.075137146);
        let c = Vec3::new(0.2179283, -0.15452829, -0.07572436);
        let p = (a * 7.0 + b * 2.5 + c * 2.5) / 12.0;
        assert!(closest_on_triangle(p, a, b, c).distance(p) < 1e-7);
    }

    #[test]
    fn grid_matches_brute_force() {
        let m = shapes::torus(1.0, 0.3, 24, 12);
        let g = Closest::new(&m);
        let mut rng = Rng::new(3);
        for _ in 0..200 {
            let p = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 4.0 - 2.0;
            let brute = (0..m.triangle_count())
                .map(|f| {
                    let [a, b, c] = m.corners(f);
                    closest_on_triangle(p, a, b, c).distance_squared(p)
                })
                .fold(f32::INFINITY, f32::min);
            let h = g.query(p).unwrap();
            assert!(
                (h.distance_squared - brute).abs() < 1e-5,
                "{} {}",
                h.distance_squared,
                brute
            );
        }
    }

    #[test]
    fn filtered_queries_match_brute_force_over_the_accepted_triangles() {
        let m = shapes::torus(1.0, 0.3, 24, 12);
        let g = Closest::new(&m);
        let accept = |f: u32| f % 7 == 0;
        let mut rng = Rng::new(5);
        for _ in 0..200 {
            let p = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 4.0 - 2.0;
            let brute = (0..m.triangle_count())
                .filter(|&f| accept(f as u32))
                .map(|f| {
                    let [a, b, c] = m.corners(f);
                    closest_on_triangle(p, a, b, c).distance_squared(p)
                })
                .fold(f32::INFINITY, f32::min);
            let h = g.query_where(p, accept).unwrap();
            assert!(accept(h.face));
            assert!((h.distance_squared - brute).abs() < 1e-5);
        }
        assert!(g.query_where(Vec3::ZERO, |_| false).is_none());
    }
}
