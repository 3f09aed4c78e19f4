//! The pipeline's stages one by one for JS callers that drive them themselves (an editor
//! that shows the network's probabilities before choosing the lines, or brings its own
//! lines or field): `predict`, `lines`, `field` and `quadrangulate`, each on a triangle
//! mesh given as arrays (a result's `input`, or an indexed, welded mesh of the caller's).
//! Per-edge arrays follow the edge order of `lines(...).edges` (the same as a result's
//! `input.edges` for the same arrays). The same functions as `pipeline`'s stage functions
//! natively (DESIGN.md "The path of one mesh").

use glam::Vec3;
use js_sys::{Float32Array, Object};
use wasm_bindgen::prelude::*;

use super::{
    edges_array, init, js_error, json_js, network, options_from, polyline_arrays, positions_array,
    quad_arrays, set, structure_line_arrays, tri_mesh_from, NetworkChoice, RemeshOptionsJs,
    TriangleArraysJs,
};
use crate::error::Error;
use crate::field::{self, CrossField};
use crate::mesh::{Topology, TriMesh};
use crate::metrics;
use crate::pipeline::{self, FieldReport, LearnedModel, Options, Predicted};

#[wasm_bindgen(typescript_custom_section)]
const TS_STAGE_TYPES: &'static str = r#"
/** The network's prediction on a mesh (`predict`). */
export interface PredictionArrays {
  /** sigmoid(logit) per edge (the order of `edges`): the probability of a structure line. */
  edgeProbabilities: Float32Array;
  /**
   * Per face, (Re c0, Im c0, Re c1, Im c1) of the cross-field's polyvector in the face
   * frame. On a dense mesh read through its proxy the network decodes no face field (the
   * proxy's is not used): a share's is empty, the whole prediction's all zeros.
   */
  faceField: Float32Array;
  /**
   * The edges the probabilities are of, two vertex indices of the mesh each: the mesh's,
   * or, for a share (`options.part`) of a dense mesh, those of the coarser proxy the
   * network reads instead (`model.proxy_triangles`; every proxy vertex is a vertex of the
   * mesh); `remesh` with `options.prediction` carries the proxy's shares, concatenated,
   * back to the mesh along these edges.
   */
  edges: Uint32Array;
  /**
   * The rows [start, end) of the edges and of the faces (of the mesh, or of its proxy as
   * `edges` says) these arrays hold: all of them, unless `options.part` asked for one
   * share of the queries.
   */
  edgeRange: [number, number];
  faceRange: [number, number];
  /**
   * Where the network ran ("wgpu": WebGPU), how long it took, in how many processes, and
   * the triangles of the proxy it read instead of a dense mesh (null: the mesh itself).
   */
  model: { backend: "cpu" | "wgpu"; inference_ms: number; workers: number; proxy_triangles: number | null };
}

/** The structure lines of a mesh (`lines`), with the edge order their mask follows. */
export interface LineArrays extends StructureLineArrays {
  /** The mesh's edges, two vertex indices each; `edgeMask` has one flag per edge. */
  edges: Uint32Array;
}

/** A solved cross-field (`field`). */
export interface FieldArrays {
  /** One unit direction of the cross per face (x, y, z); the other is its quarter turn. */
  directions: Float32Array;
  /** Two segments (a cross) per face, through its barycenter, for display. */
  crosses: PolylineArrays;
  /** The field's singular vertices with their indices. */
  report: {
    singularities: number;
    index_sum: number;
    singular_vertices: { vertex: number; index: number }[];
  };
}

/** A quad mesh and its quality against the input (`quadrangulate`). */
export interface QuadStage {
  quads: QuadArrays;
  quality: QualityReport;
}
"#;

#[wasm_bindgen]
extern "C" {
    /// JS `PredictionArrays`.
    #[wasm_bindgen(typescript_type = "PredictionArrays")]
    pub type PredictionArraysJs;

    /// JS `LineArrays`.
    #[wasm_bindgen(typescript_type = "LineArrays")]
    pub type LineArraysJs;

    /// JS `FieldArrays`.
    #[wasm_bindgen(typescript_type = "FieldArrays")]
    pub type FieldArraysJs;

    /// JS `QuadStage`.
    #[wasm_bindgen(typescript_type = "QuadStage")]
    pub type QuadStageJs;
}

