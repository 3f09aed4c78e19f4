//! Triangulation of a planar polygon with holes by ear clipping, holes first bridged into
//! the outer loop: the caps of extrusions, made only of the outline's vertices, with the
//! long thin triangles of a CAD export.

use glam::Vec2;

/// Triangles (indices into the concatenation of `loops`) covering the region bounded by
/// `loops`: the first counter-clockwise, the others clockwise holes inside it. Triangles
/// are counter-clockwise.
pub(crate) fn triangulate(loops: &[Vec<Vec2>]) -> Vec<[usize; 3]> {
    let mut points = Vec::new();
    let mut rings: Vec<Vec<usize>> = Vec::new();
    for l in loops {
        let base = points.len();
        points.extend_from_slice(l);
        rings.push((base..base + l.len()).collect());
    }
    let Some((outer, holes)) = rings.split_first() else {
        return Vec::new();
    };
    let mut polygon = outer.clone();
    let mut holes: Vec<Vec<usize>> = holes.to_vec();
    holes.sort_by(|a, b| max_x(&points, b).total_cmp(&max_x(&points, a)));
    for (h, hole) in holes.iter().enumerate() {
        let Some(m) =
            (0..hole.len()).max_by(|&a, &b| points[hole[a]].x.total_cmp(&points[hole[b]].x))
        else {
            continue;
        };
        let pm = points[hole[m]];
        let mut order: Vec<usize> = (0..polygon.len()).collect();
        order.sort_by(|&a, &b| {
            points[polygon[a]]
                .distance_squared(pm)
                .total_cmp(&points[polygon[b]].distance_squared(pm))
        });
        let visible = order.into_iter().find(|&k| {
            let pk = points[polygon[k]];
            let edges = ring_edges(&polygon).chain(holes[h..].iter().flat_map(|r| ring_edges(r)));
            !edges
                .map(|(a, b)| (points[a], points[b]))
                .any(|(a, b)| crosses(pm, pk, a, b))
        });
        let Some(k) = visible else {
            continue;
        };
        let mut merged = polygon[..=k].to_vec();
        merged.extend((0..=hole.len()).map(|i| hole[(m + i) % hole.len()]));
        merged.extend_from_slice(&polygon[k..]);
        polygon = merged;
    }
    ear_clip(&points, polygon)
}

fn max_x(points: &[Vec2], ring: &[usize]) -> f32 {
    ring.iter().map(|&i| points[i].x).fold(f32::MIN, f32::max)
}

fn ring_edges(ring: &[usize]) -> impl Iterator<Item = (usize, usize)> + '_ {
    (0..ring.len()).map(move |i| (ring[i], ring[(i + 1) % ring.len()]))
}

fn cross(o: Vec2, a: Vec2, b: Vec2) -> f32 {
    (a - o).perp_dot(b - o)
}

/// Whether segments p-q and a-b cross at a point other than a shared end.
fn crosses(p: Vec2, q: Vec2, a: Vec2, b: Vec2) -> bool {
    if p == a || p == b || q == a || q == b {
        return false;
    }
    let (d1, d2) = (cross(p, q, a), cross(p, q, b));
    let (d3, d4) = (cross(a, b, p), cross(a, b, q));
    (d1 > 0.0) != (d2 > 0.0) && (d3 > 0.0) != (d4 > 0.0)
}

/// Ear clipping of a simple (possibly bridged) counter-clockwise polygon.
fn ear_clip(points: &[Vec2], mut polygon: Vec<usize>) -> Vec<[usize; 3]> {
    let mut out = Vec::with_capacity(polygon.len().saturating_sub(2));
    while polygon.len() > 3 {
        let m = polygon.len();
        let corner = |k: usize| (polygon[(k + m - 1) % m], polygon[k], polygon[(k + 1) % m]);
        let is_ear = |k: usize| {
            let (a, b, c) = corner(k);
            let (pa, pb, pc) = (points[a], points[b], points[c]);
            if cross(pa, pb, pc) <= 1e-12 {
                return false;
            }
            !polygon.iter().any(|&j| {
                let p = points[j];
                p != pa
                    && p != pb
                    && p != pc
                    && cross(pa, pb, p) >= 0.0
                    && cross(pb, pc, p) >= 0.0
                    && cross(pc, pa, p) >= 0.0
            })
        };
        // Without an ear (only possible through rounding), clip the most convex corner.
        let k = (0..m).find(|&k| is_ear(k)).unwrap_or_else(|| {
            (0..m)
                .max_by(|&x, &y| {
                    let area = |k: usize| {
                        let (a, b, c) = corner(k);
                        cross(points[a], points[b], points[c])
                    };
                    area(x).total_cmp(&area(y))
                })
                .unwrap_or(0)
        });
        let (a, b, c) = corner(k);
        out.push([a, b, c]);
        polygon.remove(k);
    }
    if let [a, b, c] = polygon[..] {
        out.push([a, b, c]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(points: &[Vec2], t: &[[usize; 3]]) -> f32 {
        t.iter()
            .map(|&[a, b, c]| 0.5 * cross(points[a], points[b], points[c]))
            .sum()
    }

    #[test]
    fn square_with_a_square_hole() {
        let outer = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(4.0, 0.0),
            Vec2::new(4.0, 4.0),
            Vec2::new(0.0, 4.0),
        ];
        let hole = vec![
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 3.0),
            Vec2::new(3.0, 3.0),
            Vec2::new(3.0, 1.0),
        ];
        let t = triangulate(&[outer.clone(), hole.clone()]);
        let points: Vec<Vec2> = outer.into_iter().chain(hole).collect();
        assert_eq!(t.len(), 8);
        assert!((area(&points, &t) - 12.0).abs() < 1e-4);
        assert!(t
            .iter()
            .all(|&[a, b, c]| cross(points[a], points[b], points[c]) > 0.0));
    }
}
