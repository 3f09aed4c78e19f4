//! Refinement of the input before field smoothing: Instant Meshes (Jakob et al. 2015,
//! Section 5) needs input edges shorter than the lattice spacing, so edges longer than a
//! bound are split at their midpoints (conforming 1-to-2/3/4 splits per triangle, at most 12
//! rounds). Structure-line edges stay line edges in both halves.

use std::collections::{HashMap, HashSet};

use glam::Vec3;

/// Splits the edges of (`positions`, `triangles`) longer than `max_len`; `lines` (sorted
/// vertex pairs) is updated to the split edges.
pub fn refine(
    positions: &mut Vec<Vec3>,
    triangles: &mut Vec<[u32; 3]>,
    lines: &mut HashSet<[u32; 2]>,
    max_len: f32,
) {
    let max2 = max_len * max_len;
    for _ in 0..12 {
        let mut mids: HashMap<[u32; 2], u32> = HashMap::new();
        let mut any = false;
        let mut out = Vec::with_capacity(triangles.len());
        for t in triangles.iter() {
            let mut m = [u32::MAX; 3];
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if positions[a as usize].distance_squared(positions[b as usize]) > max2 {
                    let key = [a.min(b), a.max(b)];
                    m[k] = *mids.entry(key).or_insert_with(|| {
                        positions.push((positions[a as usize] + positions[b as usize]) * 0.5);
                        let v = positions.len() as u32 - 1;
                        if lines.remove(&key) {
                            lines.insert([key[0].min(v), key[0].max(v)]);
                            lines.insert([key[1].min(v), key[1].max(v)]);
                        }
                        v
                    });
                    any = true;
                }
            }
            let marked = m.iter().filter(|&&x| x != u32::MAX).count();
            match marked {
                0 => out.push(*t),
                1 => {
                    let k = m.iter().position(|&x| x != u32::MAX).unwrap_or(0);
                    let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                    out.push([a, m[k], c]);
                    out.push([m[k], b, c]);
                }
                2 => {
                    let k = m.iter().position(|&x| x == u32::MAX).unwrap_or(0);
                    // Unmarked edge k runs c -> a; edges a -> b and b -> c are split.
                    let (c, a, b) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                    let (mab, mbc) = (m[(k + 1) % 3], m[(k + 2) % 3]);
                    out.push([mab, b, mbc]);
                    out.push([a, mab, mbc]);
                    out.push([a, mbc, c]);
                }
                _ => {
                    let [a, b, c] = *t;
                    out.push([a, m[0], m[2]]);
                    out.push([m[0], b, m[1]]);
                    out.push([m[2], m[1], c]);
                    out.push([m[0], m[1], m[2]]);
                }
            }
        }
        *triangles = out;
        if !any {
            break;
        }
    }
}
