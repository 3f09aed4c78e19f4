//! The wasm-bindgen API of the browser/node package (DESIGN.md: thin; parse options, call
//! the pipeline, convert results). Results are plain JS objects holding typed arrays that
//! own their memory (copies out of the wasm heap), so a worker can transfer them to the
//! page and they stay valid whatever the instance does next. Every [`Error`] becomes a JS
//! exception (an `Error`) whose message is the error's `Display` text.

use std::collections::BTreeMap;

use glam::Vec3;
use js_sys::{Array, Float32Array, Function, Map, Object, Reflect, Uint32Array, Uint8Array};
use wasm_bindgen::prelude::*;

use crate::error::Error;
use crate::io::export::{self, Polyline};
use crate::lines::StructureLines;
use crate::mesh::{PolyMesh, Topology, TriMesh};
use crate::pipeline::{self, Input, LearnedModel, Options, Output};
use crate::ready;

pub mod stages;

#[wasm_bindgen(typescript_custom_section)]
const TS_TYPES: &'static str = r#"
/** Options of a run; every field is optional (defaults in parentheses). */
export interface RemeshOptions {
  /** Target number of quads in the output (5000). */
  targetFaces?: number;
  /** Target quad edge length in input units; overrides targetFaces when set (unset). */
  targetEdgeLength?: number | null;
  /** Inputs with more triangles are refused (2,000,000). */
  maxTriangles?: number;
  /** Vertices closer than this fraction of the bounding-box diagonal are welded (1e-6). */
  weldTolerance?: number;
  /** Dihedral angle in degrees from which an edge counts as sharp (30). */
  sharpAngleDeg?: number;
  /**
   * Edge probability from which the network's prediction is a structure line (0.5; learned
   * path only: the classical lines are the edges sharper than sharpAngleDeg).
   */
  lineThreshold?: number;
  /** Seed of every random choice (0). */
  seed?: number;
  /** Smaller quads where the surface is curved, larger where it is flat, same count (false). */
  adaptive?: boolean;
  /**
   * Where the network runs ("auto"): "webgpu" needs `navigator.gpu` with an adapter and the
   * async API (the package's `remesh`, or `remeshAsync`); "auto" uses WebGPU when an adapter
   * exists there, else the CPU; "cpu" is wasm on the CPU. The synchronous `remesh` of the raw
   * module runs "auto" on the CPU.
   */
  backend?: "auto" | "cpu" | "webgpu";
  /**
   * A TopGen weight file (the network's weights and config). Without it the build's own
   * weights are used when it has some, else the classical path runs (`report.path`).
   */
  weights?: Uint8Array;
  /**
   * Skip the network (false): lines from the edges sharper than sharpAngleDeg, the field
   * from the solver alone (`report.path` is then "classical").
   */
  classical?: boolean;
  /**
   * The network's outputs computed elsewhere (`predict` in worker processes, shares
   * concatenated; the package's `remesh` with `workers` does this): the run uses them
   * instead of running the network, on the learned path. They must be of the mesh this
   * file imports to (`importMesh`); `backend` and `weights` are then not used.
   */
  prediction?: PredictionArrays;
  /**
   * `predict` only: decode share `index` of `count` equal shares of the mesh's queries
   * (whole chunks of the decoder, so the shares concatenated in order equal the whole
   * prediction bit for bit); the result's `edgeRange` and `faceRange` say which rows.
   */
  part?: { index: number; count: number };
}

/** Files a `.gltf` refers to (its `.bin` buffers), by name as in the glTF `uri` or base name. */
export type SideFiles = Map<string, Uint8Array> | Record<string, Uint8Array>;

/** Called as stages start; returning `false` cancels the run. */
export type ProgressCallback = (stage: string, fraction: number) => boolean | void;

/** An indexed triangle mesh as flat arrays. */
export interface TriangleArrays {
  /** x, y, z per vertex. */
  positions: Float32Array;
  /** Three vertex indices per triangle, counter-clockwise from outside. */
  indices: Uint32Array;
}

/** The imported mesh with its unique edges, whose order every per-edge array follows. */
export interface InputArrays extends TriangleArrays {
  /** Two vertex indices per undirected edge. */
  edges: Uint32Array;
}

/** A polygon mesh in compressed rows: face f is faceIndices[faceOffsets[f] .. faceOffsets[f + 1]]. */
export interface PolygonArrays {
  /** x, y, z per vertex. */
  positions: Float32Array;
  /** Face count + 1 offsets into `faceIndices`, starting at 0. */
  faceOffsets: Uint32Array;
  /** Vertex indices of all faces, counter-clockwise from outside. */
  faceIndices: Uint32Array;
}

/** The quad mesh, with what a renderer needs besides the faces. */
export interface QuadArrays extends PolygonArrays {
  /** The faces split into triangles (three indices each). */
  triangles: Uint32Array;
  /** Unique undirected edges (two indices each). */
  edges: Uint32Array;
}

