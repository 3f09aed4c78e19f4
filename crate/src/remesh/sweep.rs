//! The order of a Gauss-Seidel sweep over one level of the [`super::hierarchy`] (the
//! orientation and position smoothing of Instant Meshes, Jakob et al. 2015, Section 3). A
//! sweep in vertex order updates each vertex from its lower neighbours' new values and its
//! higher neighbours' old ones; any order in which every vertex comes after its lower
//! neighbours and before its higher ones reads the same values, so it gives the same result.
//! [`Groups`] is such an order in groups of up to [`WIDTH`] vertices that are pairwise not
//! neighbours: a group's updates read nothing the others write, so [`run`] interleaves
//! their chains of dependent steps, which the processor then overlaps (each step of one
//! vertex waits for its previous one, so one chain alone leaves much of a core idle). The
//! sweeps had paired two consecutive vertices where they were not neighbours (about half
//! of the vertices of a refined level); the groups hold nearly every vertex.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::hierarchy::Level;

/// The most vertices of a group: the orientation update gains up to four chains (the
/// position update, with more work per step, no more past two).
pub const WIDTH: usize = 4;

/// A level's vertices in the order of a sweep, in groups of up to [`WIDTH`] vertices that
/// are pairwise not neighbours; every vertex after its lower neighbours and before its
/// higher ones (the module's doc).
#[derive(Debug, Clone, Default)]
pub struct Groups {
    /// The vertices, group after group.
    order: Vec<u32>,
    /// Where each group ends in `order`.
    ends: Vec<u32>,
}

impl Groups {
    /// The groups of the level with compressed adjacency (`adj_off`, `adj`): each group
    /// takes the lowest vertices whose lower neighbours all have their place, so the order
    /// stays close to the vertex order (and its memory locality). A vertex whose lower
    /// neighbours are all placed has no neighbour among the others such (the higher of two
    /// neighbours waits for the lower), so a group's vertices are never neighbours.
    pub fn new(adj_off: &[u32], adj: &[u32]) -> Groups {
        let n = adj_off.len().saturating_sub(1);
        let neighbours = |v: usize| &adj[adj_off[v] as usize..adj_off[v + 1] as usize];
        // Per vertex, how many of its lower neighbours have no place yet.
        let mut waiting: Vec<u32> = (0..n)
            .map(|v| neighbours(v).iter().filter(|&&u| (u as usize) < v).count() as u32)
            .collect();
        let mut ready: BinaryHeap<Reverse<u32>> = (0..n as u32)
            .filter(|&v| waiting[v as usize] == 0)
            .map(Reverse)
            .collect();
        let mut order = Vec::with_capacity(n);
        let mut ends = Vec::with_capacity(n.div_ceil(WIDTH));
        while !ready.is_empty() {
            let start = order.len();
            while order.len() - start < WIDTH {
                match ready.pop() {
                    Some(Reverse(v)) => order.push(v),
                    None => break,
                }
            }
            for &v in &order[start..] {
                for &u in neighbours(v as usize) {
                    if u > v {
                        let w = &mut waiting[u as usize];
                        *w -= 1;
                        if *w == 0 {
                            ready.push(Reverse(u));
                        }
                    }
                }
            }
            ends.push(order.len() as u32);
        }
        Groups { order, ends }
    }

    /// The groups in sweep order.
    pub fn iter(&self) -> impl Iterator<Item = &[u32]> {
        let starts = std::iter::once(0).chain(self.ends.iter().copied());
        starts
            .zip(&self.ends)
            .map(|(s, &e)| &self.order[s as usize..e as usize])
    }
}

/// One field's Gauss-Seidel update of a vertex, in parts that [`run`] interleaves over a
/// group: begun from the current values, fed each neighbour in adjacency order, written.
pub trait Update {
    /// A vertex's update in progress.
    type State;
    /// The value each vertex holds.
    type Value;
    /// Whether vertex `i` is updated at all (held and fixed vertices are not).
    fn active(&self, i: usize) -> bool;
    /// The update of vertex `i`.
    fn begin(&self, values: &[Self::Value], i: usize) -> Self::State;
    /// Takes in the neighbour over directed edge `e` (an index into the level's `adj`).
    fn step(&self, values: &[Self::Value], state: &mut Self::State, e: usize);
    /// Writes the vertex's new value.
    fn finish(&self, values: &mut [Self::Value], state: Self::State);
}

/// One sweep of `update` over `level` in the order of its [`Groups`]: the result of the
/// sweep in vertex order.
pub fn run<U: Update>(update: &U, level: &Level, values: &mut [U::Value]) {
    for group in level.groups.iter() {
        let mut members = [0usize; WIDTH];
        let mut count = 0;
        for &v in group {
            if update.active(v as usize) {
                members[count] = v as usize;
                count += 1;
            }
        }
        match count {
            0 => {}
            1 => interleaved::<U, 1>(update, level, values, [members[0]]),
            2 => interleaved::<U, 2>(update, level, values, [members[0], members[1]]),
            3 => interleaved::<U, 3>(update, level, values, [members[0], members[1], members[2]]),
            _ => interleaved::<U, WIDTH>(update, level, values, members),
        }
    }
}

