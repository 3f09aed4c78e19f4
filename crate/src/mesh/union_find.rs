//! Union-find over `u32` ids (a forest in a `parent` slice, path halving): the connected
//! components of the topology, of the remesher's pieces and extraction, and of the metrics.

/// The representative of `x` in the forest `parent`.
pub(crate) fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        parent[x as usize] = parent[parent[x as usize] as usize];
        x = parent[x as usize];
    }
    x
}

/// Joins the sets of `a` and `b`; the smaller representative stays the root, so each root
/// is its set's smallest id.
pub(crate) fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        parent[ra.max(rb) as usize] = ra.min(rb);
    }
}
