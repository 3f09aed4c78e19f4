//! Lattice stations along the structure lines (TopGen Section 4.3: a lattice line runs
//! through every structure line and junctions are lattice points). Each chain of line
//! vertices between two corners (or each closed line loop) is divided into a whole number of
//! equal steps close to the lattice spacing; every line vertex gets the station nearest to
//! it as its fixed lattice point, so the lattice along a line can never drift off the
//! corners at its ends (the Instant Meshes position field alone, Jakob et al. 2015 Section
//! 4, leaves such misfits as defects next to corners).

use std::collections::HashSet;

use glam::Vec3;

use super::hierarchy::Constraint;

/// The vertex chains along the line edges: from corner to corner, then the closed loops.
fn chains(n: usize, constraint: &[Constraint], lines: &HashSet<[u32; 2]>) -> Vec<Vec<usize>> {
    let mut sorted: Vec<[u32; 2]> = lines.iter().copied().collect();
    sorted.sort_unstable();
    let mut nbrs: Vec<Vec<usize>> = vec![Vec::new(); n];
    for [a, b] in sorted {
        nbrs[a as usize].push(b as usize);
        nbrs[b as usize].push(a as usize);
    }
    let is_line = |v: usize| matches!(constraint[v], Constraint::Line(_));
    let mut used: HashSet<(usize, usize)> = HashSet::new();
    let mut out = Vec::new();
    let starts = (0..n)
        .filter(|&v| !is_line(v))
        .chain((0..n).filter(|&v| is_line(v)));
    for s in starts {
        for k in 0..nbrs[s].len() {
            let first = nbrs[s][k];
            if !used.insert((s.min(first), s.max(first))) {
                continue;
            }
            let mut chain = vec![s, first];
            let (mut prev, mut cur) = (s, first);
            while is_line(cur) && cur != s && chain.len() <= n {
                let Some(&next) = nbrs[cur].iter().find(|&&x| x != prev) else {
                    break;
                };
                if !used.insert((cur.min(next), cur.max(next))) {
                    break;
                }
                chain.push(next);
                prev = cur;
                cur = next;
            }
            out.push(chain);
        }
    }
    out
}

/// The fixed lattice point of every line vertex (`None` elsewhere) for lattice `scale`.
pub fn line_stations(
    p: &[Vec3],
    constraint: &[Constraint],
    lines: &HashSet<[u32; 2]>,
    scale: f32,
) -> Vec<Option<Vec3>> {
    let mut out: Vec<Option<Vec3>> = vec![None; p.len()];
    for chain in chains(p.len(), constraint, lines) {
        let mut t = vec![0.0f32; chain.len()];
        for i in 1..chain.len() {
            t[i] = t[i - 1] + p[chain[i - 1]].distance(p[chain[i]]);
        }
        let total = t[chain.len() - 1];
        if total <= 0.0 {
            continue;
        }
        let steps = (total / scale).round().max(1.0);
        let step = total / steps;
        let at = |s: f32| -> Vec3 {
            let i = t.partition_point(|&x| x < s).clamp(1, chain.len() - 1);
            let (t0, t1) = (t[i - 1], t[i]);
            let w = if t1 > t0 { (s - t0) / (t1 - t0) } else { 0.0 };
            p[chain[i - 1]].lerp(p[chain[i]], w.clamp(0.0, 1.0))
        };
        for (i, &v) in chain.iter().enumerate() {
            if matches!(constraint[v], Constraint::Line(_)) && out[v].is_none() {
                out[v] = Some(at((t[i] / step).round() * step));
            }
        }
    }
    out
}

/// The lattice spacing in [0.92, 1.08] x `scale` that divides the line chains best into
/// whole steps (least squares over the chains longer than half a step); `scale` itself
/// without lines.
pub fn fit_scale(
    p: &[Vec3],
    constraint: &[Constraint],
    lines: &HashSet<[u32; 2]>,
    scale: f32,
) -> f32 {
    let lengths: Vec<f32> = chains(p.len(), constraint, lines)
        .iter()
        .map(|c| c.windows(2).map(|w| p[w[0]].distance(p[w[1]])).sum::<f32>())
        .filter(|l| *l > 0.5 * scale)
        .collect();
    if lengths.is_empty() {
        return scale;
    }
    let cost = |s: f32| -> f32 {
        lengths
            .iter()
            .map(|l| {
                let x = l / s;
                (x - x.round()) * (x - x.round())
            })
            .sum()
    };
    let mut best = (cost(scale), scale);
    for i in 0..=160 {
        let s = scale * (0.92 + 0.16 * i as f32 / 160.0);
        let c = cost(s);
        if c < best.0 - 1e-6 {
            best = (c, s);
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_straight_line_gets_equal_steps_between_its_corners() {
        let p: Vec<Vec3> = (0..=20)
            .map(|i| Vec3::new(i as f32 * 0.1, 0.0, 0.0))
            .collect();
        let mut c = vec![Constraint::Line(Vec3::X); 21];
        c[0] = Constraint::Corner;
        c[20] = Constraint::Corner;
        let lines: HashSet<[u32; 2]> = (0..20).map(|i| [i, i + 1]).collect();
        let s = line_stations(&p, &c, &lines, 0.45);
        // 2.0 / 0.45 rounds to 4 steps of 0.5.
        assert_eq!(s[1], Some(Vec3::ZERO));
        assert!((s[4].unwrap().x - 0.5).abs() < 1e-5);
        assert!((s[19].unwrap().x - 2.0).abs() < 1e-5);
        assert!(s[0].is_none());
    }
}