/** Polylines in compressed rows: line l is the vertices offsets[l] .. offsets[l + 1] of positions. */
export interface PolylineArrays {
  /** x, y, z per vertex. */
  positions: Float32Array;
  /** Line count + 1 offsets into the vertices, starting at 0. */
  offsets: Uint32Array;
}

/** The structure lines: polylines, and one flag per edge of `InputArrays.edges` (1 = on a line). */
export interface StructureLineArrays extends PolylineArrays {
  edgeMask: Uint8Array;
}

/** Something the importer changed or skipped. */
export interface Warning { code: string; message: string }

/** One pipeline stage: whether it ran (`skipped`: this path does not need it), and its wall time. */
export interface StageReport {
  name: string;
  /** `given`: the stage ran elsewhere (worker processes) and `ms` is its time there. */
  status: "ran" | "skipped" | "not_available" | "given";
  ms: number;
}

/** What a run did (the same object as the CLI's `--json`). */
export interface Report {
  /** `classical` (lines from the sharp edges, field from the solver) or `learned` (the network's). */
  path: "classical" | "learned";
  input: {
    /** null for a mesh given as arrays (`remeshWithLines`). */
    format: "glb" | "gltf" | "obj" | "stl" | null;
    source_triangles: number;
    vertices: number;
    triangles: number;
    edges: number;
    boundary_edges: number;
    non_manifold_edges: number;
    components: number;
  };
  warnings: Warning[];
  lines: {
    /** Salient edges: dihedral angle at least sharpAngleDeg, boundary and non-manifold edges. */
    sharp_edges: number;
    /** Mesh edges on the cleaned structure lines. */
    line_edges: number;
    /** Polylines between junctions. */
    polylines: number;
    /** Line vertices of degree other than 2. */
    junctions: number;
  };
  field: {
    /** Number of singular vertices of the cross-field. */
    singularities: number;
    /** Sum of their indices (the Euler characteristic on a closed surface). */
    index_sum: number;
    /** Every singular vertex with its index (+0.25: valence 3, -0.25: valence 5). */
    singular_vertices: { vertex: number; index: number }[];
  };
  stages: StageReport[];
  /** Faces of the quad mesh. */
  output_faces: number;
  /**
   * How the remesher made them: manifold pieces, pieces retried, fallen back to split
   * triangles, or remeshed without their structure lines (cluttered), and field tries.
   */
  remesh: {
    pieces: number;
    retried_pieces: number;
    fallback_pieces: number;
    unlined_pieces: number;
    field_tries: number;
  };
  quality: QualityReport;
  /**
   * What the network did (learned path only): where it ran ("wgpu": WebGPU), how long it
   * took, in how many processes (`workers`, 1 unless shares ran in worker processes), and
   * the triangles of the coarser proxy it read instead of a dense input (null: the input).
   */
  model?: { backend: "cpu" | "wgpu"; inference_ms: number; workers: number; proxy_triangles: number | null };
}

/** Corruption checks of the quad mesh against the input: any non-zero count is broken output. */
export interface Corruption {
  non_manifold_edges: number;
  inconsistent_edges: number;
  non_manifold_vertices: number;
  degenerate_faces: number;
  flipped_faces: number;
  input_boundary_loops: number;
  output_boundary_loops: number;
  lost_components: number;
}

/** TopGen Table 1's metrics of the quad mesh (unit bounding-box diagonal). */
export interface QualityReport {
  vertices: number;
  faces: number;
  quad_fraction: number;
  /** Irregular vertices (interior valence != 4, boundary valence != 3 except input corners). */
  irregular: number;
  /** Chamfer distance x 1e5. */
  chamfer_e5: number;
  hausdorff: number;
  /** Mean scaled Jacobian and 1 - mean, fractions of quads below 0.3 and below 0. */
  sj_mean: number;
  sj_one_minus_mean: number;
  sj_below_0_3: number;
  sj_below_0: number;
  output_components: number;
  corruption: Corruption;
  corrupted: boolean;
}

/** The result of `remesh`. */
export interface RemeshResult {
  /** The imported mesh after welding and cleaning, with its edges. */
  input: InputArrays;
  /** The quad mesh (pure quads). */
  quads: QuadArrays;
  /** The structure lines, as polylines of positions on the input mesh and as an edge mask. */
  lines: StructureLineArrays;
  /** The cross-field: two segments (a cross) per input face, through its barycenter. */
  field: PolylineArrays;
  report: Report;
}

/** A mesh file: its name (which tells the format) and bytes. */
export interface MeshFile { name: string; bytes: Uint8Array }
"#;

