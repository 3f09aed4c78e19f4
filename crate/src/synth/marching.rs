//! Marching tetrahedra: the zero set of a signed distance function on a grid, each cell
//! split into the six tetrahedra of the Kuhn (Freudenthal) triangulation. The split is the
//! same in every cell, so neighbouring cells agree on their faces and the surface is crack
//! free: closed and manifold wherever the function is positive on the grid's border. This is
//! the "marching cubes of the SDF" tessellation of issue 6 (the look of scans, voxel
//! remeshes and AI-generated meshes).

use std::collections::HashMap;

use glam::Vec3;

use crate::mesh::{Aabb, TriMesh};

/// The six tetrahedra of a cell as corner numbers (bit 0 = +x, bit 1 = +y, bit 2 = +z): the
/// monotone paths from corner 0 to corner 7.
const TETS: [[usize; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 1, 5, 7],
    [0, 2, 3, 7],
    [0, 2, 6, 7],
    [0, 4, 5, 7],
    [0, 4, 6, 7],
];

/// The zero set of `sdf` inside `bounds` (padded by two cells) on a grid of cell size `cell`
/// per axis (enlarged if the grid would exceed ~8M points), oriented with normals towards
/// positive values. Values closer to zero than a
/// thousandth of a cell are pushed off zero, so no vertex sits on a grid point and no
/// triangle is degenerate.
pub(crate) fn marching_tetrahedra(sdf: &dyn Fn(Vec3) -> f32, bounds: &Aabb, cell: Vec3) -> TriMesh {
    // At most ~8M grid points: coarser cells rather than an unbounded allocation.
    let extent = bounds.max - bounds.min + cell * 4.0;
    let points = (extent / cell).ceil() + Vec3::ONE;
    let cell = cell * (points.x * points.y * points.z / 8.0e6).cbrt().max(1.0);
    let origin = bounds.min - cell * 2.0;
    let size = bounds.max - bounds.min + cell * 4.0;
    let n = [
        (size.x / cell.x).ceil() as usize + 1,
        (size.y / cell.y).ceil() as usize + 1,
        (size.z / cell.z).ceil() as usize + 1,
    ];
    let eps = 1e-3 * cell.min_element();
    let point =
        |i: usize, j: usize, k: usize| origin + Vec3::new(i as f32, j as f32, k as f32) * cell;
    let id = |i: usize, j: usize, k: usize| i + n[0] * (j + n[1] * k);
    let mut values = vec![0f32; n[0] * n[1] * n[2]];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let v = sdf(point(i, j, k));
                values[id(i, j, k)] = if v.abs() < eps {
                    if v < 0.0 {
                        -eps
                    } else {
                        eps
                    }
                } else {
                    v
                };
            }
        }
    }
    let mut positions: Vec<Vec3> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut on_edge: HashMap<(usize, usize), u32> = HashMap::new();
    for k in 0..n[2] - 1 {
        for j in 0..n[1] - 1 {
            for i in 0..n[0] - 1 {
                let corner: [usize; 8] = std::array::from_fn(|c| {
                    id(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1))
                });
                let inside = corner.iter().filter(|&&g| values[g] < 0.0).count();
                if inside == 0 || inside == 8 {
                    continue;
                }
                let pos = |c: usize| point(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
                for tet in TETS {
                    let g = tet.map(|c| corner[c]);
                    let p = tet.map(pos);
                    let mut vertex = |a: usize, b: usize| -> u32 {
                        let key = (g[a].min(g[b]), g[a].max(g[b]));
                        *on_edge.entry(key).or_insert_with(|| {
                            let (va, vb) = (values[g[a]], values[g[b]]);
                            let t = va / (va - vb);
                            positions.push(p[a] + (p[b] - p[a]) * t);
                            positions.len() as u32 - 1
                        })
                    };
                    let (neg, posi): (Vec<usize>, Vec<usize>) =
                        (0..4).partition(|&c| values[g[c]] < 0.0);
                    let tris: Vec<[u32; 3]> = match (neg.as_slice(), posi.as_slice()) {
                        ([a], [b, c, d]) | ([b, c, d], [a]) => {
                            vec![[vertex(*a, *b), vertex(*a, *c), vertex(*a, *d)]]
                        }
                        ([a, b], [c, d]) => {
                            let (ac, ad, bd, bc) = (
                                vertex(*a, *c),
                                vertex(*a, *d),
                                vertex(*b, *d),
                                vertex(*b, *c),
                            );
                            vec![[ac, ad, bd], [ac, bd, bc]]
                        }
                        _ => Vec::new(),
                    };
                    if tris.is_empty() {
                        continue;
                    }
                    let centroid =
                        |s: &[usize]| s.iter().map(|&c| p[c]).sum::<Vec3>() / s.len() as f32;
                    let outward = centroid(&posi) - centroid(&neg);
                    for t in tris {
                        let [a, b, c] = t.map(|v| positions[v as usize]);
                        if (b - a).cross(c - a).dot(outward) < 0.0 {
                            triangles.push([t[0], t[2], t[1]]);
                        } else {
                            triangles.push(t);
                        }
                    }
                }
            }
        }
    }
    TriMesh {
        positions,
        triangles,
    }
}
