// Types of the package's main entry (index.js); the result and option types are
// wasm-bindgen's, from topgen.d.ts.
import type {
  FieldArrays,
  InputArrays,
  LineArrays,
  MeshFile,
  PolygonArrays,
  PolylineArrays,
  PredictionArrays,
  ProgressCallback,
  QuadStage,
  RemeshOptions,
  RemeshResult,
  SideFiles,
  TriangleArrays,
} from "./topgen.js";

export type * from "./topgen.js";

/** Options of `remesh`: the pipeline's, plus the file's name (format hint) and a .gltf's side files. */
export interface RemeshCallOptions extends RemeshOptions {
  /** File name; its extension tells the format when the bytes do not ("mesh"). */
  name?: string;
  /** The files a .gltf refers to, by name. */
  sideFiles?: SideFiles;
  /**
   * Workers that decode the network's queries at once when it runs on the CPU (1), on meshes
   * of at least 20,000 triangles: wasm has no threads, so this is how a run uses more cores.
   * The result is the same as with one.
   */
  workers?: number;
}

/**
 * The network's prediction on `mesh` decoded by `workers` workers at once (Web Workers or
 * node worker threads), the shares (`options.part`) concatenated: bit for bit `predict`'s,
 * except on a mesh dense for the options' density, where the arrays are of the coarser
 * proxy the network reads (`edges` are the proxy's, as pairs of the mesh's vertices;
 * `model.proxy_triangles` its size) and `remesh` with `options.prediction` carries them
 * back to the mesh along those edges.
 * `model.inference_ms` is the wall time, workers' start included.
 */
export function predictInWorkers(mesh: TriangleArrays, options: RemeshOptions | undefined, workers: number): Promise<PredictionArrays>;

/** Loads the wasm module once (default: topgen_bg.wasm beside this file, fetched or read from disk). */
export function load(source?: BufferSource | WebAssembly.Module | URL | string | Request): Promise<void>;

/**
 * Runs the whole pipeline on a mesh file's bytes. Rejects with the pipeline's message. The
 * network runs with the weights built into the package (or `options.weights`) unless
 * `options.classical` is set: on WebGPU when `options.backend` is "webgpu", or "auto" (the
 * default) and `navigator.gpu` has a hardware adapter, else on the CPU;
 * `report.model.backend` says which.
 */
export function remesh(bytes: Uint8Array, options?: RemeshCallOptions, onProgress?: ProgressCallback): Promise<RemeshResult>;

/**
 * Runs the stages from the cross-field on, on `mesh` (an earlier result's `input`) with the
 * structure lines given as one flag per edge of `mesh.edges` (kept exactly): the re-run after
 * editing the layout.
 */
export function remeshWithLines(mesh: TriangleArrays, edgeMask: Uint8Array, options?: RemeshOptions, onProgress?: ProgressCallback): Promise<RemeshResult>;

/**
 * The network stage alone (TopGen Sections 4.1-4.2) on a triangle mesh (a result's `input`,
 * or indexed, welded arrays of your own): per-edge line probabilities (in the order of the
 * returned `edges`) and the per-face field. A mesh with many times the triangles that the
 * options' density needs is read through a coarser proxy (`model.proxy_triangles`): the
 * whole prediction is carried back to the mesh's edges (its face field is then zeros, no
 * target for the field), a share (`options.part`) is of the proxy's edges. Rejects with
 * `options.classical` or without the network in the build.
 */
export function predict(mesh: TriangleArrays, options?: RemeshOptions): Promise<PredictionArrays>;

/**
 * The structure lines of `mesh`: the edges whose `edgeProbabilities` (from `predict`) reach
 * `options.lineThreshold`, cleaned up; without probabilities, the creases sharper than
 * `options.sharpAngleDeg` (the classical path).
 */
export function lines(mesh: TriangleArrays, options?: RemeshOptions, edgeProbabilities?: Float32Array): Promise<LineArrays>;

/**
 * The cross-field of `mesh` with the lines `edgeMask` (one flag per edge of `lines(...).edges`)
 * as hard constraints and, when given, the network's `faceField` (from `predict`) as soft target.
 */
export function field(mesh: TriangleArrays, edgeMask: Uint8Array, options?: RemeshOptions, faceField?: Float32Array): Promise<FieldArrays>;

/**
 * Pure quads of `mesh` at the options' density, with the lines `edgeMask` as hard
 * constraints and, when given, the field's `directions` (from `field`) as guidance; with
 * their quality against `mesh`.
 */
export function quadrangulate(mesh: TriangleArrays, edgeMask: Uint8Array, directions?: Float32Array | null, options?: RemeshOptions): Promise<QuadStage>;

/** The names of the options this build accepts, e.g. to offer only those controls (after `load`). */
export function optionNames(): string[];
/** The sample mesh embedded in the package (after `load`). */
export function sample(): MeshFile;
/** OBJ bytes of a polygon mesh (after `load`). */
export function exportObj(mesh: PolygonArrays): Uint8Array;
/** GLB bytes of a polygon mesh and, when given, the structure lines (after `load`). */
export function exportGlb(mesh: PolygonArrays, lines?: PolylineArrays | null): Uint8Array;
/** OBJ bytes of polylines (after `load`). */
export function exportLinesObj(lines: PolylineArrays): Uint8Array;
/**
 * The mesh `remesh` would remesh from these bytes (read, cleaned, welded), with its edges:
 * the input of `predict` / `predictInWorkers` (after `load`).
 */
export function importMesh(bytes: Uint8Array, name: string, sideFiles?: SideFiles | null, options?: RemeshOptions | null): InputArrays;
