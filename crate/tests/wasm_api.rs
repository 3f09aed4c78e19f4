//! Tests of the wasm API (`topgen::wasm`) as JS sees it, run by `wasm-pack test --node
//! crate`: import from bytes (GLB, OBJ, a `.gltf` with a side file) with counts and
//! positions checked, structure lines as the native pipeline draws them, errors as JS exceptions with the Rust message, options, progress and
//! cancellation, and the exporters.
#![cfg(target_arch = "wasm32")]

use std::collections::BTreeMap;

use glam::Vec3;
use js_sys::{Float32Array, Map, Object, Reflect, Uint32Array, Uint8Array};
use topgen::io::{export, import, ImportOptions};
use topgen::mesh::{shapes, PolyMesh};
use topgen::pipeline::{self, Input, Options};
use topgen::wasm::{export_glb, export_lines_obj, export_obj, option_names, remesh, sample};
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;
use wasm_bindgen_test::wasm_bindgen_test;

const QUAD_OBJ: &[u8] = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";

fn get(value: &JsValue, path: &str) -> JsValue {
    path.split('.').fold(value.clone(), |v, key| {
        Reflect::get(&v, &JsValue::from_str(key)).unwrap()
    })
}

fn number(value: &JsValue, path: &str) -> f64 {
    get(value, path)
        .as_f64()
        .unwrap_or_else(|| panic!("{path} is not a number"))
}

fn floats(value: &JsValue, path: &str) -> Vec<f32> {
    get(value, path)
        .dyn_into::<Float32Array>()
        .unwrap()
        .to_vec()
}

fn uints(value: &JsValue, path: &str) -> Vec<u32> {
    get(value, path).dyn_into::<Uint32Array>().unwrap().to_vec()
}

fn js<T: JsCast>(json: &str) -> T {
    js_sys::JSON::parse(json).unwrap().unchecked_into()
}

/// The message of the JS exception a call threw.
fn message<T>(r: Result<T, JsError>) -> String {
    let e: JsValue = match r {
        Ok(_) => panic!("the call should throw"),
        Err(e) => e.into(),
    };
    e.dyn_into::<js_sys::Error>()
        .expect("an Error object")
        .message()
        .into()
}

/// Positions as sorted triples, to compare meshes whose vertex order may differ.
fn sorted_points(flat: &[f32]) -> Vec<[f32; 3]> {
    let mut p: Vec<[f32; 3]> = flat.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
    p.sort_by(|a, b| a.partial_cmp(b).unwrap());
    p
}

#[wasm_bindgen_test]
fn obj_bytes_give_counts_and_positions() {
    let r: JsValue = remesh(QUAD_OBJ, "quad.obj", None, None, None)
        .unwrap()
        .into();
    assert_eq!(number(&r, "report.input.vertices"), 4.0);
    assert_eq!(number(&r, "report.input.triangles"), 2.0);
    assert_eq!(number(&r, "report.input.boundary_edges"), 4.0);
    assert_eq!(get(&r, "report.input.format").as_string().unwrap(), "obj");
    let positions = floats(&r, "input.positions");
    assert_eq!(
        sorted_points(&positions),
        vec![[0., 0., 0.], [0., 1., 0.], [1., 0., 0.], [1., 1., 0.]]
    );
    let indices = uints(&r, "input.indices");
    assert_eq!(indices.len(), 6);
    assert!(indices.iter().all(|&i| i < 4));
    let offsets = uints(&r, "quads.faceOffsets");
    assert!(offsets.len() > 1, "a quad mesh is produced");
    assert!(offsets.windows(2).all(|w| w[1] - w[0] == 4), "pure quads");
    assert_eq!(get(&r, "report.quality.corrupted").as_bool(), Some(false));
    // The boundary is a structure line: one closed loop of the 4 corners.
    assert_eq!(uints(&r, "lines.offsets"), vec![0, 5]);
    assert_eq!(number(&r, "report.lines.polylines"), 1.0);
    let stages = get(&r, "report.stages")
        .dyn_into::<js_sys::Array>()
        .unwrap();
    assert_eq!(get(&stages.get(0), "status").as_string().unwrap(), "ran");
}

