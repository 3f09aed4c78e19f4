//! Clean-up of the extracted polygons before the quad split: pairs of adjacent triangles
//! are merged into quads where that lowers the valence of the two vertices they share
//! (the position-field defects of Instant Meshes, Jakob et al. 2015, Section 5.3, show up as
//! such triangle pairs next to valence-5 vertices). Merging removes one edge between two
//! faces, so the mesh stays closed, manifold and oriented.

use std::collections::HashMap;

/// Merges adjacent triangle pairs whose shared edge joins two vertices of valence >= 5.
pub fn merge_triangle_pairs(faces: &mut Vec<Vec<u32>>, vertex_count: usize) {
    let mut valence = vec![0usize; vertex_count];
    let mut half: HashMap<(u32, u32), usize> = HashMap::new();
    for (fi, f) in faces.iter().enumerate() {
        for i in 0..f.len() {
            valence[f[i] as usize] += 1;
            half.insert((f[i], f[(i + 1) % f.len()]), fi);
        }
    }
    let mut cand: Vec<(usize, u32, u32, usize, usize)> = Vec::new();
    for (fi, f) in faces.iter().enumerate() {
        if f.len() != 3 {
            continue;
        }
        for i in 0..3 {
            let (a, b) = (f[i], f[(i + 1) % 3]);
            if let Some(&gi) = half.get(&(b, a)) {
                if gi > fi && faces[gi].len() == 3 {
                    cand.push((valence[a as usize] + valence[b as usize], a, b, fi, gi));
                }
            }
        }
    }
    cand.sort_by(|x, y| y.0.cmp(&x.0).then(x.3.cmp(&y.3)).then(x.4.cmp(&y.4)));
    let mut used = vec![false; faces.len()];
    let mut merged: Vec<(usize, Vec<u32>)> = Vec::new();
    for &(_, a, b, fi, gi) in &cand {
        if used[fi] || used[gi] || valence[a as usize] < 5 || valence[b as usize] < 5 {
            continue;
        }
        let c = faces[fi].iter().copied().find(|&v| v != a && v != b);
        let d = faces[gi].iter().copied().find(|&v| v != a && v != b);
        let (Some(c), Some(d)) = (c, d) else { continue };
        if c == d {
            continue;
        }
        used[fi] = true;
        used[gi] = true;
        valence[a as usize] -= 1;
        valence[b as usize] -= 1;
        merged.push((fi, vec![a, d, b, c]));
    }
    let mut replaced: HashMap<usize, Vec<u32>> = merged.into_iter().collect();
    let old = std::mem::take(faces);
    for (fi, f) in old.into_iter().enumerate() {
        if let Some(q) = replaced.remove(&fi) {
            faces.push(q);
        } else if !used[fi] {
            faces.push(f);
        }
    }
}
