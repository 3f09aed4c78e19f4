//! The wasm-bindgen API of the browser/node package (DESIGN.md: thin; parse options, call
//! the pipeline, convert results). Results are plain JS objects holding typed arrays that
//! own their memory (copies out of the wasm heap), so a worker can transfer them to the
//! page and they stay valid if the instance is later dropped. Every `Error` becomes a JS
//! exception whose message is the error's `Display` text.

use glam::Vec3;
use js_sys::{Float32Array, Object, Reflect, Uint32Array};
use wasm_bindgen::prelude::*;

use crate::mesh::{shapes, TriMesh};

#[wasm_bindgen(typescript_custom_section)]
const TS_TYPES: &'static str = r#"
/** An indexed triangle mesh as flat arrays. */
export interface TriangleArrays {
  /** x, y, z per vertex. */
  positions: Float32Array;
  /** Three vertex indices per triangle, counter-clockwise from outside. */
  indices: Uint32Array;
}
"#;

#[wasm_bindgen]
extern "C" {
    /// The JS shape of [`TriangleArrays`] (see the TypeScript section).
    #[wasm_bindgen(typescript_type = "TriangleArrays")]
    pub type TriangleArraysJs;
}

/// Installs the panic hook (once), so a panic, which is a bug, at least logs its message.
fn init() {
    console_error_panic_hook::set_once();
}

/// Sets `key` on a plain JS object.
fn set(target: &Object, key: &str, value: &JsValue) {
    Reflect::set(target, &JsValue::from_str(key), value).expect("setting a key on a plain object");
}

/// Positions as a flat `Float32Array` (x, y, z per vertex).
fn positions_array(positions: &[Vec3]) -> Float32Array {
    let flat: Vec<f32> = positions.iter().flat_map(|p| p.to_array()).collect();
    Float32Array::from(flat.as_slice())
}

/// A triangle mesh as `{ positions, indices }`.
fn triangle_arrays(mesh: &TriMesh) -> Object {
    let out = Object::new();
    set(&out, "positions", &positions_array(&mesh.positions));
    let flat: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    set(&out, "indices", &Uint32Array::from(flat.as_slice()));
    out
}

/// A generated test shape (a rounded box), for pages and tests that need a mesh without a
/// file.
#[wasm_bindgen(js_name = sampleMesh)]
pub fn sample_mesh() -> TriangleArraysJs {
    init();
    triangle_arrays(&shapes::rounded_box(8, 0.25)).unchecked_into()
}