/// The mesh of a stage call, its topology, the options and the network's backend and
/// weights (used by `predict` only).
fn stage_input(
    mesh: &TriangleArraysJs,
    options: Option<RemeshOptionsJs>,
) -> Result<(TriMesh, Topology, Options, NetworkChoice), Error> {
    let (options, choice) = options_from(options)?;
    options.validate()?;
    let mesh = tri_mesh_from(mesh)?;
    let topology = Topology::new(&mesh);
    Ok((mesh, topology, options, choice))
}

/// `count` groups of `N` floats from a `Float32Array`, or says what is wrong.
fn groups<const N: usize>(
    array: &Float32Array,
    count: usize,
    what: &str,
) -> Result<Vec<[f32; N]>, Error> {
    let flat = array.to_vec();
    if flat.len() != count * N || flat.iter().any(|x| !x.is_finite()) {
        return Err(Error::InvalidOption(format!(
            "{what} must hold {N} finite numbers per face ({} for this mesh), not {}",
            count * N,
            flat.len()
        )));
    }
    Ok(flat
        .chunks_exact(N)
        .map(|c| std::array::from_fn(|i| c[i]))
        .collect())
}

/// One flag per edge from a `Uint8Array` (nonzero = line), checked against the edge count.
fn mask_from(edge_mask: &[u8], topology: &Topology) -> Result<Vec<bool>, Error> {
    if edge_mask.len() != topology.edge_count() {
        return Err(Error::InvalidOption(format!(
            "edgeMask has {} entries but the mesh has {} edges",
            edge_mask.len(),
            topology.edge_count()
        )));
    }
    Ok(edge_mask.iter().map(|&m| m != 0).collect())
}

/// The network stage (TopGen Sections 4.1-4.2): Sharp Edge Sampling, the queries and the
/// network on `mesh`, with the weights of `options.weights` (or the build's own) on
/// `options.backend`; with `options.part` only that share of the queries is decoded.
/// Throws when the build has no network or `options.classical` is set.
#[wasm_bindgen(js_name = predict)]
pub async fn predict_js(
    mesh: TriangleArraysJs,
    options: Option<RemeshOptionsJs>,
) -> Result<PredictionArraysJs, JsError> {
    init();
    let (mesh, topology, options, choice) = stage_input(&mesh, options).map_err(js_error)?;
    let model = network(&choice, true)
        .await
        .map_err(js_error)?
        .ok_or_else(|| {
            js_error(Error::Model(
                "no network: options.classical is set, or the build has no weights".into(),
            ))
        })?;
    let part = choice.part.unwrap_or((0, 1));
    let predicted = run_network(&mesh, &topology, &options, &model, part)
        .await
        .map_err(js_error)?;
    let out = Object::new();
    set(
        &out,
        "edgeProbabilities",
        &Float32Array::from(predicted.edge_probabilities.as_slice()).into(),
    );
    let flat: Vec<f32> = predicted.face_field.iter().flatten().copied().collect();
    set(
        &out,
        "faceField",
        &Float32Array::from(flat.as_slice()).into(),
    );
    let edges = predicted.proxy_edges.as_ref().unwrap_or(&topology.edges);
    set(&out, "edges", &edges_array(edges).into());
    let range = |r: &std::ops::Range<usize>| -> JsValue {
        js_sys::Array::of2(&(r.start as f64).into(), &(r.end as f64).into()).into()
    };
    set(&out, "edgeRange", &range(&predicted.edge_rows));
    set(&out, "faceRange", &range(&predicted.face_rows));
    set(&out, "model", &json_js(&predicted.model).map_err(js_error)?);
    Ok(out.unchecked_into())
}

/// The network on share `(index, count)` of the queries of `mesh`.
#[cfg(feature = "model")]
async fn run_network(
    mesh: &TriMesh,
    topology: &Topology,
    options: &Options,
    model: &LearnedModel,
    (index, count): (usize, usize),
) -> Result<Predicted, Error> {
    let part = crate::model::QueryPart::new(index, count)?;
    pipeline::predict_part(mesh, topology, options, model, part).await
}

