//! The graph of selected mesh edges behind the structure lines (TopGen Section 4.3): vertex
//! degrees, edge lengths and the decomposition into chains between nodes of degree ≠ 2.

use crate::mesh::{Topology, TriMesh};

/// A run of selected edges: `vertices` has one more entry than `edges`; it starts and ends
/// at nodes (degree ≠ 2), or starts and ends at the same vertex for a closed loop of
/// degree-2 vertices.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Chain {
    pub vertices: Vec<u32>,
    pub edges: Vec<u32>,
}

/// Selected edges of a mesh with the degree of every vertex in the selection.
pub(super) struct LineGraph<'a> {
    pub mesh: &'a TriMesh,
    pub topo: &'a Topology,
    pub mask: Vec<bool>,
    pub degree: Vec<u32>,
}

impl<'a> LineGraph<'a> {
    /// The graph of the edges flagged in `mask` (one flag per edge of `topo`).
    pub fn new(mesh: &'a TriMesh, topo: &'a Topology, mask: Vec<bool>) -> LineGraph<'a> {
        let mut degree = vec![0u32; mesh.positions.len()];
        for (e, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
            for v in topo.edges[e] {
                degree[v as usize] += 1;
            }
        }
        LineGraph {
            mesh,
            topo,
            mask,
            degree,
        }
    }

    /// Adds edge `e` to the selection.
    pub fn select(&mut self, e: usize) {
        if !self.mask[e] {
            self.mask[e] = true;
            for v in self.topo.edges[e] {
                self.degree[v as usize] += 1;
            }
        }
    }

    /// Removes edge `e` from the selection.
    pub fn unselect(&mut self, e: usize) {
        if self.mask[e] {
            self.mask[e] = false;
            for v in self.topo.edges[e] {
                self.degree[v as usize] -= 1;
            }
        }
    }

    /// Length of edge `e`.
    pub fn length(&self, e: usize) -> f64 {
        let [a, b] = self.topo.edges[e].map(|v| self.mesh.positions[v as usize].as_dvec3());
        a.distance(b)
    }

    /// Total length of `edges`.
    pub fn chain_length(&self, edges: &[u32]) -> f64 {
        edges.iter().map(|&e| self.length(e as usize)).sum()
    }

    /// The selection cut into chains: first the chains leaving each node (degree ≠ 2) in
    /// increasing vertex order, then the closed loops of degree-2 vertices, each starting at
    /// its smallest vertex. Every selected edge is in exactly one chain.
    pub fn chains(&self) -> Vec<Chain> {
        let mut visited = vec![false; self.mask.len()];
        let mut out = Vec::new();
        for pass_nodes in [true, false] {
            for v in 0..self.degree.len() {
                let d = self.degree[v];
                if d == 0 || (d != 2) != pass_nodes {
                    continue;
                }
                while let Some(e) = self.next_edge(v as u32, &visited) {
                    out.push(self.walk(v as u32, e, &mut visited));
                }
            }
        }
        out
    }

    /// A selected, not yet visited edge at `v`, the smallest first.
    fn next_edge(&self, v: u32, visited: &[bool]) -> Option<u32> {
        self.topo
            .vertex_edges(v as usize)
            .iter()
            .copied()
            .find(|&e| self.mask[e as usize] && !visited[e as usize])
    }

    /// The chain from `start` along `first` through degree-2 vertices up to a node, or
    /// around a loop back to `start`.
    fn walk(&self, start: u32, first: u32, visited: &mut [bool]) -> Chain {
        let mut chain = Chain {
            vertices: vec![start],
            edges: Vec::new(),
        };
        let (mut at, mut e) = (start, first);
        loop {
            visited[e as usize] = true;
            chain.edges.push(e);
            let [a, b] = self.topo.edges[e as usize];
            at = if a == at { b } else { a };
            chain.vertices.push(at);
            if self.degree[at as usize] != 2 {
                break;
            }
            match self.next_edge(at, visited) {
                Some(n) => e = n,
                None => break,
            }
        }
        chain
    }
}
