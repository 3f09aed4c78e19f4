//! Welding of duplicate vertices. glTF splits vertices at UV and normal seams; unless they
//! are merged again the edge topology is wrong (seams look like open boundaries).

use std::collections::HashMap;

use glam::Vec3;

/// Merges vertices closer than `tolerance` (absolute distance), keeping the first of each
/// group, and drops vertices no triangle uses. Returns the new positions and the old -> new
/// vertex map (`u32::MAX` for a dropped vertex). Deterministic: the result depends only on
/// the input order. Expected O(n) with a uniform hash grid of cell size `tolerance`.
pub fn weld(positions: &[Vec3], triangles: &[[u32; 3]], tolerance: f32) -> (Vec<Vec3>, Vec<u32>) {
    let mut used = vec![false; positions.len()];
    for t in triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    // With a zero tolerance only bit-identical positions merge: key by the bits.
    let exact = tolerance <= 0.0;
    let key = |p: Vec3| -> [i64; 3] {
        if exact {
            return p.to_array().map(|c| (c + 0.0).to_bits() as i64);
        }
        let q = p / tolerance;
        [q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64]
    };
    let reach = if exact { 0 } else { 1 };
    // foldhash: the grid's lookups (27 per vertex) were half of a 100K-triangle import
    // with SipHash. Its seed differs from map to map (stack address and a global counter,
    // as foldhash seeds itself without std), so no input can be made to collide on purpose.
    let mut grid: HashMap<[i64; 3], Vec<u32>, foldhash::fast::RandomState> = HashMap::default();
    let mut remap = vec![u32::MAX; positions.len()];
    let mut out: Vec<Vec3> = Vec::new();
    let tol2 = tolerance * tolerance;
    for (i, &p) in positions.iter().enumerate() {
        if !used[i] {
            continue;
        }
        let k = key(p);
        let mut found = None;
        'search: for dx in -reach..=reach {
            for dy in -reach..=reach {
                for dz in -reach..=reach {
                    let cell = [
                        k[0].wrapping_add(dx),
                        k[1].wrapping_add(dy),
                        k[2].wrapping_add(dz),
                    ];
                    if let Some(list) = grid.get(&cell) {
                        if let Some(&j) = list
                            .iter()
                            .find(|&&j| out[j as usize].distance_squared(p) <= tol2)
                        {
                            found = Some(j);
                            break 'search;
                        }
                    }
                }
            }
        }
        remap[i] = match found {
            Some(j) => j,
            None => {
                let j = out.len() as u32;
                out.push(p);
                grid.entry(k).or_default().push(j);
                j
            }
        };
    }
    (out, remap)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn welds_seam_duplicates_and_drops_unused() {
        let p = vec![
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            Vec3::new(1.0, 1e-7, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::splat(9.0),
        ];
        let (q, map) = weld(&p, &[[0, 1, 2], [3, 4, 2]], 1e-5);
        assert_eq!(q.len(), 4);
        assert_eq!(map[3], map[1]);
        assert_eq!(map[5], u32::MAX);
    }
}
