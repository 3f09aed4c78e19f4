//! The network in the wasm build (TopGen Sections 4.1-4.2) as JS sees it, run by
//! `wasm-pack test --node crate -- --features wgpu`: seeded random weights given as the
//! `weights` option take the learned path on the CPU backend, with the same result as the
//! pipeline called directly; `backend: "auto"` falls back to the CPU where `navigator.gpu`
//! is missing (node), `"webgpu"` then fails with a clear message; bad weights and backends
//! throw.
#![cfg(all(target_arch = "wasm32", feature = "model"))]

use js_sys::{Object, Reflect, Uint8Array};
use topgen::model::{Model, ModelConfig, ModelDevice};
use topgen::pipeline::{self, Input, Options, SAMPLE_NAME, SAMPLE_OBJ};
use topgen::wasm::stages::{field_js, lines_js, predict_js, quadrangulate_js};
use topgen::wasm::{remesh, remesh_async};
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;
use wasm_bindgen_test::wasm_bindgen_test;

/// A network small enough for a quick test ([`ModelConfig::tiny`]), seeded.
fn tiny_model() -> Model {
    Model::random(&ModelConfig::tiny(), 11, &ModelDevice::cpu()).unwrap()
}

fn options(backend: Option<&str>, weights: Option<&[u8]>) -> JsValue {
    let o = Object::new();
    let set = |k: &str, v: &JsValue| Reflect::set(&o, &JsValue::from_str(k), v).unwrap();
    if let Some(b) = backend {
        set("backend", &JsValue::from_str(b));
    }
    if let Some(w) = weights {
        set("weights", &Uint8Array::from(w).into());
    }
    set("targetFaces", &JsValue::from_f64(300.0));
    o.into()
}

fn get(value: &JsValue, path: &str) -> JsValue {
    path.split('.').fold(value.clone(), |v, key| {
        Reflect::get(&v, &JsValue::from_str(key)).unwrap()
    })
}

fn text(value: &JsValue, path: &str) -> String {
    get(value, path)
        .as_string()
        .unwrap_or_else(|| panic!("{path} is not a string"))
}

fn message(e: JsValue) -> String {
    e.dyn_into::<js_sys::Error>()
        .expect("an Error object")
        .message()
        .into()
}

#[wasm_bindgen_test]
fn seeded_weights_run_on_the_cpu_and_match_the_pipeline() {
    let model = tiny_model();
    let bytes = model.to_bytes().unwrap();
    let r: JsValue = remesh(
        SAMPLE_OBJ,
        SAMPLE_NAME,
        None,
        Some(options(Some("cpu"), Some(&bytes)).unchecked_into()),
        None,
    )
    .unwrap()
    .into();
    assert_eq!(text(&r, "report.path"), "learned");
    assert_eq!(text(&r, "report.model.backend"), "cpu");
    assert!(get(&r, "report.model.inference_ms").as_f64().unwrap() > 0.0);

    let side = Default::default();
    let input = Input {
        bytes: SAMPLE_OBJ,
        name: SAMPLE_NAME,
        side_files: &side,
    };
    let o = Options {
        target_faces: 300,
        ..Options::default()
    };
    let direct = pipeline::run_with(&input, &o, Some(&model), &mut |_, _| true).unwrap();
    let line_edges = get(&r, "report.lines.line_edges").as_f64().unwrap();
    assert_eq!(line_edges as usize, direct.report.lines.line_edges);
    let faces = get(&r, "report.output_faces").as_f64().unwrap();
    assert_eq!(faces as usize, direct.report.output_faces);
}