#[wasm_bindgen]
extern "C" {
    /// JS [`RemeshOptions`](crate::pipeline::Options) (see the TypeScript section).
    #[wasm_bindgen(typescript_type = "RemeshOptions")]
    pub type RemeshOptionsJs;

    /// JS `SideFiles`: a `Map` or a plain object from names to `Uint8Array`s.
    #[wasm_bindgen(typescript_type = "SideFiles")]
    pub type SideFilesJs;

    /// JS `ProgressCallback`.
    #[wasm_bindgen(typescript_type = "ProgressCallback")]
    pub type ProgressCallbackJs;

    /// JS `RemeshResult`.
    #[wasm_bindgen(typescript_type = "RemeshResult")]
    pub type RemeshResultJs;

    /// JS `InputArrays`.
    #[wasm_bindgen(typescript_type = "InputArrays")]
    pub type InputArraysJs;

    /// JS `TriangleArrays`.
    #[wasm_bindgen(typescript_type = "TriangleArrays")]
    pub type TriangleArraysJs;

    /// JS `PolygonArrays`.
    #[wasm_bindgen(typescript_type = "PolygonArrays")]
    pub type PolygonArraysJs;

    /// JS `PolylineArrays`.
    #[wasm_bindgen(typescript_type = "PolylineArrays")]
    pub type PolylineArraysJs;

    /// JS `MeshFile`.
    #[wasm_bindgen(typescript_type = "MeshFile")]
    pub type MeshFileJs;
}

/// Installs the panic hook (once), so a panic, which is a bug, at least logs its message.
fn init() {
    console_error_panic_hook::set_once();
}

/// The JS exception for a crate error: an `Error` with the same message.
fn js_error(e: Error) -> JsError {
    JsError::new(&e.to_string())
}

/// Sets `key` on a plain JS object (cannot fail on an `Object::new()`).
fn set(target: &Object, key: &str, value: &JsValue) {
    let _ = Reflect::set(target, &JsValue::from_str(key), value);
}

/// Gets `key` from a JS object as a typed array of type `T`, or says what is wrong.
fn get_array<T: JsCast>(source: &JsValue, key: &str, what: &str) -> Result<T, Error> {
    Reflect::get(source, &JsValue::from_str(key))
        .ok()
        .and_then(|v| v.dyn_into::<T>().ok())
        .ok_or_else(|| Error::Export(format!("{key} must be a {what}")))
}

/// Positions as a flat `Float32Array` (x, y, z per vertex).
fn positions_array(positions: &[Vec3]) -> Float32Array {
    let flat: Vec<f32> = positions.iter().flat_map(|p| p.to_array()).collect();
    Float32Array::from(flat.as_slice())
}

/// Flat `x, y, z` floats back to positions.
fn positions_from(array: &Float32Array) -> Result<Vec<Vec3>, Error> {
    let flat = array.to_vec();
    if flat.len() % 3 != 0 {
        return Err(Error::Export(format!(
            "positions has {} floats, not a multiple of 3",
            flat.len()
        )));
    }
    Ok(flat.chunks_exact(3).map(Vec3::from_slice).collect())
}

/// Compressed-row offsets checked against the number of items they index.
fn rows_from(offsets: &Uint32Array, items: usize, what: &str) -> Result<Vec<u32>, Error> {
    let offsets = offsets.to_vec();
    let ok = offsets.first() == Some(&0)
        && offsets.windows(2).all(|w| w[0] <= w[1])
        && offsets.last().map(|&l| l as usize) == Some(items);
    if ok {
        Ok(offsets)
    } else {
        Err(Error::Export(format!(
            "{what} must start at 0, never decrease and end at {items}"
        )))
    }
}

fn input_arrays(mesh: &TriMesh, topology: &Topology) -> Object {
    let out = Object::new();
    set(&out, "positions", &positions_array(&mesh.positions));
    let flat: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    set(&out, "indices", &Uint32Array::from(flat.as_slice()));
    set(&out, "edges", &edges_array(&topology.edges));
    out
}

/// A mesh's edges, two vertex indices each, flat.
fn edges_array(edges: &[[u32; 2]]) -> Uint32Array {
    Uint32Array::from(edges.as_flattened())
}

/// The JS `StructureLineArrays` of `lines` on `mesh`: polylines and one flag per edge.
fn structure_line_arrays(mesh: &TriMesh, lines: &StructureLines) -> Object {
    let out = polyline_arrays(&pipeline::line_polylines(mesh, lines));
    let mask: Vec<u8> = lines.edge_mask.iter().map(|&m| u8::from(m)).collect();
    set(&out, "edgeMask", &Uint8Array::from(mask.as_slice()).into());
    out
}

