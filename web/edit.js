// Editing the structure-line layout (TopGen's editable layout, Section 4.3: the lines are
// the remesher's hard constraints). A layout is a mask, a flag per edge of
// `result.input.edges`. A click toggles the edge under it; a stroke sets every edge along
// its path (shortest edge paths between its samples) on or off. Each edit pushes the mask
// it replaced on an undo stack. The edits are also kept as a difference from the
// automatic lines of the last full run, so a new run with other line options (crease
// angle) recomputes the automatic lines and carries the edits over.
import { EdgeGraph } from "./edge-paths.js";

export class LayoutEditor {
  constructor() {
    this.result = null;
    this.undoStack = [];
    this.edgeIds = null;
    this.graph = null;
    /** The automatic lines (the last full run's mask) the edits are relative to. */
    this.automatic = null;
  }

  /** A result from a new input: the edits start over, its lines are the automatic ones. */
  start(result) {
    this.undoStack = [];
    this.automatic = result.lines.edgeMask.slice();
    this.edgeIds = null;
    this.graph = null;
    this.result = result;
  }

  /** A full run on the same input with other line options: new automatic lines, edits kept. */
  rebase(automatic) {
    this.automatic = automatic.slice();
  }

  /** A result of an edit or a re-run of the same input: the same mesh, new lines. */
  show(result) {
    this.result = result;
  }

  get canUndo() {
    return this.undoStack.length > 0;
  }

  /** Whether the shown lines differ from the automatic ones. */
  get hasEdits() {
    const mask = this.result?.lines.edgeMask;
    return Boolean(mask && this.automatic) && mask.some((m, e) => m !== this.automatic[e]);
  }

  /** `automatic` (another run's lines on the same mesh) with the shown edits applied. */
  carried(automatic) {
    const mask = automatic.slice();
    this.result.lines.edgeMask.forEach((m, e) => {
      if (m !== this.automatic[e]) mask[e] = m;
    });
    return mask;
  }

  /** The edge between vertices a and b, or -1 (the lookup is built on the first edit). */
  edgeId(a, b) {
    const { edges, positions } = this.result.input;
    const n = positions.length / 3;
    const key = (u, v) => Math.min(u, v) * n + Math.max(u, v);
    if (!this.edgeIds) {
      this.edgeIds = new Map();
      for (let e = 0; 2 * e < edges.length; e++) this.edgeIds.set(key(edges[2 * e], edges[2 * e + 1]), e);
    }
    return this.edgeIds.get(key(a, b)) ?? -1;
  }

  /** The current mask with edge a-b flipped, or null when a-b is not an edge. */
  toggled(a, b) {
    const e = this.edgeId(a, b);
    if (e < 0) return null;
    const mask = this.result.lines.edgeMask.slice();
    mask[e] ^= 1;
    return mask;
  }

  /**
   * The current mask with every edge along `strokes` set to `on` (1 adds lines, 0 removes
   * them): each stroke is a list of vertices, joined by shortest edge paths. Returns the
   * mask and how many edges changed; a step whose path is not found is skipped.
   */
  along(strokes, on) {
    this.graph ??= new EdgeGraph(this.result.input.positions, this.result.input.edges);
    const mask = this.result.lines.edgeMask.slice();
    let changed = 0;
    for (const vertices of strokes) {
      for (let i = 0; i + 1 < vertices.length; i++) {
        for (const e of this.graph.path(vertices[i], vertices[i + 1]) ?? []) {
          if (mask[e] !== on) changed++;
          mask[e] = on;
        }
      }
    }
    return { mask, changed };
  }

  /** Remembers the mask shown before an edit that succeeded. */
  push(mask) {
    this.undoStack.push(mask);
  }

  /** The mask an undo goes back to (null when there is none); `pop` once it is shown. */
  peek() {
    return this.undoStack.at(-1) ?? null;
  }

  pop() {
    this.undoStack.pop();
  }
}
