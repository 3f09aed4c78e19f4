// The package's main entry: async functions that load the wasm module once (in a browser
// or worker: fetched beside this file; in node: read from disk) and then run the pipeline
// of ./topgen.js (`remeshAsync`: the network on WebGPU when `options.backend` allows it and
// `navigator.gpu` has an adapter, else on the CPU). The exporters, `sample` and
// `optionNames` are re-exported as they
// are (they need `load()` to have run: any awaited call below does that).
import init, * as wasm from "./topgen.js";
import { predictInWorkers } from "./workers.js";

export { sample, exportObj, exportGlb, exportLinesObj, optionNames, importMesh } from "./topgen.js";
export { predictInWorkers };

let loading = null;

/** Loads the wasm module once; `source` is what wasm-bindgen's init takes (default: beside this file). */
export function load(source) {
  loading ??= (async () => {
    let module = source;
    if (module === undefined && globalThis.process?.versions?.node) {
      const { readFile } = await import("node:fs/promises");
      module = await readFile(new URL("./topgen_bg.wasm", import.meta.url));
    }
    await init(module === undefined ? undefined : { module_or_path: module });
  })();
  return loading;
}

/**
 * Meshes with fewer triangles run the network in one process even with `workers`: starting
 * workers (each compiles the wasm and runs sampling, queries and the encoder) costs more
 * than splitting saves there (the page's sample, a few thousand triangles: 0.36 s in one
 * process, 0.94 s in two workers, headless Chromium).
 */
const MIN_SPLIT_TRIANGLES = 20_000;

let autoRunsOnCpu = null;

/**
 * Whether `backend: "auto"` runs the network on the CPU here, as the wasm decides it (asked
 * once): no WebGPU, no adapter, or a software fallback adapter (`isFallbackAdapter`:
 * SwiftShader in a GPU-less Chromium, slower than the CPU backend).
 */
function autoIsCpu() {
  autoRunsOnCpu ??= (async () => {
    if (!globalThis.navigator?.gpu) return true;
    try {
      const adapter = await navigator.gpu.requestAdapter();
      return !adapter || (adapter.info?.isFallbackAdapter ?? adapter.isFallbackAdapter ?? false);
    } catch {
      return true;
    }
  })();
  return autoRunsOnCpu;
}

/**
 * Whether a run with `options` would run the network on the CPU in this process: the
 * build has the network, `classical` is off, no prediction is given, and the backend is
 * "cpu", or "auto" where that means the CPU (`autoIsCpu`).
 */
async function networkOnCpu(options) {
  const backend = options.backend ?? "auto";
  if (!wasm.optionNames().includes("part") || options.classical || options.prediction) return false;
  return backend === "cpu" || (backend === "auto" && (await autoIsCpu()));
}

/**
 * Remeshes a mesh file's bytes; `options.name` hints the format, `options.sideFiles` are a
 * .gltf's buffers, `options.backend`, `options.weights` and `options.classical` choose the
 * network's backend, its weights (default: the built-in ones) or no network.
 * `options.workers` (1) > 1 decodes the network's queries in that many workers at once
 * when it runs on the CPU (`predictInWorkers`; "auto" without a hardware WebGPU adapter
 * too) on a mesh of at least `MIN_SPLIT_TRIANGLES`; the result is the same as with one.
 */
export async function remesh(bytes, options = {}, onProgress) {
  await load();
  const { name = "mesh", sideFiles, workers = 1, ...pipelineOptions } = options;
  if (!(workers > 1 && (await networkOnCpu(pipelineOptions)))) {
    return wasm.remeshAsync(bytes, name, sideFiles, pipelineOptions, onProgress);
  }
  const mesh = wasm.importMesh(bytes, name, sideFiles, pipelineOptions);
  if (mesh.indices.length / 3 < MIN_SPLIT_TRIANGLES) {
    return wasm.remeshAsync(bytes, name, sideFiles, pipelineOptions, onProgress);
  }
  if (onProgress?.("model", 0) === false) throw new Error("the run was cancelled");
  const prediction = await predictInWorkers(mesh, pipelineOptions, workers);
  const { backend, weights, ...rest } = pipelineOptions;
  return wasm.remeshAsync(bytes, name, sideFiles, { ...rest, prediction }, onProgress);
}

/** Re-runs the field onwards on `mesh` (a result's `input`) with the structure lines `edgeMask`. */
export async function remeshWithLines(mesh, edgeMask, options = {}, onProgress) {
  await load();
  return wasm.remeshWithLines(mesh, edgeMask, options, onProgress);
}

/**
 * The network stage alone on a triangle mesh (a result's `input`, or indexed arrays):
 * per-edge line probabilities and the per-face field, with `options.weights` or the
 * built-in ones, where `options.backend` says.
 */
export async function predict(mesh, options = {}) {
  await load();
  return wasm.predict(mesh, options);
}

/** The structure lines of `mesh`: from `edgeProbabilities` at `options.lineThreshold`, else the creases at `options.sharpAngleDeg`. */
export async function lines(mesh, options = {}, edgeProbabilities) {
  await load();
  return wasm.lines(mesh, options, edgeProbabilities);
}

/** The cross-field of `mesh` with the lines `edgeMask` as constraints and `faceField` (from `predict`) as soft target. */
export async function field(mesh, edgeMask, options = {}, faceField) {
  await load();
  return wasm.field(mesh, edgeMask, options, faceField);
}

/** Pure quads of `mesh` with the lines `edgeMask` as constraints and `directions` (from `field`) as guidance. */
export async function quadrangulate(mesh, edgeMask, directions, options = {}) {
  await load();
  return wasm.quadrangulate(mesh, edgeMask, directions, options);
}