#[wasm_bindgen_test]
fn glb_bytes_match_the_native_import() {
    let mesh = shapes::rounded_box(4, 0.25);
    let faces: Vec<Vec<u32>> = mesh.triangles.iter().map(|t| t.to_vec()).collect();
    let glb = export::glb(&PolyMesh::new(mesh.positions.clone(), &faces).unwrap(), &[]).unwrap();
    let native = import(&glb, "box.glb", &BTreeMap::new(), &ImportOptions::default()).unwrap();

    let r: JsValue = remesh(&glb, "box.glb", None, None, None).unwrap().into();
    assert_eq!(get(&r, "report.input.format").as_string().unwrap(), "glb");
    assert_eq!(
        number(&r, "report.input.triangles") as usize,
        mesh.triangle_count()
    );
    assert_eq!(number(&r, "report.input.components"), 1.0);
    let expected: Vec<f32> = native
        .mesh
        .positions
        .iter()
        .flat_map(|p| p.to_array())
        .collect();
    assert_eq!(floats(&r, "input.positions"), expected);
    let expected: Vec<u32> = native.mesh.triangles.iter().flatten().copied().collect();
    assert_eq!(uints(&r, "input.indices"), expected);
}

#[wasm_bindgen_test]
fn structure_lines_match_the_native_pipeline() {
    let mesh = shapes::cube(3);
    let faces: Vec<Vec<u32>> = mesh.triangles.iter().map(|t| t.to_vec()).collect();
    let glb = export::glb(&PolyMesh::new(mesh.positions.clone(), &faces).unwrap(), &[]).unwrap();
    let side = BTreeMap::new();
    let input = Input {
        bytes: &glb,
        name: "cube.glb",
        side_files: &side,
    };
    let native = pipeline::run(&input, &Options::default(), &mut |_, _| true).unwrap();
    let polylines = native.line_polylines();
    assert_eq!(polylines.len(), 12, "a cube has 12 crease lines");

    // The native run has no network: compare with the classical path.
    let classical = Some(js(r#"{"classical": true}"#));
    let r: JsValue = remesh(&glb, "cube.glb", None, classical, None)
        .unwrap()
        .into();
    let expected: Vec<f32> = polylines
        .iter()
        .flatten()
        .flat_map(|p| p.to_array())
        .collect();
    assert_eq!(floats(&r, "lines.positions"), expected);
    let mut offsets = vec![0u32];
    for l in &polylines {
        offsets.push(offsets[offsets.len() - 1] + l.len() as u32);
    }
    assert_eq!(uints(&r, "lines.offsets"), offsets);
    assert_eq!(number(&r, "report.lines.polylines"), 12.0);
    assert_eq!(
        get(&r, "report.path").as_string().unwrap(),
        native.report.path
    );
}

#[wasm_bindgen_test]
fn gltf_reads_its_bin_from_side_files() {
    let bin: Vec<u8> = [0f32, 0., 0., 1., 0., 0., 0., 1., 0.]
        .iter()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let gltf = br#"{"asset":{"version":"2.0"},"buffers":[{"uri":"tri.bin","byteLength":36}],
        "bufferViews":[{"buffer":0,"byteLength":36}],
        "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
                      "min":[0,0,0],"max":[1,1,0]}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
        "nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0}"#;
    let files = Map::new();
    files.set(
        &JsValue::from_str("tri.bin"),
        &Uint8Array::from(bin.as_slice()),
    );
    let r: JsValue = remesh(gltf, "tri.gltf", Some(files.unchecked_into()), None, None)
        .unwrap()
        .into();
    assert_eq!(number(&r, "report.input.triangles"), 1.0);
    assert_eq!(
        sorted_points(&floats(&r, "input.positions")),
        vec![[0., 0., 0.], [0., 1., 0.], [1., 0., 0.]]
    );

    let object = Object::new();
    Reflect::set(
        &object,
        &"tri.bin".into(),
        &Uint8Array::from(bin.as_slice()),
    )
    .unwrap();
    let r: JsValue = remesh(gltf, "tri.gltf", Some(object.unchecked_into()), None, None)
        .unwrap()
        .into();
    assert_eq!(number(&r, "report.input.vertices"), 3.0);

    let native = import(
        gltf,
        "tri.gltf",
        &BTreeMap::new(),
        &ImportOptions::default(),
    );
    assert_eq!(
        message(remesh(gltf, "tri.gltf", None, None, None)),
        native.unwrap_err().to_string()
    );
}

#[wasm_bindgen_test]
fn bad_input_throws_the_rust_message() {
    let none = BTreeMap::new();
    let o = ImportOptions::default();
    let cases: [(&[u8], &str); 4] = [
        (b"", "empty.obj"),
        (b"glTF\x02\0\0\0\x40\0\0\0", "truncated.glb"),
        (b"{\"not\": \"gltf\"}", "x.gltf"),
        (b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "nan.obj"),
    ];
    for (bytes, name) in cases {
        let expected = import(bytes, name, &none, &o).unwrap_err().to_string();
        assert_eq!(message(remesh(bytes, name, None, None, None)), expected);
    }
    // The instance survives bad input.
    assert!(remesh(QUAD_OBJ, "quad.obj", None, None, None).is_ok());
}

#[wasm_bindgen_test]
fn options_are_parsed_and_checked() {
    let ok = remesh(
        QUAD_OBJ,
        "quad.obj",
        None,
        Some(js(r#"{"targetFaces": 100, "sharpAngleDeg": 45}"#)),
        None,
    );
    assert!(ok.is_ok());
    let unknown = message(remesh(
        QUAD_OBJ,
        "quad.obj",
        None,
        Some(js(r#"{"targetFace": 100}"#)),
        None,
    ));
    assert!(
        unknown.starts_with("invalid option: unknown field `targetFace`"),
        "{unknown}"
    );
    let range = message(remesh(
        QUAD_OBJ,
        "quad.obj",
        None,
        Some(js(r#"{"targetFaces": 0}"#)),
        None,
    ));
    assert_eq!(
        range,
        "invalid option: targetFaces must be between 1 and 10,000,000"
    );
    let limit = message(remesh(
        QUAD_OBJ,
        "quad.obj",
        None,
        Some(js(r#"{"maxTriangles": 1}"#)),
        None,
    ));
    assert!(limit.starts_with("mesh too large"), "{limit}");
}

#[wasm_bindgen_test]
fn option_names_are_the_options_remesh_accepts() {
    let names: Vec<String> = option_names()
        .iter()
        .map(|n| n.as_string().unwrap())
        .collect();
    for expected in ["targetFaces", "sharpAngleDeg", "seed", "adaptive"] {
        assert!(names.iter().any(|n| n == expected), "{names:?}");
    }
    assert!(!names.iter().any(|n| n == "target_faces"), "{names:?}");
    // Every listed name, set to its default, is accepted.
    let defaults = serde_json::to_string(&Options::default()).unwrap();
    let parsed: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(&defaults).unwrap();
    let mut expected: Vec<String> = parsed.keys().cloned().collect();
    if cfg!(feature = "model") {
        expected.extend(["backend", "weights", "classical", "part"].map(String::from));
    }
    expected.push("prediction".into());
    assert_eq!(expected, names);
    assert!(remesh(QUAD_OBJ, "quad.obj", None, Some(js(&defaults)), None).is_ok());
    let adaptive = Some(js(r#"{"adaptive": true}"#));
    assert!(remesh(QUAD_OBJ, "quad.obj", None, adaptive, None).is_ok());
}

#[wasm_bindgen_test]
fn progress_reports_stages_and_false_cancels() {
    let seen = js_sys::Array::new();
    let record = Closure::<dyn FnMut(String, f64) -> bool>::new({
        let seen = seen.clone();
        move |stage: String, fraction: f64| {
            assert!((0.0..=1.0).contains(&fraction));
            seen.push(&JsValue::from_str(&stage));
            true
        }
    });
    let f: &js_sys::Function = record.as_ref().unchecked_ref();
    remesh(
        QUAD_OBJ,
        "quad.obj",
        None,
        None,
        Some(f.clone().unchecked_into()),
    )
    .unwrap();
    assert_eq!(seen.get(0).as_string().unwrap(), "import");
    assert!(seen.length() > 1);

    let stop = Closure::<dyn FnMut(String, f64) -> bool>::new(|stage: String, _| stage == "import");
    let f: &js_sys::Function = stop.as_ref().unchecked_ref();
    assert_eq!(
        message(remesh(
            QUAD_OBJ,
            "quad.obj",
            None,
            None,
            Some(f.clone().unchecked_into())
        )),
        "cancelled"
    );
}

#[wasm_bindgen_test]
fn sample_is_a_mesh_file_that_remeshes() {
    let s: JsValue = sample().into();
    let name = get(&s, "name").as_string().unwrap();
    let bytes = get(&s, "bytes").dyn_into::<Uint8Array>().unwrap().to_vec();
    let r: JsValue = remesh(&bytes, &name, None, None, None).unwrap().into();
    assert_eq!(number(&r, "report.input.components"), 1.0);
    assert_eq!(number(&r, "report.input.boundary_edges"), 0.0);
}

fn polygon_arrays(positions: &[f32], offsets: &[u32], indices: &[u32]) -> JsValue {
    let o = Object::new();
    Reflect::set(&o, &"positions".into(), &Float32Array::from(positions)).unwrap();
    Reflect::set(&o, &"faceOffsets".into(), &Uint32Array::from(offsets)).unwrap();
    Reflect::set(&o, &"faceIndices".into(), &Uint32Array::from(indices)).unwrap();
    o.into()
}

#[wasm_bindgen_test]
fn exports_write_quads_glb_and_lines() {
    let square = [0., 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0.];
    let quad = polygon_arrays(&square, &[0, 4], &[0, 1, 2, 3]);
    let obj = String::from_utf8(export_obj(quad.unchecked_ref()).unwrap().to_vec()).unwrap();
    assert!(obj.contains("\nf 1 2 3 4\n"), "{obj}");

    let lines = Object::new();
    Reflect::set(
        &lines,
        &"positions".into(),
        &Float32Array::from(&square[..6]),
    )
    .unwrap();
    Reflect::set(
        &lines,
        &"offsets".into(),
        &Uint32Array::from(&[0u32, 2][..]),
    )
    .unwrap();
    let glb = export_glb(quad.unchecked_ref(), Some(lines.clone().unchecked_into()))
        .unwrap()
        .to_vec();
    let back = import(&glb, "q.glb", &BTreeMap::new(), &ImportOptions::default()).unwrap();
    assert_eq!(back.mesh.triangle_count(), 2);
    assert!(back.mesh.positions.contains(&Vec3::new(1.0, 1.0, 0.0)));

    let l = String::from_utf8(export_lines_obj(lines.unchecked_ref()).unwrap().to_vec()).unwrap();
    assert!(l.contains("\nl 1 2\n"), "{l}");

    let bad = polygon_arrays(&square, &[0, 5], &[0, 1, 2, 3]);
    assert_eq!(
        message(export_obj(bad.unchecked_ref())),
        "cannot export: faceOffsets must start at 0, never decrease and end at 4"
    );
    let out_of_range = polygon_arrays(&square, &[0, 4], &[0, 1, 2, 9]);
    assert!(message(export_obj(out_of_range.unchecked_ref())).starts_with("cannot export"));
}
