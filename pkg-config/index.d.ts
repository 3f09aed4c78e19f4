// Types of the package's main entry (index.js); the result and option types are
// wasm-bindgen's, from topgen.d.ts.
import type { MeshFile, PolygonArrays, PolylineArrays, ProgressCallback, RemeshOptions, RemeshResult, SideFiles, TriangleArrays } from "./topgen.js";

export type * from "./topgen.js";

/** Options of `remesh`: the pipeline's, plus the file's name (format hint) and a .gltf's side files. */
export interface RemeshCallOptions extends RemeshOptions {
  /** File name; its extension tells the format when the bytes do not ("mesh"). */
  name?: string;
  /** The files a .gltf refers to, by name. */
  sideFiles?: SideFiles;
}

/** Loads the wasm module once (default: topgen_bg.wasm beside this file, fetched or read from disk). */
export function load(source?: BufferSource | WebAssembly.Module | URL | string | Request): Promise<void>;

/**
 * Runs the whole pipeline on a mesh file's bytes. Rejects with the pipeline's message. With
 * `options.weights` (or weights built into the package) the network runs: on WebGPU when
 * `options.backend` is "webgpu" or "auto" (the default) and `navigator.gpu` has an adapter,
 * else on the CPU; `report.model.backend` says which.
 */
export function remesh(bytes: Uint8Array, options?: RemeshCallOptions, onProgress?: ProgressCallback): Promise<RemeshResult>;

/**
 * Runs the stages from the cross-field on, on `mesh` (an earlier result's `input`) with the
 * structure lines given as one flag per edge of `mesh.edges` (kept exactly): the re-run after
 * editing the layout.
 */
export function remeshWithLines(mesh: TriangleArrays, edgeMask: Uint8Array, options?: RemeshOptions, onProgress?: ProgressCallback): Promise<RemeshResult>;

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
