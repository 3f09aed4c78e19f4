//! Farthest point sampling (TopGen Section 4.1, the anchors of the Dual Cross-Attention):
//! exact, O(N·k) time and O(N) memory with a running nearest-anchor distance per point,
//! stored structure-of-arrays so the distance loop vectorises.

use glam::Vec3;

use super::{PointSet, SampleConfig, Ses};
use crate::rng::Rng;

/// Exact farthest point sampling: the indices of `min(k, points.len())` points, the first
/// drawn from `seed`, each next one the point farthest (squared Euclidean distance) from
/// all chosen so far; ties go to the smaller index and no index repeats, even among
/// duplicate points (a point with a NaN coordinate counts as infinitely far). O(N·k) time,
/// O(N) memory, deterministic for `seed`.
pub fn fps(points: &[Vec3], k: usize, seed: u64) -> Vec<u32> {
    let n = points.len();
    let k = k.min(n);
    if k == 0 {
        return Vec::new();
    }
    let xs: Vec<f32> = points.iter().map(|p| p.x).collect();
    let ys: Vec<f32> = points.iter().map(|p| p.y).collect();
    let zs: Vec<f32> = points.iter().map(|p| p.z).collect();
    let mut current = Rng::new(seed).below(n);
    let mut nearest = vec![f32::INFINITY; n];
    let mut chosen = Vec::with_capacity(k);
    loop {
        chosen.push(current as u32);
        nearest[current] = f32::NEG_INFINITY;
        if chosen.len() == k {
            return chosen;
        }
        let c = [xs[current], ys[current], zs[current]];
        let far = update(&mut nearest, [&xs, &ys, &zs], c);
        current = nearest.iter().position(|&d| d == far).unwrap_or(current);
    }
}

/// Lanes of the distance loop: independent running maxima the compiler can vectorise.
const LANES: usize = 8;

/// Lowers each `nearest[i]` to the squared distance from point i (coordinates in `xyz`) to
/// `c` and returns the largest value of `nearest` afterwards.
fn update(nearest: &mut [f32], xyz: [&[f32]; 3], c: [f32; 3]) -> f32 {
    let [xs, ys, zs] = xyz;
    let mut lanes = [f32::NEG_INFINITY; LANES];
    let whole = nearest.len() / LANES * LANES;
    let (head, tail) = nearest.split_at_mut(whole);
    let one = |d: &mut f32, x: f32, y: f32, z: f32| {
        let (dx, dy, dz) = (x - c[0], y - c[1], z - c[2]);
        *d = d.min(dx * dx + dy * dy + dz * dz);
        *d
    };
    for (i, d) in head.chunks_exact_mut(LANES).enumerate() {
        let o = i * LANES;
        let (x, y, z) = (&xs[o..o + LANES], &ys[o..o + LANES], &zs[o..o + LANES]);
        for j in 0..LANES {
            lanes[j] = lanes[j].max(one(&mut d[j], x[j], y[j], z[j]));
        }
    }
    let mut far = lanes.iter().fold(f32::NEG_INFINITY, |a, &b| a.max(b));
    for (j, d) in tail.iter_mut().enumerate() {
        let i = whole + j;
        far = far.max(one(d, xs[i], ys[i], zs[i]));
    }
    far
}

