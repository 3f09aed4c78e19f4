// Editing the structure-line layout (TopGen's editable layout): a click toggles the input
// edge under it as a line; each edit is one mask (a flag per edge of `result.input.edges`)
// on an undo stack. The page re-runs the field onwards with the new mask.

export class LayoutEditor {
  constructor() {
    this.result = null;
    this.undoStack = [];
    this.edgeIds = null;
  }

  /** A result from a new file or run: the edits start over. */
  reset(result) {
    this.undoStack = [];
    this.show(result);
  }

  /** A result of an edit: the same mesh, new lines. */
  show(result) {
    if (this.result?.input.edges.length !== result.input.edges.length) this.edgeIds = null;
    this.result = result;
  }

  get canUndo() {
    return this.undoStack.length > 0;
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
