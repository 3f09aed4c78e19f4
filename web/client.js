// The page's side of the worker protocol (see worker.js): one request at a time, each a
// promise. Cancel terminates the worker (a run inside wasm cannot be interrupted from
// outside) and starts a fresh one; so does a crash of the wasm instance.

/** Thrown for a request that did not finish because the worker was stopped. */
export class Interrupted extends Error {}

export class RemeshClient {
  /**
   * @param {{ onReady?: (optionNames: string[]) => void, onRestart?: (reason: string) => void,
   *   onUnavailable?: (reason: string) => void }} hooks
   *   told when a worker has loaded the wasm module (with the options that build accepts),
   *   when a new worker replaces one that crashed, and when the wasm module cannot be
   *   loaded at all (then requests fail with that reason and no worker is restarted)
   */
  constructor(hooks = {}) {
    this.hooks = hooks;
    this.nextId = 1;
    this.pending = null;
    this.unavailable = null;
    this.start();
  }

  start() {
    this.worker = new Worker(new URL("./worker.js", import.meta.url), { type: "module" });
    this.worker.onmessage = ({ data }) => this.receive(data);
    this.worker.onerror = (event) => {
      event.preventDefault();
      this.restart(`the worker failed: ${event.message || "unknown error"}`);
    };
  }

  /** Stops the current worker, fails its request and starts a new one. */
  restart(reason, { crashed = true } = {}) {
    this.worker.terminate();
    const pending = this.pending;
    this.pending = null;
    this.start();
    if (crashed) this.hooks.onRestart?.(reason);
    pending?.reject(crashed ? new Error(reason) : new Interrupted(reason));
  }

  receive(data) {
    const pending = this.pending;
    if (data.type === "ready") {
      this.hooks.onReady?.(data.optionNames);
      return;
    }
    if (data.type === "unavailable") {
      this.unavailable = data.message;
      this.hooks.onUnavailable?.(data.message);
      this.pending = null;
      pending?.reject(new Error(data.message));
      return;
    }
    if (data.type === "crashed") {
      this.restart(`the wasm instance died (${data.message}); a new worker was started`);
      return;
    }
    if (!pending || data.id !== pending.id) return;
    if (data.type === "progress") {
      pending.onProgress?.(data.stage, data.fraction);
      return;
    }
    this.pending = null;
    if (data.type === "error") pending.reject(new Error(data.message));
    else pending.resolve(data);
  }

  request(message, transfer = [], onProgress) {
    if (this.unavailable) return Promise.reject(new Error(this.unavailable));
    if (this.pending) this.restart("superseded by a new request", { crashed: false });
    const id = this.nextId++;
    return new Promise((resolve, reject) => {
      this.pending = { id, resolve, reject, onProgress };
      this.worker.postMessage({ id, ...message }, transfer);
    });
  }

  /** Remeshes `bytes`; resolves to the result (see RemeshResult in topgen.d.ts). */
  async remesh(bytes, name, sideFiles, options, onProgress) {
    const transfer = [bytes.buffer, ...Object.values(sideFiles).map((b) => b.buffer)];
    const reply = await this.request({ type: "remesh", bytes, name, sideFiles, options }, transfer, onProgress);
    return reply.result;
  }

  /**
   * Re-runs the field onwards on `mesh` (a result's `input`; copies are sent, the page
   * keeps its arrays) with the structure lines `edgeMask` (a flag per edge, transferred).
   */
  async remeshWithLines(mesh, edgeMask, options, onProgress) {
    const input = { positions: mesh.positions.slice(), indices: mesh.indices.slice() };
    const transfer = [input.positions.buffer, input.indices.buffer, edgeMask.buffer];
    const reply = await this.request({ type: "lines", input, edgeMask, options }, transfer, onProgress);
    return reply.result;
  }

  /** Remeshes the sample mesh embedded in the wasm module. */
  async sample(options, onProgress) {
    return (await this.request({ type: "sample", options }, [], onProgress)).result;
  }

  /** Bytes of `result` (a RemeshResult) as "obj", "glb" or "lines" (OBJ polylines). */
  async exportFile(format, result) {
    const reply = await this.request({ type: "export", format, quads: result.quads, lines: result.lines });
    return { bytes: reply.bytes, mime: reply.mime };
  }

  /** Stops the running request. */
  cancel() {
    if (this.pending) this.restart("cancelled", { crashed: false });
  }
}
