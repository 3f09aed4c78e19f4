//! Quadric error edge-collapse decimation (Garland and Heckbert), the "decimated" look of
//! issue 6: large triangles on flat parts, small ones on curved parts and creases. A
//! collapse is refused when it would break the manifold (the link condition), flip or
//! nearly flip a triangle, or make a sliver.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use glam::{DVec3, Vec3};

use crate::mesh::collapse::{ring, Quadric};
use crate::mesh::TriMesh;

/// `mesh` (closed manifold) simplified by edge collapses until it has at most `target`
/// triangles, or no collapse is allowed.
pub(crate) fn decimate(mesh: &TriMesh, target: usize) -> TriMesh {
    let mut pos: Vec<DVec3> = mesh.positions.iter().map(|p| p.as_dvec3()).collect();
    let mut tris = mesh.triangles.clone();
    let mut alive = vec![true; tris.len()];
    let mut faces_of: Vec<Vec<u32>> = vec![Vec::new(); pos.len()];
    for (f, t) in tris.iter().enumerate() {
        for &v in t {
            faces_of[v as usize].push(f as u32);
        }
    }
    let mut q = vec![Quadric::default(); pos.len()];
    for t in &tris {
        let [a, b, c] = t.map(|v| pos[v as usize]);
        let n = (b - a).cross(c - a);
        let area = n.length();
        if area > 0.0 {
            let plane = Quadric::plane(n / area, a, area);
            for &v in t {
                q[v as usize] = q[v as usize].add(&plane);
            }
        }
    }
    let mut version = vec![0u32; pos.len()];
    let mut heap = BinaryHeap::new();
    let push = |heap: &mut BinaryHeap<_>,
                q: &[Quadric],
                pos: &[DVec3],
                version: &[u32],
                a: u32,
                b: u32| {
        let (a, b) = (a.min(b), a.max(b));
        let (_, cost) = q[a as usize]
            .add(&q[b as usize])
            .best(pos[a as usize], pos[b as usize]);
        heap.push(Reverse((
            (cost as f32).to_bits(),
            a,
            b,
            version[a as usize],
            version[b as usize],
        )));
    };
    for t in &tris {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            if a < b {
                push(&mut heap, &q, &pos, &version, a, b);
            }
        }
    }
    let mut count = tris.len();
    while count > target {
        let Some(Reverse((_, a, b, va, vb))) = heap.pop() else {
            break;
        };
        if version[a as usize] != va || version[b as usize] != vb {
            continue;
        }
        let (au, bu) = (a as usize, b as usize);
        let shared: Vec<u32> = faces_of[au]
            .iter()
            .copied()
            .filter(|f| faces_of[bu].contains(f))
            .collect();
        if shared.len() != 2 {
            continue;
        }
        let (mut ra, mut rb) = (Vec::new(), Vec::new());
        ring(&faces_of, &tris, au, &mut ra);
        ring(&faces_of, &tris, bu, &mut rb);
        let common = ra.iter().filter(|v| rb.binary_search(v).is_ok()).count();
        if common != 2 {
            continue;
        }
        let merged = q[au].add(&q[bu]);
        let (x, _) = merged.best(pos[au], pos[bu]);
        let valid = [au, bu].iter().all(|&v| {
            faces_of[v].iter().all(|&f| {
                if shared.contains(&f) {
                    return true;
                }
                let t = tris[f as usize];
                let old = t.map(|w| pos[w as usize]);
                let new = t.map(|w| if w == a || w == b { x } else { pos[w as usize] });
                let n0 = (old[1] - old[0]).cross(old[2] - old[0]);
                let n1 = (new[1] - new[0]).cross(new[2] - new[0]);
                let min = min_angle(new.map(|p| p.as_vec3()));
                n0.normalize_or_zero().dot(n1.normalize_or_zero()) > 0.3 && min > 4f32.to_radians()
            })
        });
        if !valid {
            continue;
        }
        for &f in &shared {
            alive[f as usize] = false;
            count -= 1;
        }
        let moved: Vec<u32> = faces_of[bu].clone();
        for f in moved {
            if !alive[f as usize] {
                continue;
            }
            for w in &mut tris[f as usize] {
                if *w == b {
                    *w = a;
                }
            }
            faces_of[au].push(f);
        }
        faces_of[au].retain(|f| alive[*f as usize]);
        faces_of[au].sort_unstable();
        faces_of[au].dedup();
        faces_of[bu].clear();
        for &w in &ra {
            faces_of[w as usize].retain(|f| alive[*f as usize]);
        }
        for &w in &rb {
            faces_of[w as usize].retain(|f| alive[*f as usize]);
        }
        pos[au] = x;
        q[au] = merged;
        version[au] += 1;
        version[bu] += 1;
        ring(&faces_of, &tris, au, &mut ra);
        for &w in &ra {
            push(&mut heap, &q, &pos, &version, a, w);
        }
    }
    let mut remap = vec![u32::MAX; pos.len()];
    let mut positions = Vec::new();
    let mut triangles = Vec::with_capacity(count);
    for (f, t) in tris.iter().enumerate() {
        if !alive[f] {
            continue;
        }
        triangles.push(t.map(|v| {
            if remap[v as usize] == u32::MAX {
                remap[v as usize] = positions.len() as u32;
                positions.push(pos[v as usize].as_vec3());
            }
            remap[v as usize]
        }));
    }
    TriMesh {
        positions,
        triangles,
    }
}

/// Smallest angle (radians) of a triangle.
fn min_angle(t: [Vec3; 3]) -> f32 {
    let angle = |p: Vec3, q: Vec3, r: Vec3| (q - p).angle_between(r - p);
    angle(t[0], t[1], t[2])
        .min(angle(t[1], t[2], t[0]))
        .min(angle(t[2], t[0], t[1]))
}