/// A triangle mesh from its JS arrays, checked.
fn tri_mesh_from(mesh: &TriangleArraysJs) -> Result<TriMesh, Error> {
    let positions = positions_from(&get_array(mesh, "positions", "Float32Array")?)?;
    let indices = get_array::<Uint32Array>(mesh, "indices", "Uint32Array")?.to_vec();
    if indices.len() % 3 != 0 {
        return Err(Error::InvalidMesh(format!(
            "indices has {} entries, not a multiple of 3",
            indices.len()
        )));
    }
    let triangles = indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .collect();
    TriMesh::new(positions, triangles)
}

fn quad_arrays(mesh: &PolyMesh) -> Object {
    let out = Object::new();
    set(&out, "positions", &positions_array(&mesh.positions));
    let mut offsets = vec![0u32];
    let mut indices = Vec::new();
    for f in mesh.faces() {
        indices.extend_from_slice(f);
        offsets.push(indices.len() as u32);
    }
    set(&out, "faceOffsets", &Uint32Array::from(offsets.as_slice()));
    set(&out, "faceIndices", &Uint32Array::from(indices.as_slice()));
    let triangles: Vec<u32> = mesh.triangulate().into_iter().flatten().collect();
    set(&out, "triangles", &Uint32Array::from(triangles.as_slice()));
    let edges: Vec<u32> = mesh.edges().into_iter().flatten().collect();
    set(&out, "edges", &Uint32Array::from(edges.as_slice()));
    out
}

fn polyline_arrays(lines: &[Polyline]) -> Object {
    let out = Object::new();
    let points: Vec<Vec3> = lines.iter().flatten().copied().collect();
    set(&out, "positions", &positions_array(&points));
    let mut offsets = vec![0u32];
    for line in lines {
        offsets.push(offsets[offsets.len() - 1] + line.len() as u32);
    }
    set(&out, "offsets", &Uint32Array::from(offsets.as_slice()));
    out
}

/// Any serialisable report as a plain JS object (through JSON).
fn json_js(report: &impl serde::Serialize) -> Result<JsValue, Error> {
    let json = serde_json::to_string(report)
        .map_err(|e| Error::Export(format!("cannot write the report: {e}")))?;
    js_sys::JSON::parse(&json)
        .map_err(|_| Error::Export("cannot read the report back as JSON".into()))
}

/// What a run's network needs from the JS options: `backend` and `weights`, which are not
/// pipeline options (weights are bytes and never go through JSON).
#[derive(Debug, Default)]
struct NetworkChoice {
    /// `"auto"`, `"cpu"` or `"webgpu"` (also `"wgpu"`).
    backend: Option<String>,
    /// A weight file.
    weights: Option<Vec<u8>>,
    /// Skip the network: the classical path.
    classical: bool,
    /// `predict` only: the share (index, count) of the queries to decode.
    part: Option<(usize, usize)>,
    /// The network's outputs computed elsewhere (arrays of a whole `predict`).
    prediction: Option<Object>,
}

/// Takes `key` off the JS object `rest`, returning its value (undefined when absent).
fn take(rest: &Object, key: &str) -> JsValue {
    let key = JsValue::from_str(key);
    let value = Reflect::get(rest, &key).unwrap_or(JsValue::UNDEFINED);
    let _ = Reflect::delete_property(rest, &key);
    value
}

/// Options from a JS object: `backend` and `weights` read directly, the rest through JSON,
/// so unknown or mistyped fields are errors.
fn options_from(options: Option<RemeshOptionsJs>) -> Result<(Options, NetworkChoice), Error> {
    let Some(options) = options.filter(|o| !o.is_undefined() && !o.is_null()) else {
        return Ok((Options::default(), NetworkChoice::default()));
    };
    if !options.is_object() {
        return Err(Error::InvalidOption(
            "options must be a plain object".into(),
        ));
    }
    let rest = Object::assign(&Object::new(), options.unchecked_ref());
    let backend = take(&rest, "backend");
    let backend = if backend.is_undefined() || backend.is_null() {
        None
    } else {
        Some(backend.as_string().ok_or_else(|| {
            Error::InvalidOption("backend must be \"auto\", \"cpu\" or \"webgpu\"".into())
        })?)
    };
    let weights = take(&rest, "weights");
    let weights = if weights.is_undefined() || weights.is_null() {
        None
    } else if weights.is_instance_of::<Uint8Array>()
        || weights.is_instance_of::<js_sys::ArrayBuffer>()
    {
        Some(Uint8Array::new(&weights).to_vec())
    } else {
        return Err(Error::InvalidOption(
            "weights must be a Uint8Array or an ArrayBuffer".into(),
        ));
    };
    let classical = take(&rest, "classical");
    let classical = if classical.is_undefined() || classical.is_null() {
        false
    } else {
        classical
            .as_bool()
            .ok_or_else(|| Error::InvalidOption("classical must be true or false".into()))?
    };
    let part = take(&rest, "part");
    let part = if part.is_undefined() || part.is_null() {
        None
    } else {
        let number = |key: &str| {
            Reflect::get(&part, &JsValue::from_str(key))
                .ok()
                .and_then(|v| v.as_f64())
                .filter(|v| v.fract() == 0.0 && *v >= 0.0 && *v < 1e9)
                .map(|v| v as usize)
        };
        match (number("index"), number("count")) {
            (Some(index), Some(count)) if index < count => Some((index, count)),
            _ => {
                return Err(Error::InvalidOption(
                    "part must be { index, count } with whole numbers 0 <= index < count".into(),
                ))
            }
        }
    };
    let prediction = take(&rest, "prediction");
    let prediction = if prediction.is_undefined() || prediction.is_null() {
        None
    } else if prediction.is_object() {
        if classical {
            return Err(Error::InvalidOption(
                "prediction and classical contradict each other: the prediction is the \
                 network's"
                    .into(),
            ));
        }
        Some(prediction.unchecked_into())
    } else {
        return Err(Error::InvalidOption(
            "prediction must be the arrays of predict (edgeProbabilities, faceField)".into(),
        ));
    };
    let json = js_sys::JSON::stringify(&rest)
        .ok()
        .and_then(|s| s.as_string())
        .ok_or_else(|| Error::InvalidOption("options must be a plain object".into()))?;
    let options = serde_json::from_str(&json).map_err(|e| Error::InvalidOption(e.to_string()))?;
    Ok((
        options,
        NetworkChoice {
            backend,
            weights,
            classical,
            part,
            prediction,
        },
    ))
}

