// The package's main entry: async functions that load the wasm module once (in a browser
// or worker: fetched beside this file; in node: read from disk) and then run the pipeline
// of ./topgen.js (`remeshAsync`: the network on WebGPU when `options.backend` allows it and
// `navigator.gpu` has an adapter, else on the CPU). The exporters, `sample` and
// `optionNames` are re-exported as they
// are (they need `load()` to have run: any awaited call below does that).
import init, * as wasm from "./topgen.js";

export { sample, exportObj, exportGlb, exportLinesObj, optionNames } from "./topgen.js";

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
 * Remeshes a mesh file's bytes; `options.name` hints the format, `options.sideFiles` are a
 * .gltf's buffers, `options.backend` and `options.weights` choose the network's backend and
 * weights.
 */
export async function remesh(bytes, options = {}, onProgress) {
  await load();
  const { name = "mesh", sideFiles, ...pipelineOptions } = options;
  return wasm.remeshAsync(bytes, name, sideFiles, pipelineOptions, onProgress);
}

/** Re-runs the field onwards on `mesh` (a result's `input`) with the structure lines `edgeMask`. */
export async function remeshWithLines(mesh, edgeMask, options = {}, onProgress) {
  await load();
  return wasm.remeshWithLines(mesh, edgeMask, options, onProgress);
}
