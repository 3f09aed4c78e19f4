// The pipeline's Web Worker: owns the wasm instance, so the page never freezes while a
// mesh is remeshed. Protocol (every message carries the request's `id`):
//   page -> worker  { id, type: "remesh", bytes, name, sideFiles, options }
//                   { id, type: "sample", options }       (the embedded sample mesh)
//                   { id, type: "lines", input, edgeMask, options }
//                                                  (re-run from the field on with edited lines:
//                                                   the page sends the mesh, no re-import)
//                   { id, type: "export", format: "obj" | "glb" | "lines", quads, lines }
//                                                  (arrays of a result; the worker is stateless)
//   worker -> page  { id, type: "progress", stage, fraction }
//                   { id, type: "result", result }         (typed arrays transferred)
//                   { id, type: "file", bytes, mime }      (an export)
//                   { id, type: "error", message }         (bad input: the worker stays usable)
//                   { id, type: "crashed", message }       (the wasm instance died: restart me)
//                   { type: "ready", optionNames } once the module is initialised (the
//                                                  options this build accepts), or
//                   { type: "unavailable", message } when it cannot be loaded (no retry helps)
import init, { remeshWithLines, sample, exportObj, exportGlb, exportLinesObj, optionNames } from "./pkg/topgen.js";
import { remesh } from "./pkg/index.js";

/**
 * Workers that decode the network's queries at once when it runs on the CPU, on meshes of
 * 20,000 triangles or more (the package's `remesh` with `workers`: wasm has no threads);
 * each holds its own wasm instance.
 */
const workers = Math.max(1, Math.min(4, navigator.hardwareConcurrency || 1));

/** Resolves to whether the wasm module loaded. */
const ready = init().then(
  () => {
    self.postMessage({ type: "ready", optionNames: optionNames() });
    return true;
  },
  (err) => {
    self.postMessage({ type: "unavailable", message: `cannot load the wasm module: ${err.message ?? err}` });
    return false;
  },
);

/** The typed-array buffers of a result, for a zero-copy transfer to the page. */
function buffers(result) {
  const arrays = [...Object.values(result.input), ...Object.values(result.lines), ...Object.values(result.field)];
  if (result.quads) arrays.push(...Object.values(result.quads));
  return arrays.map((a) => a.buffer);
}

/** Runs `pipeline(onProgress)` (a wasm entry point, maybe async) and posts its progress and result. */
async function run(id, pipeline) {
  const onProgress = (stage, fraction) => {
    self.postMessage({ id, type: "progress", stage, fraction });
  };
  const result = await pipeline(onProgress);
  self.postMessage({ id, type: "result", result }, buffers(result));
}

/** Export bytes of a result the page sends back (the worker keeps no state). */
function exportFile({ format, quads, lines }) {
  if (format === "lines") return { bytes: exportLinesObj(lines), mime: "text/plain" };
  if (!quads) throw new Error("no quad mesh to export: the remesher is not in this build yet");
  if (format === "obj") return { bytes: exportObj(quads), mime: "text/plain" };
  if (format === "glb") return { bytes: exportGlb(quads, lines), mime: "model/gltf-binary" };
  throw new Error(`unknown export format ${format}`);
}

self.onmessage = async ({ data }) => {
  if (!(await ready)) return;
  const { id } = data;
  try {
    if (data.type === "remesh") {
      // The package's remesh: the network (when it has weights) may run on WebGPU, or on
      // the CPU in `workers` workers.
      const options = { ...data.options, name: data.name, sideFiles: data.sideFiles, workers };
      await run(id, (onProgress) => remesh(data.bytes, options, onProgress));
    } else if (data.type === "sample") {
      const s = sample();
      await run(id, (onProgress) => remesh(s.bytes, { ...data.options, name: s.name, workers }, onProgress));
    } else if (data.type === "lines") {
      await run(id, (onProgress) => remeshWithLines(data.input, data.edgeMask, data.options, onProgress));
    } else if (data.type === "export") {
      const { bytes, mime } = exportFile(data);
      self.postMessage({ id, type: "file", bytes, mime }, [bytes.buffer]);
    } else {
      throw new Error(`unknown request ${data.type}`);
    }
  } catch (err) {
    // A panic (a bug) surfaces as a WebAssembly.RuntimeError and leaves the instance
    // unusable; a topgen::Error is a plain Error with the Rust message.
    const type = err instanceof WebAssembly.RuntimeError ? "crashed" : "error";
    self.postMessage({ id, type, message: err instanceof Error ? err.message : String(err) });
  }
};