/// Without the `model` feature there is no network to run (`network` never returns one).
#[cfg(not(feature = "model"))]
async fn run_network(
    _: &TriMesh,
    _: &Topology,
    _: &Options,
    model: &LearnedModel,
    _: (usize, usize),
) -> Result<Predicted, Error> {
    match *model {}
}

/// The structure-lines stage: from `edgeProbabilities` (one per edge, e.g. `predict`'s),
/// refined by the built-in line refiner, at `options.lineThreshold`, or without them the classical lines at `options.sharpAngleDeg`.
#[wasm_bindgen(js_name = lines)]
pub fn lines_js(
    mesh: &TriangleArraysJs,
    options: Option<RemeshOptionsJs>,
    #[wasm_bindgen(js_name = edgeProbabilities)] edge_probabilities: Option<Vec<f32>>,
) -> Result<LineArraysJs, JsError> {
    init();
    let (mesh, topology, options, _) = stage_input(mesh, options).map_err(js_error)?;
    let lines =
        pipeline::structure_lines(&mesh, &topology, edge_probabilities.as_deref(), &options)
            .map_err(js_error)?;
    let out = structure_line_arrays(&mesh, &lines);
    set(&out, "edges", &edges_array(&topology.edges).into());
    Ok(out.unchecked_into())
}

/// The cross-field stage: solved with the lines `edgeMask` as hard constraints and, when
/// given, the network's `faceField` (4 numbers per face, as from `predict`) as soft target.
#[wasm_bindgen(js_name = field)]
pub fn field_js(
    mesh: &TriangleArraysJs,
    #[wasm_bindgen(js_name = edgeMask)] edge_mask: &[u8],
    options: Option<RemeshOptionsJs>,
    #[wasm_bindgen(js_name = faceField)] face_field: Option<Float32Array>,
) -> Result<FieldArraysJs, JsError> {
    init();
    let (mesh, topology, _, _) = stage_input(mesh, options).map_err(js_error)?;
    let mask = mask_from(edge_mask, &topology).map_err(js_error)?;
    let target = face_field
        .map(|f| groups::<4>(&f, mesh.triangle_count(), "faceField"))
        .transpose()
        .map_err(js_error)?;
    let field: CrossField =
        pipeline::cross_field(&mesh, &topology, &mask, target.as_deref()).map_err(js_error)?;
    let out = Object::new();
    set(
        &out,
        "directions",
        &positions_array(&field.directions()).into(),
    );
    set(
        &out,
        "crosses",
        &polyline_arrays(&pipeline::field_crosses(&mesh, &field)).into(),
    );
    let singularities = field::singularities(&mesh, &topology, &field);
    set(
        &out,
        "report",
        &json_js(&FieldReport::new(&singularities)).map_err(js_error)?,
    );
    Ok(out.unchecked_into())
}

/// The remesh stage: pure quads at the options' density with the lines `edgeMask` as hard
/// constraints and, when given, `directions` (3 numbers per face, as from `field`) as soft
/// guidance; with the quad mesh's quality against `mesh`.
#[wasm_bindgen(js_name = quadrangulate)]
pub fn quadrangulate_js(
    mesh: &TriangleArraysJs,
    #[wasm_bindgen(js_name = edgeMask)] edge_mask: &[u8],
    directions: Option<Float32Array>,
    options: Option<RemeshOptionsJs>,
) -> Result<QuadStageJs, JsError> {
    init();
    let (mesh, topology, options, _) = stage_input(mesh, options).map_err(js_error)?;
    let mask = mask_from(edge_mask, &topology).map_err(js_error)?;
    let directions: Option<Vec<Vec3>> = directions
        .map(|d| groups::<3>(&d, mesh.triangle_count(), "directions"))
        .transpose()
        .map_err(js_error)?
        .map(|d| d.into_iter().map(Vec3::from_array).collect());
    let quads = pipeline::quadrangulate(&mesh, &topology, &mask, directions.as_deref(), &options)
        .map_err(js_error)?;
    let out = Object::new();
    set(&out, "quads", &quad_arrays(&quads).into());
    set(
        &out,
        "quality",
        &json_js(&metrics::report(&mesh, &quads)).map_err(js_error)?,
    );
    Ok(out.unchecked_into())
}
