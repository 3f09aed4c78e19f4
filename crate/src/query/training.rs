//! Balanced subsampling of edge queries for training (TopGen Section 5.1: positive and
//! negative structure-line queries at a 1:2 ratio).

use crate::rng::Rng;

/// How many edge queries to draw per training mesh and at which class ratio (TopGen
/// Section 5.1).
#[derive(Debug, Clone, PartialEq)]
pub struct TrainingSample {
    /// Most queries drawn (the paper's N_e = 61,440).
    pub max_queries: usize,
    /// Negative (non-line) queries per positive (line) query; the paper uses 2.
    pub negatives_per_positive: usize,
    /// Seed of the draw.
    pub seed: u64,
}

impl Default for TrainingSample {
    fn default() -> Self {
        TrainingSample {
            max_queries: 61_440,
            negatives_per_positive: 2,
            seed: 0,
        }
    }
}

/// Edge indices for one training step, ascending, drawn without replacement from `labels`
/// (true = the edge is on a structure line). With r = `negatives_per_positive`, it keeps
/// p = min(#pos, max / (1 + r), ⌈#neg / r⌉) positives and min(#neg, r·p) negatives, so the
/// ratio is 1:r unless the negatives run out. When one class is absent the other is drawn
/// alone, up to `max_queries`; r = 0 draws positives only. Deterministic for `config.seed`.
pub fn training_edges(labels: &[bool], config: &TrainingSample) -> Vec<u32> {
    let mut pos: Vec<u32> = Vec::new();
    let mut neg: Vec<u32> = Vec::new();
    for (e, &l) in labels.iter().enumerate() {
        if l {
            pos.push(e as u32);
        } else {
            neg.push(e as u32);
        }
    }
    let max = config.max_queries;
    let r = config.negatives_per_positive;
    let (p, n) = if pos.is_empty() || neg.is_empty() {
        let p = pos.len().min(max);
        (p, neg.len().min(max - p))
    } else if r == 0 {
        (pos.len().min(max), 0)
    } else {
        let p = pos.len().min(max / (1 + r)).min(neg.len().div_ceil(r));
        (p, neg.len().min(r * p))
    };
    let mut rng = Rng::new(config.seed);
    let mut out = choose(&mut pos, p, &mut rng);
    out.extend(choose(&mut neg, n, &mut rng));
    out.sort_unstable();
    out
}

/// `k` items of `items` drawn without replacement (partial Fisher-Yates).
fn choose(items: &mut [u32], k: usize, rng: &mut Rng) -> Vec<u32> {
    for i in 0..k {
        let j = i + rng.below(items.len() - i);
        items.swap(i, j);
    }
    items[..k].to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(pos: usize, neg: usize) -> Vec<bool> {
        (0..pos + neg).map(|i| i < pos).collect()
    }

    fn split(l: &[bool], idx: &[u32]) -> (usize, usize) {
        let p = idx.iter().filter(|&&i| l[i as usize]).count();
        (p, idx.len() - p)
    }

    #[test]
    fn ratio_is_one_to_two() {
        let l = labels(100, 1_000);
        let idx = training_edges(&l, &TrainingSample::default());
        assert_eq!(split(&l, &idx), (100, 200));
        assert!(idx.windows(2).all(|w| w[0] < w[1]));
        let capped = TrainingSample {
            max_queries: 90,
            ..TrainingSample::default()
        };
        assert_eq!(split(&l, &training_edges(&l, &capped)), (30, 60));
        // Scarce negatives: the positives shrink to keep the ratio.
        let few = labels(100, 50);
        assert_eq!(
            split(&few, &training_edges(&few, &TrainingSample::default())),
            (25, 50)
        );
    }

    #[test]
    fn one_class_alone_and_determinism() {
        let none = vec![false; 500];
        let c = TrainingSample {
            max_queries: 120,
            ..TrainingSample::default()
        };
        assert_eq!(split(&none, &training_edges(&none, &c)), (0, 120));
        let all = vec![true; 50];
        assert_eq!(split(&all, &training_edges(&all, &c)), (50, 0));
        assert!(training_edges(&[], &c).is_empty());
        let only = TrainingSample {
            negatives_per_positive: 0,
            ..c.clone()
        };
        assert_eq!(
            split(&labels(10, 90), &training_edges(&labels(10, 90), &only)),
            (10, 0)
        );
        let l = labels(300, 3_000);
        assert_eq!(training_edges(&l, &c), training_edges(&l, &c));
        let other = TrainingSample {
            seed: 1,
            ..c.clone()
        };
        assert_ne!(training_edges(&l, &c), training_edges(&l, &other));
    }
}