/// The network's outputs of a whole mesh, or of its proxy, from JS arrays
/// (`PredictionArrays` of `predict`, shares concatenated): `edgeProbabilities`, `faceField`
/// (4 per face), `edges` (optional: the edges they are of, two vertices of the mesh each)
/// and the `model` report (`backend`, `inference_ms`, `workers`, `proxy_triangles`). Sizes
/// are checked against the mesh and its proxy by the pipeline, which carries a proxy's
/// back (`Predicted::on_mesh`: along `edges` when there is one per probability).
fn predicted_from(prediction: &Object) -> Result<pipeline::Predicted, Error> {
    let probabilities: Float32Array = get_array(
        prediction,
        "edgeProbabilities",
        "prediction.edgeProbabilities",
    )?;
    let field: Float32Array = get_array(prediction, "faceField", "prediction.faceField")?;
    let field = field.to_vec();
    if field.len() % 4 != 0 {
        return Err(Error::InvalidOption(
            "prediction.faceField must hold 4 numbers per face".into(),
        ));
    }
    let face_field: Vec<[f32; 4]> = field
        .chunks_exact(4)
        .map(|c| [c[0], c[1], c[2], c[3]])
        .collect();
    let edges = Reflect::get(prediction, &JsValue::from_str("edges")).unwrap_or_default();
    let proxy_edges = if edges.is_undefined() {
        None
    } else {
        let flat = edges
            .dyn_into::<Uint32Array>()
            .map(|a| a.to_vec())
            .ok()
            .filter(|f| f.len() % 2 == 0)
            .ok_or_else(|| {
                Error::InvalidOption(
                    "prediction.edges must be a Uint32Array of two vertices per edge".into(),
                )
            })?;
        Some(flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect())
    };
    let model = Reflect::get(prediction, &JsValue::from_str("model")).unwrap_or_default();
    let field_of = |key: &str| Reflect::get(&model, &JsValue::from_str(key)).ok();
    let backend = match field_of("backend").and_then(|b| b.as_string()).as_deref() {
        Some("wgpu") => "wgpu",
        Some("cpu") | None => "cpu",
        Some(other) => {
            return Err(Error::InvalidOption(format!(
                "prediction.model.backend must be \"cpu\" or \"wgpu\", not {other:?}"
            )))
        }
    };
    let number = |key: &str| field_of(key).and_then(|v| v.as_f64());
    let edge_probabilities = probabilities.to_vec();
    Ok(pipeline::Predicted {
        edge_rows: 0..edge_probabilities.len(),
        face_rows: 0..face_field.len(),
        edge_probabilities,
        face_field,
        model: pipeline::ModelReport {
            backend,
            inference_ms: number("inference_ms")
                .filter(|ms| ms.is_finite())
                .unwrap_or(0.0),
            workers: number("workers")
                .filter(|w| w.fract() == 0.0 && *w >= 1.0 && *w < 1e6)
                .map_or(1, |w| w as usize),
            proxy_triangles: number("proxy_triangles")
                .filter(|n| n.fract() == 0.0 && *n >= 1.0 && *n < 1e12)
                .map(|n| n as usize),
        },
        proxy_edges,
    })
}