/// The updates of `members` (pairwise not neighbours), their steps taken in turn.
#[inline(always)]
fn interleaved<U: Update, const N: usize>(
    update: &U,
    level: &Level,
    values: &mut [U::Value],
    members: [usize; N],
) {
    let mut states: [U::State; N] = std::array::from_fn(|k| update.begin(values, members[k]));
    let edges: [(usize, usize); N] = std::array::from_fn(|k| {
        let v = members[k];
        (level.adj_off[v] as usize, level.adj_off[v + 1] as usize)
    });
    let shared = edges.iter().map(|(s, e)| e - s).min().unwrap_or(0);
    for k in 0..shared {
        for (state, (first, _)) in states.iter_mut().zip(&edges) {
            update.step(values, state, first + k);
        }
    }
    for (state, (first, end)) in states.iter_mut().zip(&edges) {
        for e in first + shared..*end {
            update.step(values, state, e);
        }
    }
    for state in states {
        update.finish(values, state);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::remesh::hierarchy::Hierarchy;
    use glam::Vec3;

    /// A grid of `w` × `h` vertices joined along rows, columns and one diagonal per cell.
    fn grid(w: usize, h: usize) -> Hierarchy {
        let id = |x: usize, y: usize| (y * w + x) as u32;
        let mut edges = Vec::new();
        for y in 0..h {
            for x in 0..w {
                if x + 1 < w {
                    edges.push([id(x, y), id(x + 1, y)]);
                }
                if y + 1 < h {
                    edges.push([id(x, y), id(x, y + 1)]);
                }
                if x + 1 < w && y + 1 < h {
                    edges.push([id(x, y), id(x + 1, y + 1)]);
                }
            }
        }
        let n = w * h;
        let p = (0..n)
            .map(|i| Vec3::new((i % w) as f32, (i / w) as f32, 0.0))
            .collect();
        Hierarchy::new(
            p,
            vec![Vec3::Z; n],
            vec![1.0; n],
            vec![crate::remesh::hierarchy::Constraint::Free; n],
            &edges,
        )
    }

    #[test]
    fn groups_place_every_vertex_once_after_its_lower_neighbours() {
        let h = grid(23, 17);
        for lev in &h.levels {
            let mut place = vec![usize::MAX; lev.len()];
            let mut sizes = Vec::new();
            for (g, group) in lev.groups.iter().enumerate() {
                sizes.push(group.len());
                for &v in group {
                    assert_eq!(place[v as usize], usize::MAX, "vertex {v} placed twice");
                    place[v as usize] = g;
                }
                for &a in group {
                    for &b in group {
                        assert!(!lev.neighbours(a as usize).contains(&b), "{a} and {b}");
                    }
                }
            }
            assert!(place.iter().all(|&p| p != usize::MAX));
            for v in 0..lev.len() {
                for &u in lev.neighbours(v) {
                    let u = u as usize;
                    assert_eq!(u < v, place[u] < place[v], "{u} and {v}");
                }
            }
            assert!(sizes.iter().all(|&s| (1..=WIDTH).contains(&s)));
        }
        // The finest level is nearly all full groups.
        let full = h.levels[0]
            .groups
            .iter()
            .filter(|g| g.len() == WIDTH)
            .count();
        assert!(
            full * WIDTH >= h.levels[0].len() * 9 / 10,
            "{full} full groups"
        );
    }

    #[test]
    fn a_sweep_in_groups_is_the_sweep_in_vertex_order() {
        let h = grid(19, 13);
        let lev = &h.levels[0];
        struct Smooth<'a>(&'a Level);
        impl Update for Smooth<'_> {
            type State = (usize, f64, f64);
            type Value = f64;
            fn active(&self, i: usize) -> bool {
                i % 7 != 3
            }
            fn begin(&self, values: &[f64], i: usize) -> Self::State {
                (i, values[i], 1.0)
            }
            fn step(&self, values: &[f64], state: &mut Self::State, e: usize) {
                // An order-sensitive running mean, as the fields' updates are.
                let j = self.0.adj[e] as usize;
                state.1 = (state.1 * state.2 + values[j]).sin() / (state.2 + 1.0);
                state.2 += 1.0;
            }
            fn finish(&self, values: &mut [f64], state: Self::State) {
                values[state.0] = state.1;
            }
        }
        let start: Vec<f64> = (0..lev.len()).map(|i| (i as f64 * 0.37).cos()).collect();
        let mut grouped = start.clone();
        let mut sequential = start;
        let smooth = Smooth(lev);
        for _ in 0..3 {
            run(&smooth, lev, &mut grouped);
            for i in 0..lev.len() {
                if smooth.active(i) {
                    let mut s = smooth.begin(&sequential, i);
                    for e in lev.adj_off[i] as usize..lev.adj_off[i + 1] as usize {
                        smooth.step(&sequential, &mut s, e);
                    }
                    smooth.finish(&mut sequential, s);
                }
            }
        }
        assert_eq!(grouped, sequential);
    }
}
