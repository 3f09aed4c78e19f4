// Shortest paths along the input mesh's edges, for drawing structure lines with a stroke
// (TopGen's editable layout, Section 4.3: lines are chains of mesh edges). The edges are
// an adjacency graph in compressed rows; a path between two vertices is found by A* with
// the straight-line distance as the heuristic, so a search between nearby stroke samples
// only visits the few vertices around them.

export class EdgeGraph {
  /**
   * @param {Float32Array} positions  x, y, z per vertex
   * @param {Uint32Array} edges  two vertex indices per edge (RemeshResult.input.edges)
   */
  constructor(positions, edges) {
    const n = positions.length / 3;
    this.positions = positions;
    this.offsets = new Uint32Array(n + 1);
    for (const v of edges) this.offsets[v + 1]++;
    for (let v = 0; v < n; v++) this.offsets[v + 1] += this.offsets[v];
    this.neighbours = new Uint32Array(edges.length);
    this.edgeIds = new Uint32Array(edges.length);
    const next = this.offsets.slice(0, n);
    const put = (from, to, e) => {
      this.neighbours[next[from]] = to;
      this.edgeIds[next[from]++] = e;
    };
    for (let e = 0; 2 * e < edges.length; e++) {
      put(edges[2 * e], edges[2 * e + 1], e);
      put(edges[2 * e + 1], edges[2 * e], e);
    }
  }

  distance(a, b) {
    const p = this.positions;
    return Math.hypot(p[3 * a] - p[3 * b], p[3 * a + 1] - p[3 * b + 1], p[3 * a + 2] - p[3 * b + 2]);
  }

  /**
   * The edge ids of a shortest path from vertex `from` to vertex `to` (by length), in
   * order; [] when they are the same vertex, null when `to` is not reached within
   * `maxVisited` vertices (another component, or too far for a stroke step).
   */
  path(from, to, maxVisited = 5000) {
    if (from === to) return [];
    const cost = new Map([[from, 0]]);
    /** For each reached vertex: the vertex before it and the edge between them. */
    const via = new Map();
    const heap = new MinHeap();
    heap.push(this.distance(from, to), from);
    let visited = 0;
    while (heap.size > 0) {
      const [, v] = heap.pop();
      if (v === to) break;
      if (++visited > maxVisited) return null;
      const g = cost.get(v);
      for (let i = this.offsets[v]; i < this.offsets[v + 1]; i++) {
        const w = this.neighbours[i];
        const gw = g + this.distance(v, w);
        if (gw < (cost.get(w) ?? Infinity)) {
          cost.set(w, gw);
          via.set(w, [v, this.edgeIds[i]]);
          heap.push(gw + this.distance(w, to), w);
        }
      }
    }
    if (!via.has(to)) return null;
    const edges = [];
    for (let v = to; v !== from; ) {
      const [before, edge] = via.get(v);
      edges.push(edge);
      v = before;
    }
    return edges.reverse();
  }
}

/** A binary min-heap of [key, value] pairs (stale entries are skipped by the caller's costs). */
class MinHeap {
  constructor() {
    this.items = [];
  }

  get size() {
    return this.items.length;
  }

  push(key, value) {
    const items = this.items;
    items.push([key, value]);
    for (let i = items.length - 1; i > 0; ) {
      const parent = (i - 1) >> 1;
      if (items[parent][0] <= items[i][0]) break;
      [items[parent], items[i]] = [items[i], items[parent]];
      i = parent;
    }
  }

  pop() {
    const items = this.items;
    const top = items[0];
    const last = items.pop();
    if (items.length > 0) {
      items[0] = last;
      for (let i = 0; ; ) {
        const [l, r] = [2 * i + 1, 2 * i + 2];
        let m = i;
        if (l < items.length && items[l][0] < items[m][0]) m = l;
        if (r < items.length && items[r][0] < items[m][0]) m = r;
        if (m === i) break;
        [items[m], items[i]] = [items[i], items[m]];
        i = m;
      }
    }
    return top;
  }
}