/// The network of a run (TopGen Sections 4.1-4.2): the given weights, else the build's
/// embedded ones, else none (the classical path, also when `classical` is set), on the
/// chosen backend. `wait` says
/// whether the caller can await (WebGPU is initialised and read back only asynchronously;
/// without it "auto" means the CPU).
#[cfg(feature = "model")]
async fn network(choice: &NetworkChoice, wait: bool) -> Result<Option<LearnedModel>, Error> {
    use crate::model::{weights, Backend, Model, ModelDevice};
    let backend: Backend = choice.backend.as_deref().unwrap_or("auto").parse()?;
    let given = weights::or_embedded(choice.weights.as_deref());
    let Some(bytes) = given.filter(|_| !choice.classical) else {
        return Ok(None);
    };
    let device = match (backend, wait) {
        (Backend::Wgpu, false) => {
            return Err(Error::InvalidOption(
                "backend \"webgpu\" needs the async API (remeshAsync, or the package's remesh)"
                    .into(),
            ))
        }
        (_, false) => ModelDevice::cpu(),
        (choice, true) => ModelDevice::select_async(choice).await?,
    };
    Model::from_bytes(bytes, &device).map(Some)
}

/// Without the `model` feature there is no network: weights are an error (unless
/// `classical` skips the network anyway), and a backend (nothing to run on it) is only
/// checked for a valid name.
#[cfg(not(feature = "model"))]
async fn network(choice: &NetworkChoice, _wait: bool) -> Result<Option<LearnedModel>, Error> {
    if let Some(other) = choice
        .backend
        .as_deref()
        .filter(|b| !matches!(*b, "auto" | "cpu" | "webgpu" | "wgpu"))
    {
        return Err(Error::InvalidOption(format!(
            "backend must be cpu, wgpu or auto, not {other:?}"
        )));
    }
    match (&choice.weights, choice.classical) {
        (Some(_), false) => Err(Error::InvalidOption(
            "this build has no network (cargo feature `model`): weights cannot be used".into(),
        )),
        _ => Ok(None),
    }
}

/// Side files from a `Map` or a plain object of `Uint8Array`s (or `ArrayBuffer`s).
fn side_files_from(files: Option<SideFilesJs>) -> Result<BTreeMap<String, Vec<u8>>, Error> {
    let mut out = BTreeMap::new();
    let Some(files) = files else {
        return Ok(out);
    };
    let entries: Array = match files.dyn_ref::<Map>() {
        Some(map) => Array::from(&map.entries()),
        None if files.is_object() => Object::entries(files.unchecked_ref()),
        None => {
            return Err(Error::InvalidOption(
                "sideFiles must be a Map or an object".into(),
            ))
        }
    };
    for entry in entries.iter() {
        let entry: Array = entry.unchecked_into();
        let name = entry
            .get(0)
            .as_string()
            .ok_or_else(|| Error::InvalidOption("sideFiles must have string names".into()))?;
        let value = entry.get(1);
        let bytes = if value.is_instance_of::<Uint8Array>()
            || value.is_instance_of::<js_sys::ArrayBuffer>()
        {
            Uint8Array::new(&value).to_vec()
        } else {
            return Err(Error::InvalidOption(format!(
                "sideFiles[{name:?}] must be a Uint8Array or an ArrayBuffer"
            )));
        };
        out.insert(name, bytes);
    }
    Ok(out)
}

/// Runs the pipeline on the bytes of a mesh file (`.glb`, `.gltf`, `.obj`, `.stl`; `name`
/// tells the format when the bytes do not), with the files a `.gltf` refers to in
/// `sideFiles`. `onProgress(stage, fraction)` is called as stages start; returning
/// `false` (or throwing) cancels the run. Throws an `Error` with the pipeline's message for
/// bad input or options. The network, when it runs, runs on the CPU here: WebGPU needs
/// `remeshAsync`.
#[wasm_bindgen]
pub fn remesh(
    bytes: &[u8],
    name: &str,
    #[wasm_bindgen(js_name = sideFiles)] side_files: Option<SideFilesJs>,
    options: Option<RemeshOptionsJs>,
    #[wasm_bindgen(js_name = onProgress)] on_progress: Option<ProgressCallbackJs>,
) -> Result<RemeshResultJs, JsError> {
    init();
    let (options, choice) = options_from(options).map_err(js_error)?;
    let side_files = side_files_from(side_files).map_err(js_error)?;
    let input = Input {
        bytes,
        name,
        side_files: &side_files,
    };
    let mut progress = progress_from(on_progress.as_ref());
    if let Some(prediction) = &choice.prediction {
        return remesh_predicted(&input, &options, prediction, &mut progress);
    }
    let model = ready::poll_once(network(&choice, false))
        .unwrap_or_else(|| Err(Error::Model("the CPU network did not load at once".into())))
        .map_err(js_error)?;
    let output =
        pipeline::run_with(&input, &options, model.as_ref(), &mut progress).map_err(js_error)?;
    result_js(&output)
}

