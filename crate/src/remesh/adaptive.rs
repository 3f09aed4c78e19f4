//! Adaptive density (issue 4 item 5, TopGen Section 4.3; the adaptive scale of Instant Meshes,
//! Jakob et al. 2015 Section 5, and QuadriFlow): a per-vertex factor on the lattice spacing
//! that makes quads smaller where the surface is curved and larger where it is flat.
//!
//! The curvature is the normal turn per length between neighbouring vertices of a coarse
//! hierarchy level, whose area-averaged normals do not see noise, measured only between
//! vertices off the structure lines (a crease is not curvature: the flat sheets on both sides
//! need no extra quads). It is smoothed, mapped to a spacing `1 / (1 + k / mean k)` (constant
//! normal turn per quad where the surface is much more curved than average), clamped and
//! normalised so that the area-weighted quad count stays that of the uniform lattice, then
//! carried down the hierarchy with one smoothing round per level.

use super::hierarchy::{Constraint, Hierarchy, Level};

/// Smallest spacing factor (quads at most 2.5 times finer than the uniform lattice).
pub const MIN_FACTOR: f32 = 0.4;

/// Largest spacing factor (quads at most 2.5 times coarser than the uniform lattice).
pub const MAX_FACTOR: f32 = 2.5;

/// Neighbour-averaging rounds on the curvature level (density changes over several quads).
const SMOOTHING_ROUNDS: usize = 3;

/// One round of averaging each vertex with its neighbours' mean (Jacobi, so the result does
/// not depend on the vertex order).
fn smooth_round(level: &Level, values: &[f32]) -> Vec<f32> {
    (0..level.len())
        .map(|a| {
            let nb = level.neighbours(a);
            if nb.is_empty() {
                return values[a];
            }
            let mean = nb.iter().map(|&b| values[b as usize]).sum::<f32>() / nb.len() as f32;
            0.5 * values[a] + 0.5 * mean
        })
        .collect()
}

/// Normal turn per length at each vertex of `level`, the mean over its neighbours where
/// both ends are off the structure lines; `None` where a vertex has no such neighbour.
fn turn_rates(level: &Level) -> Vec<Option<f32>> {
    let free = |v: usize| level.constraint[v] == Constraint::Free;
    (0..level.len())
        .map(|a| {
            if !free(a) {
                return None;
            }
            let (mut sum, mut count) = (0.0f32, 0usize);
            for &b in level.neighbours(a) {
                let b = b as usize;
                let len = level.p[a].distance(level.p[b]);
                if free(b) && len > 0.0 {
                    sum += level.n[a].dot(level.n[b]).clamp(-1.0, 1.0).acos() / len;
                    count += 1;
                }
            }
            (count > 0).then(|| sum / count as f32)
        })
        .collect()
}

/// Fills the vertices without a value with the mean of their neighbours that have one, in
/// rounds (at most one per vertex, so it ends); vertices no value reaches get 0.
fn fill(level: &Level, values: Vec<Option<f32>>) -> Vec<f32> {
    let mut values = values;
    for _ in 0..level.len() {
        if values.iter().all(Option::is_some) {
            break;
        }
        let next: Vec<Option<f32>> = (0..level.len())
            .map(|a| {
                values[a].or_else(|| {
                    let known: Vec<f32> = level
                        .neighbours(a)
                        .iter()
                        .filter_map(|&b| values[b as usize])
                        .collect();
                    (!known.is_empty()).then(|| known.iter().sum::<f32>() / known.len() as f32)
                })
            })
            .collect();
        if next == values {
            break;
        }
        values = next;
    }
    values.into_iter().map(|v| v.unwrap_or(0.0)).collect()
}

/// `raw` scaled by the constant that keeps the area-weighted quad count (the mean of
/// `factor^-2`) at one after clamping to [`MIN_FACTOR`, `MAX_FACTOR`] (found by bisection:
/// the count falls monotonically with the constant).
fn normalise(raw: &[f32], area: &[f32]) -> Vec<f32> {
    let total: f64 = area.iter().map(|a| *a as f64).sum();
    let clamped = |c: f64| {
        raw.iter()
            .map(move |r| (c * *r as f64).clamp(MIN_FACTOR as f64, MAX_FACTOR as f64))
    };
    let count = |c: f64| {
        clamped(c)
            .zip(area)
            .map(|(f, a)| *a as f64 / (f * f))
            .sum::<f64>()
            / total
    };
    let (mut lo, mut hi) = (
        (MIN_FACTOR as f64).ln() - 4.0,
        (MAX_FACTOR as f64).ln() + 4.0,
    );
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if count(mid.exp()) > 1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    clamped((0.5 * (lo + hi)).exp()).map(|f| f as f32).collect()
}

/// The adaptive spacing factor per finest-level vertex of `h` for the lattice spacing
/// `spacing`: below one where the surface is more curved than its area-weighted mean, above
/// one where it is flatter, in [`MIN_FACTOR`, `MAX_FACTOR`], keeping the area-weighted quad
/// count. All ones when the surface is flat everywhere (off its structure lines).
pub fn curvature_factors(h: &Hierarchy, spacing: f32) -> Vec<f32> {
    let n0 = h.levels[0].len();
    // The finest level whose vertices are about a lattice cell apart (at half a cell, the
    // noise of a jittered sphere already graded its quads and folded some).
    let level = (0..h.levels.len())
        .find(|&l| h.levels[l].mean_edge() >= spacing)
        .unwrap_or(h.levels.len() - 1);
    let lev = &h.levels[level];
    let mut k = fill(lev, turn_rates(lev));
    for _ in 0..SMOOTHING_ROUNDS {
        k = smooth_round(lev, &k);
    }
    let total: f64 = lev.area.iter().map(|a| *a as f64).sum();
    let mean = k
        .iter()
        .zip(&lev.area)
        .map(|(k, a)| *k as f64 * *a as f64)
        .sum::<f64>()
        / total;
    if mean.is_nan() || mean <= 1e-12 || total <= 0.0 {
        return vec![1.0; n0];
    }
    let raw: Vec<f32> = k
        .iter()
        .map(|k| (1.0 / (1.0 + *k as f64 / mean)) as f32)
        .collect();
    let mut f = normalise(&raw, &lev.area);
    for l in (0..level).rev() {
        let fine = &h.levels[l];
        let pulled: Vec<f32> = fine.parent.iter().map(|&c| f[c as usize]).collect();
        f = smooth_round(fine, &pulled);
    }
    normalise(&f, &h.levels[0].area)
}

/// The product of two spacing factors, renormalised to keep the area-weighted quad count.
pub fn compose(a: &[f32], b: &[f32], area: &[f32]) -> Vec<f32> {
    let product: Vec<f32> = a.iter().zip(b).map(|(a, b)| a * b).collect();
    let total: f64 = area.iter().map(|a| *a as f64).sum();
    let count = product
        .iter()
        .zip(area)
        .map(|(f, a)| *a as f64 / (*f as f64 * *f as f64))
        .sum::<f64>()
        / total;
    if count.is_nan() || count <= 0.0 || total <= 0.0 {
        return product;
    }
    let c = count.sqrt() as f32;
    product.iter().map(|f| f * c).collect()
}