/// `predict`, `lines`, `field` and `quadrangulate` called one by one on a result's input
/// give that learned run's lines and quads.
#[wasm_bindgen_test]
async fn the_stages_one_by_one_match_a_learned_remesh() {
    let bytes = tiny_model().to_bytes().unwrap();
    let opts = || Some(options(Some("cpu"), Some(&bytes)).unchecked_into());
    let r: JsValue = remesh(SAMPLE_OBJ, SAMPLE_NAME, None, opts(), None)
        .unwrap()
        .into();
    let mesh = || get(&r, "input").unchecked_into();
    let predicted: JsValue = predict_js(mesh(), opts()).await.unwrap().into();
    assert_eq!(text(&predicted, "model.backend"), "cpu");
    let probabilities: js_sys::Float32Array = get(&predicted, "edgeProbabilities").unchecked_into();
    let lines: JsValue = lines_js(&mesh(), opts(), Some(probabilities.to_vec()))
        .unwrap()
        .into();
    let mask = Uint8Array::new(&get(&lines, "edgeMask")).to_vec();
    assert_eq!(mask, Uint8Array::new(&get(&r, "lines.edgeMask")).to_vec());
    let face_field = get(&predicted, "faceField").unchecked_into();
    let field: JsValue = field_js(&mesh(), &mask, opts(), Some(face_field))
        .unwrap()
        .into();
    let directions = get(&field, "directions").unchecked_into();
    let quads: JsValue = quadrangulate_js(&mesh(), &mask, Some(directions), opts())
        .unwrap()
        .into();
    let offsets: js_sys::Uint32Array = get(&quads, "quads.faceOffsets").unchecked_into();
    let faces = get(&r, "report.output_faces").as_f64().unwrap() as u32;
    assert_eq!(offsets.length() - 1, faces);
    assert_eq!(get(&quads, "quality.faces").as_f64().unwrap() as u32, faces);
}

#[wasm_bindgen_test]
async fn auto_falls_back_to_the_cpu_without_webgpu() {
    let bytes = tiny_model().to_bytes().unwrap();
    let run = |backend| {
        remesh_async(
            SAMPLE_OBJ.to_vec(),
            SAMPLE_NAME.into(),
            None,
            Some(options(backend, Some(&bytes)).unchecked_into()),
            None,
        )
    };
    for backend in [None, Some("auto")] {
        let r: JsValue = run(backend).await.unwrap().into();
        assert_eq!(text(&r, "report.path"), "learned");
        assert_eq!(text(&r, "report.model.backend"), "cpu");
    }
    #[cfg(feature = "wgpu")]
    {
        let e = message(run(Some("webgpu")).await.err().unwrap().into());
        assert!(e.contains("no WebGPU adapter"), "{e}");
    }
}

#[wasm_bindgen_test]
async fn without_weights_the_built_in_network_runs_and_classical_skips_it() {
    let run = |classical: bool| {
        let o = options(Some("cpu"), None);
        if classical {
            Reflect::set(&o, &JsValue::from_str("classical"), &JsValue::TRUE).unwrap();
        }
        remesh_async(
            SAMPLE_OBJ.to_vec(),
            SAMPLE_NAME.into(),
            None,
            Some(o.unchecked_into()),
            None,
        )
    };
    let r: JsValue = run(false).await.unwrap().into();
    assert_eq!(text(&r, "report.path"), "learned");
    assert_eq!(text(&r, "report.model.backend"), "cpu");
    let r: JsValue = run(true).await.unwrap().into();
    assert_eq!(text(&r, "report.path"), "classical");
    assert!(get(&r, "report.model").is_undefined());
}

#[wasm_bindgen_test]
fn bad_weights_and_backends_throw() {
    let run = |backend, weights: &[u8]| {
        remesh(
            SAMPLE_OBJ,
            SAMPLE_NAME,
            None,
            Some(options(backend, Some(weights)).unchecked_into()),
            None,
        )
        .err()
        .map(|e| message(e.into()))
        .expect("the call should throw")
    };
    let good = tiny_model().to_bytes().unwrap();
    assert!(run(Some("cpu"), b"not weights").contains("not a TopGen weight file"));
    let mut flipped = good.clone();
    let last = flipped.len() - 5;
    flipped[last] ^= 0x10;
    assert!(run(Some("cpu"), &flipped).contains("corrupt"));
    assert!(run(Some("tpu"), &good).contains("backend must be"));
    assert!(run(Some("webgpu"), &good).contains("needs the async API"));
}