/// `remesh` as a promise, with the network on WebGPU when `backend` allows it and
/// `navigator.gpu` has an adapter (initialised once per instance), else on the CPU;
/// `report.model.backend` says which ran.
#[wasm_bindgen(js_name = remeshAsync)]
pub async fn remesh_async(
    bytes: Vec<u8>,
    name: String,
    #[wasm_bindgen(js_name = sideFiles)] side_files: Option<SideFilesJs>,
    options: Option<RemeshOptionsJs>,
    #[wasm_bindgen(js_name = onProgress)] on_progress: Option<ProgressCallbackJs>,
) -> Result<RemeshResultJs, JsError> {
    init();
    let (options, choice) = options_from(options).map_err(js_error)?;
    let side_files = side_files_from(side_files).map_err(js_error)?;
    let input = Input {
        bytes: &bytes,
        name: &name,
        side_files: &side_files,
    };
    let mut progress = progress_from(on_progress.as_ref());
    if let Some(prediction) = &choice.prediction {
        return remesh_predicted(&input, &options, prediction, &mut progress);
    }
    let model = network(&choice, true).await.map_err(js_error)?;
    let output = pipeline::run_with_async(&input, &options, model.as_ref(), &mut progress)
        .await
        .map_err(js_error)?;
    result_js(&output)
}

/// `remesh` and `remeshAsync` with `options.prediction`: the learned path on the given
/// network outputs, no network run.
fn remesh_predicted(
    input: &Input,
    options: &Options,
    prediction: &Object,
    progress: &mut dyn FnMut(&str, f32) -> bool,
) -> Result<RemeshResultJs, JsError> {
    let predicted = predicted_from(prediction).map_err(js_error)?;
    let output =
        pipeline::run_with_prediction(input, options, predicted, progress).map_err(js_error)?;
    result_js(&output)
}

/// The mesh a run of `remesh` on these bytes remeshes (its import stage: the file read,
/// cleaned and welded as `options` say), with its edges: the input of `predict` in worker
/// processes before `remesh` with `options.prediction`. Throws for bad input as `remesh`.
#[wasm_bindgen(js_name = importMesh)]
pub fn import_mesh(
    bytes: &[u8],
    name: &str,
    #[wasm_bindgen(js_name = sideFiles)] side_files: Option<SideFilesJs>,
    options: Option<RemeshOptionsJs>,
) -> Result<InputArraysJs, JsError> {
    init();
    let (options, _) = options_from(options).map_err(js_error)?;
    let side_files = side_files_from(side_files).map_err(js_error)?;
    let input = Input {
        bytes,
        name,
        side_files: &side_files,
    };
    let mesh = pipeline::import_mesh(&input, &options).map_err(js_error)?;
    let topology = Topology::new(&mesh);
    Ok(input_arrays(&mesh, &topology).unchecked_into())
}

/// Runs the stages from the cross-field on (`field`, then the remesher when there is one)
/// on a mesh from an earlier result (`result.input`) with the structure lines given as
/// one flag per edge of `result.input.edges` (`edgeMask`, nonzero = line), kept exactly:
/// the re-run after editing the layout, without re-importing the file. Throws when the
/// arrays do not fit together; progress and cancellation as in `remesh`.
#[wasm_bindgen(js_name = remeshWithLines)]
pub fn remesh_with_lines(
    input: &TriangleArraysJs,
    #[wasm_bindgen(js_name = edgeMask)] edge_mask: &[u8],
    options: Option<RemeshOptionsJs>,
    #[wasm_bindgen(js_name = onProgress)] on_progress: Option<ProgressCallbackJs>,
) -> Result<RemeshResultJs, JsError> {
    init();
    let (options, _) = options_from(options).map_err(js_error)?;
    let mesh = tri_mesh_from(input).map_err(js_error)?;
    let topology = Topology::new(&mesh);
    let mask: Vec<bool> = edge_mask.iter().map(|&m| m != 0).collect();
    let mut progress = progress_from(on_progress.as_ref());
    let output = pipeline::run_with_lines(mesh, topology, &mask, &options, &mut progress)
        .map_err(js_error)?;
    result_js(&output)
}

/// The pipeline's progress callback calling the JS one (`false` or a throw cancels).
fn progress_from(callback: Option<&ProgressCallbackJs>) -> impl FnMut(&str, f32) -> bool + '_ {
    let callback: Option<&Function> = callback.map(|f| f.unchecked_ref());
    move |stage: &str, fraction: f32| match callback {
        Some(f) => f
            .call2(
                &JsValue::NULL,
                &JsValue::from_str(stage),
                &JsValue::from_f64(f64::from(fraction)),
            )
            .is_ok_and(|r| r != JsValue::FALSE),
        None => true,
    }
}