/// The anchors P_s = FPS(P_u, N_u) ∪ FPS(P_a, N_a) of TopGen Section 4.1: the uniform
/// anchors first, then the salient ones, so rows `0..N_u` and `N_u..N_u + N_a` of the
/// result are the two halves. The two FPS runs use seeds derived from `config.seed`.
pub fn anchors(ses: &Ses, config: &SampleConfig) -> PointSet {
    let u = fps(
        &ses.uniform.positions,
        config.n_uniform_anchors,
        config.seed,
    );
    let a = fps(
        &ses.salient.positions,
        config.n_salient_anchors,
        config.seed ^ 0xA5A5_5A5A_F00D_CAFE,
    );
    let mut out = ses.uniform.select(&u);
    let salient = ses.salient.select(&a);
    out.positions.extend(salient.positions);
    out.normals.extend(salient.normals);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{shapes, Topology};
    use crate::sample::ses;

    /// The textbook definition with a full distance matrix: same start, same tie rule.
    fn brute_force(points: &[Vec3], k: usize, seed: u64) -> Vec<u32> {
        let n = points.len();
        let k = k.min(n);
        if k == 0 {
            return Vec::new();
        }
        let d: Vec<Vec<f32>> = points
            .iter()
            .map(|p| points.iter().map(|q| q.distance_squared(*p)).collect())
            .collect();
        let mut chosen = vec![Rng::new(seed).below(n)];
        while chosen.len() < k {
            let mut best = None;
            for i in (0..n).filter(|i| !chosen.contains(i)) {
                let di = chosen
                    .iter()
                    .map(|&j| d[i][j])
                    .fold(f32::INFINITY, f32::min);
                if best.is_none_or(|(_, bd)| di > bd) {
                    best = Some((i, di));
                }
            }
            chosen.push(best.map(|b| b.0).unwrap_or(0));
        }
        chosen.into_iter().map(|i| i as u32).collect()
    }

    fn cloud(n: usize, seed: u64) -> Vec<Vec3> {
        let mut r = Rng::new(seed);
        (0..n)
            .map(|_| Vec3::new(r.next_f32(), r.next_f32(), r.next_f32()))
            .collect()
    }

    #[test]
    fn equals_brute_force_on_small_sets() {
        for (n, k, seed) in [
            (1, 1, 0),
            (10, 3, 1),
            (50, 50, 2),
            (200, 40, 3),
            (120, 7, 4),
        ] {
            let p = cloud(n, seed);
            assert_eq!(fps(&p, k, seed), brute_force(&p, k, seed), "n {n} k {k}");
        }
        // A grid has many equal distances: ties must resolve the same way.
        let grid: Vec<Vec3> = (0..64)
            .map(|i| Vec3::new((i % 4) as f32, ((i / 4) % 4) as f32, (i / 16) as f32))
            .collect();
        assert_eq!(fps(&grid, 20, 5), brute_force(&grid, 20, 5));
    }

    #[test]
    fn edge_cases_and_duplicates() {
        assert!(fps(&[], 4, 0).is_empty());
        assert!(fps(&cloud(5, 0), 0, 0).is_empty());
        let mut all = fps(&cloud(5, 0), 9, 0);
        all.sort_unstable();
        assert_eq!(all, vec![0, 1, 2, 3, 4]);
        let mut same = fps(&[Vec3::ONE; 6], 6, 3);
        same.sort_unstable();
        assert_eq!(same, vec![0, 1, 2, 3, 4, 5]);
    }

    #[test]
    fn anchors_are_deterministic_and_ordered_uniform_then_salient() {
        let m = shapes::cube(3);
        let t = Topology::new(&m);
        let c = SampleConfig {
            n_desire: 1_000,
            n_uniform_anchors: 64,
            n_salient_anchors: 32,
            ..SampleConfig::default()
        };
        let s = ses(&m, &t, &c).unwrap();
        let a = anchors(&s, &c);
        assert_eq!(a.len(), 96);
        assert_eq!(a, anchors(&s, &c));
        assert!(s.uniform.positions.contains(&a.positions[0]));
        assert!(s.salient.positions.contains(&a.positions[95]));
        // FPS spreads out: 8 anchors from the uniform cube points reach far apart.
        let spread = fps(&s.uniform.positions, 8, 1);
        let min_gap = spread
            .iter()
            .flat_map(|&i| spread.iter().map(move |&j| (i, j)))
            .filter(|(i, j)| i != j)
            .map(|(i, j)| s.uniform.positions[i as usize].distance(s.uniform.positions[j as usize]))
            .fold(f32::INFINITY, f32::min);
        assert!(min_gap > 1.0, "{min_gap}");
    }
}