/// The JS `RemeshResult` of a run.
fn result_js(output: &Output) -> Result<RemeshResultJs, JsError> {
    let out = Object::new();
    set(
        &out,
        "input",
        &input_arrays(&output.mesh, &output.topology).into(),
    );
    set(&out, "quads", &quad_arrays(&output.quads).into());
    let lines = structure_line_arrays(&output.mesh, &output.lines);
    set(&out, "lines", &lines.into());
    set(
        &out,
        "field",
        &polyline_arrays(&output.field_crosses()).into(),
    );
    set(&out, "report", &json_js(&output.report).map_err(js_error)?);
    Ok(out.unchecked_into())
}

/// The names of the options `remesh` and `remeshWithLines` accept (the keys of
/// `RemeshOptions`, from [`Options`]' defaults, `prediction`, plus the network's `backend`,
/// `weights`, `classical` and `part` in a build with the network), so a page offers only
/// the controls this build understands (e.g. a backend switch only in a build with the
/// network).
#[wasm_bindgen(js_name = optionNames, unchecked_return_type = "string[]")]
pub fn option_names() -> Array {
    let names = Array::new();
    if let Ok(serde_json::Value::Object(defaults)) = serde_json::to_value(Options::default()) {
        for key in defaults.keys() {
            names.push(&JsValue::from_str(key));
        }
    }
    if cfg!(feature = "model") {
        names.push(&JsValue::from_str("backend"));
        names.push(&JsValue::from_str("weights"));
        names.push(&JsValue::from_str("classical"));
        names.push(&JsValue::from_str("part"));
    }
    names.push(&JsValue::from_str("prediction"));
    names
}

/// The sample mesh embedded in the package (what the page shows at start), as a file.
#[wasm_bindgen]
pub fn sample() -> MeshFileJs {
    init();
    let out = Object::new();
    set(&out, "name", &JsValue::from_str(pipeline::SAMPLE_NAME));
    set(
        &out,
        "bytes",
        &Uint8Array::from(pipeline::SAMPLE_OBJ).into(),
    );
    out.unchecked_into()
}

/// A polygon mesh from its JS arrays, checked (the arrays may come from anywhere).
fn poly_mesh_from(mesh: &PolygonArraysJs) -> Result<PolyMesh, Error> {
    let positions = positions_from(&get_array(mesh, "positions", "Float32Array")?)?;
    let indices = get_array::<Uint32Array>(mesh, "faceIndices", "Uint32Array")?.to_vec();
    let offsets = rows_from(
        &get_array(mesh, "faceOffsets", "Uint32Array")?,
        indices.len(),
        "faceOffsets",
    )?;
    let faces: Vec<Vec<u32>> = offsets
        .windows(2)
        .map(|w| indices[w[0] as usize..w[1] as usize].to_vec())
        .collect();
    PolyMesh::new(positions, &faces).map_err(|e| Error::Export(e.to_string()))
}

/// Polylines from their JS arrays, checked.
fn polylines_from(lines: &PolylineArraysJs) -> Result<Vec<Polyline>, Error> {
    let positions = positions_from(&get_array(lines, "positions", "Float32Array")?)?;
    let offsets = rows_from(
        &get_array(lines, "offsets", "Uint32Array")?,
        positions.len(),
        "offsets",
    )?;
    Ok(offsets
        .windows(2)
        .map(|w| positions[w[0] as usize..w[1] as usize].to_vec())
        .collect())
}

/// OBJ bytes of a polygon mesh (quads stay quads), e.g. `RemeshResult.quads`.
#[wasm_bindgen(js_name = exportObj)]
pub fn export_obj(mesh: &PolygonArraysJs) -> Result<Uint8Array, JsError> {
    init();
    let mesh = poly_mesh_from(mesh).map_err(js_error)?;
    Ok(Uint8Array::from(export::obj(&mesh).as_slice()))
}

/// GLB bytes of a polygon mesh (triangles plus its edges as lines) and, when given, the
/// structure lines.
#[wasm_bindgen(js_name = exportGlb)]
pub fn export_glb(
    mesh: &PolygonArraysJs,
    lines: Option<PolylineArraysJs>,
) -> Result<Uint8Array, JsError> {
    init();
    let mesh = poly_mesh_from(mesh).map_err(js_error)?;
    let lines = match lines {
        Some(l) => polylines_from(&l).map_err(js_error)?,
        None => Vec::new(),
    };
    let bytes = export::glb(&mesh, &lines).map_err(js_error)?;
    Ok(Uint8Array::from(bytes.as_slice()))
}

/// OBJ bytes of polylines as `l` elements (the structure lines).
#[wasm_bindgen(js_name = exportLinesObj)]
pub fn export_lines_obj(lines: &PolylineArraysJs) -> Result<Uint8Array, JsError> {
    init();
    let lines = polylines_from(lines).map_err(js_error)?;
    Ok(Uint8Array::from(export::polylines_obj(&lines).as_slice()))
}
