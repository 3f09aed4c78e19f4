//! Import tests across formats: glTF documents built here (index widths, strips and fans,
//! nested transforms, data URIs, side files), OBJ/STL, round trips through the exporters,
//! and every kind of bad input the foundation issue lists: each gives a clear error.

use std::collections::BTreeMap;

use base64::Engine;
use glam::Vec3;
use serde_json::{json, Value};
use topgen::io::{export, import, Format, ImportOptions};
use topgen::mesh::{shapes, CleanOptions, PolyMesh};
use topgen::Error;

/// A glTF document under construction: one binary buffer and its JSON.
#[derive(Default)]
struct Doc {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    nodes: Vec<Value>,
}

impl Doc {
    fn accessor(&mut self, bytes: &[u8], component: u32, count: usize, kind: &str) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        self.views
            .push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()}));
        self.bin.extend_from_slice(bytes);
        self.accessors.push(json!({
            "bufferView": self.views.len() - 1, "componentType": component, "count": count, "type": kind
        }));
        self.accessors.len() - 1
    }

    fn positions(&mut self, p: &[[f32; 3]]) -> usize {
        let bytes: Vec<u8> = p.iter().flatten().flat_map(|c| c.to_le_bytes()).collect();
        let a = self.accessor(&bytes, 5126, p.len(), "VEC3");
        self.accessors[a]["min"] = json!([-10, -10, -10]);
        self.accessors[a]["max"] = json!([10, 10, 10]);
        a
    }

    /// Indices as u8 (5121), u16 (5123) or u32 (5125).
    fn indices(&mut self, idx: &[u32], component: u32) -> usize {
        let bytes: Vec<u8> = match component {
            5121 => idx.iter().map(|&i| i as u8).collect(),
            5123 => idx.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect(),
            _ => idx.iter().flat_map(|&i| i.to_le_bytes()).collect(),
        };
        self.accessor(&bytes, component, idx.len(), "SCALAR")
    }

    fn mesh(&mut self, primitives: Vec<Value>) -> usize {
        self.meshes.push(json!({"primitives": primitives}));
        self.meshes.len() - 1
    }

    fn json(&self, buffer: Value) -> Value {
        json!({
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "accessors": self.accessors,
            "bufferViews": self.views,
            "buffers": [buffer]
        })
    }

    fn glb(&self) -> Vec<u8> {
        let mut j = serde_json::to_vec(&self.json(json!({"byteLength": self.bin.len()}))).unwrap();
        while j.len() % 4 != 0 {
            j.push(b' ');
        }
        let mut bin = self.bin.clone();
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        let total = 12 + 8 + j.len() + 8 + bin.len();
        let mut out = b"glTF".to_vec();
        out.extend(2u32.to_le_bytes());
        out.extend((total as u32).to_le_bytes());
        out.extend((j.len() as u32).to_le_bytes());
        out.extend(b"JSON");
        out.extend(j);
        out.extend((bin.len() as u32).to_le_bytes());
        out.extend(b"BIN\0");
        out.extend(bin);
        out
    }

    fn gltf_data_uri(&self) -> Vec<u8> {
        let b64 = base64::engine::general_purpose::STANDARD.encode(&self.bin);
        let uri = format!("data:application/octet-stream;base64,{b64}");
        serde_json::to_vec(&self.json(json!({"byteLength": self.bin.len(), "uri": uri}))).unwrap()
    }

    fn gltf_external(&self, uri: &str) -> Vec<u8> {
        serde_json::to_vec(&self.json(json!({"byteLength": self.bin.len(), "uri": uri}))).unwrap()
    }
}

const QUAD: [[f32; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
];

/// Two nested nodes (translate then scale), one mesh with a triangle-list primitive of the
/// given index width, a strip, a fan and a points primitive.
fn scene_doc(component: u32) -> Doc {
    let mut d = Doc::default();
    let p = d.positions(&QUAD);
    let list = d.indices(&[0, 1, 2, 0, 2, 3], component);
    let strip = d.indices(&[0, 1, 3, 2], component);
    let fan = d.indices(&[0, 1, 2, 3], component);
    d.mesh(vec![
        json!({"attributes": {"POSITION": p}, "indices": list}),
        json!({"attributes": {"POSITION": p}, "indices": strip, "mode": 5}),
        json!({"attributes": {"POSITION": p}, "indices": fan, "mode": 6}),
        json!({"attributes": {"POSITION": p}, "mode": 0}),
    ]);
    d.nodes
        .push(json!({"translation": [10.0, 0.0, 0.0], "children": [1]}));
    d.nodes.push(json!({"scale": [2.0, 2.0, 2.0], "mesh": 0}));
    d
}

fn opts() -> ImportOptions {
    ImportOptions::default()
}

fn none() -> BTreeMap<String, Vec<u8>> {
    BTreeMap::new()
}

#[test]
fn glb_with_every_index_width_strip_fan_and_nested_transforms() {
    for component in [5121, 5123, 5125] {
        let glb = scene_doc(component).glb();
        let imp = import(&glb, "scene.glb", &none(), &opts()).unwrap();
        assert_eq!(imp.format, Format::Glb);
        assert_eq!(imp.source_triangles, 6, "index width {component}");
        // The three primitives share positions: welding makes them one quad of 4 vertices;
        // duplicate triangles stay (they are not degenerate).
        assert_eq!(imp.mesh.vertex_count(), 4);
        let mut xs: Vec<f32> = imp.mesh.positions.iter().map(|p| p.x).collect();
        xs.sort_by(f32::total_cmp);
        assert_eq!(xs, vec![10.0, 10.0, 12.0, 12.0], "translate(scale(p))");
        assert!(imp.mesh.positions.iter().all(|p| p.y == 0.0 || p.y == 2.0));
        assert!(imp.warnings.iter().any(|w| w.code == "skipped_primitives"));
        for t in &imp.mesh.triangles {
            let n = (imp.mesh.positions[t[1] as usize] - imp.mesh.positions[t[0] as usize])
                .cross(imp.mesh.positions[t[2] as usize] - imp.mesh.positions[t[0] as usize]);
            assert!(n.z > 0.0, "strip and fan keep the winding");
        }
    }
}

#[test]
fn gltf_with_data_uri_and_with_side_file() {
    let d = scene_doc(5123);
    let a = import(&d.gltf_data_uri(), "scene.gltf", &none(), &opts()).unwrap();
    assert_eq!(a.format, Format::Gltf);
    let mut side = BTreeMap::new();
    side.insert("my buffer.bin".to_string(), d.bin.clone());
    let b = import(
        &d.gltf_external("my%20buffer.bin"),
        "scene.gltf",
        &side,
        &opts(),
    )
    .unwrap();
    assert_eq!(a.mesh, b.mesh);
    let e = import(
        &d.gltf_external("missing.bin"),
        "scene.gltf",
        &none(),
        &opts(),
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("'missing.bin', which was not supplied"),
        "{e}"
    );
}

#[test]
fn mirrored_node_keeps_outward_winding() {
    let mut d = Doc::default();
    let p = d.positions(&QUAD[..3]);
    d.mesh(vec![json!({"attributes": {"POSITION": p}})]);
    d.nodes.push(json!({"scale": [-1.0, 1.0, 1.0], "mesh": 0}));
    let m = import(&d.glb(), "m.glb", &none(), &opts()).unwrap().mesh;
    let [a, b, c] = m.corners(0);
    assert!(
        (b - a).cross(c - a).z > 0.0,
        "winding flipped back under a mirror"
    );
}

fn import_err(bytes: &[u8], name: &str) -> String {
    import(bytes, name, &none(), &opts())
        .unwrap_err()
        .to_string()
}

/// The import error of a `.gltf` document `json` with side files `side`.
fn gltf_err(json: &serde_json::Value, side: &BTreeMap<String, Vec<u8>>) -> String {
    import(&serde_json::to_vec(json).unwrap(), "s.gltf", side, &opts())
        .unwrap_err()
        .to_string()
}

#[test]
fn bad_gltf_inputs_give_clear_errors() {
    let glb = scene_doc(5125).glb();
    assert!(import_err(&glb[..glb.len() / 2], "t.glb").starts_with("cannot import: t.glb: glTF"));
    assert!(import_err(&glb[..10], "t.glb").contains("glTF"));
    assert!(import_err(b"{\"hello\": 1}", "x.gltf").contains("glTF"));
    assert!(import_err(b"{not json", "x.gltf").contains("glTF"));

    // GLB headers found by fuzzing: a wrong version, a length shorter than the header.
    assert!(import_err(b"glTF\xff\xff\xff\x5d\0\0\0\0\n\n*", "f.glb").contains("version"));
    let mut tiny = b"glTF".to_vec();
    tiny.extend(2u32.to_le_bytes());
    tiny.extend(3u32.to_le_bytes());
    assert!(import_err(&tiny, "f.glb").contains("truncated GLB"));
    let mut long = glb.clone();
    long[8..12].copy_from_slice(&(glb.len() as u32 + 100).to_le_bytes());
    assert!(import_err(&long, "f.glb").contains("the header says"));

    let mut short = scene_doc(5125);
    let full = short.bin.len();
    short.bin.truncate(full - 8);
    let mut json = short.json(json!({"byteLength": full, "uri": "b.bin"}));
    let mut side = BTreeMap::new();
    side.insert("b.bin".to_string(), short.bin.clone());
    let e = gltf_err(&json, &side);
    assert!(e.contains("shorter than declared"), "{e}");

    json["accessors"][0]["count"] = json!(1000);
    json["buffers"][0]["byteLength"] = json!(short.bin.len());
    let e = gltf_err(&json, &side);
    assert!(e.contains("reaches past the end"), "{e}");

    let mut d = Doc::default();
    let p = d.positions(&QUAD);
    let i = d.indices(&[0, 1, 9], 5125);
    d.mesh(vec![json!({"attributes": {"POSITION": p}, "indices": i})]);
    d.nodes.push(json!({"mesh": 0}));
    assert!(import_err(&d.glb(), "i.glb").contains("index 9 is out of range (4 vertices)"));

    let mut d = Doc::default();
    let p = d.positions(&[[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    d.mesh(vec![json!({"attributes": {"POSITION": p}})]);
    d.nodes.push(json!({"mesh": 0}));
    assert!(import_err(&d.glb(), "n.glb").contains("non-finite"));

    let mut d = Doc::default();
    let p = d.positions(&QUAD);
    let l = d.indices(&[0, 1, 1, 2], 5125);
    d.mesh(vec![
        json!({"attributes": {"POSITION": p}, "indices": l, "mode": 1}),
    ]);
    d.nodes.push(json!({"mesh": 0}));
    assert!(import_err(&d.glb(), "l.glb").contains("no triangles"));

    let mut d = Doc::default();
    let p = d.positions(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]);
    d.mesh(vec![json!({"attributes": {"POSITION": p}})]);
    d.nodes.push(json!({"mesh": 0}));
    assert!(import_err(&d.glb(), "d.glb").contains("every triangle of the input is degenerate"));
}

#[test]
fn huge_offsets_quantization_and_draco() {
    let mut d = scene_doc(5125);
    d.accessors[0]["byteOffset"] = json!(u64::MAX - 3);
    assert!(import_err(&d.glb(), "o.glb").contains("reaches past the end"));

    let mut d = Doc::default();
    let bytes: Vec<u8> = [[0i16, 0, 0], [32767, 0, 0], [0, 32767, 0]]
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let p = d.accessor(&bytes, 5122, 3, "VEC3");
    d.accessors[p]["normalized"] = json!(true);
    d.accessors[p]["min"] = json!([0, 0, 0]);
    d.accessors[p]["max"] = json!([32767, 32767, 0]);
    d.mesh(vec![json!({"attributes": {"POSITION": p}})]);
    d.nodes.push(json!({"mesh": 0}));
    let mut doc = d.json(json!({"byteLength": d.bin.len(), "uri": "q.bin"}));
    doc["extensionsUsed"] = json!(["KHR_mesh_quantization"]);
    doc["extensionsRequired"] = json!(["KHR_mesh_quantization"]);
    let side = BTreeMap::from([("q.bin".to_string(), d.bin.clone())]);
    let m = import(&serde_json::to_vec(&doc).unwrap(), "q.gltf", &side, &opts())
        .unwrap()
        .mesh;
    assert_eq!(m.positions[1], Vec3::X);

    doc["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    let e = import(&serde_json::to_vec(&doc).unwrap(), "q.gltf", &side, &opts()).unwrap_err();
    assert!(e.to_string().contains("Draco-compressed meshes"), "{e}");
}

#[test]
fn node_cycles_do_not_hang() {
    let mut d = scene_doc(5125);
    d.nodes[1]["children"] = json!([0]);
    let r = import(&d.glb(), "c.glb", &none(), &opts());
    // The gltf crate may reject the cycle itself; either way it terminates without a panic.
    if let Ok(imp) = r {
        assert_eq!(imp.source_triangles, 6);
    }
}

#[test]
fn triangle_limit_is_enforced() {
    let small = ImportOptions {
        clean: CleanOptions {
            max_triangles: 5,
            ..CleanOptions::default()
        },
    };
    let e = import(&scene_doc(5125).glb(), "s.glb", &none(), &small).unwrap_err();
    assert!(matches!(e, Error::TooLarge { limit: 5, .. }), "{e}");
    let e = import(
        &export::obj(&shapes::cube_quads(2).unwrap()),
        "c.obj",
        &none(),
        &small,
    )
    .unwrap_err();
    assert!(e.to_string().contains("the limit is 5"));
}

#[test]
fn degenerate_triangles_are_dropped_and_counted() {
    let text = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\nf 1 1 2\n";
    let imp = import(text, "d.obj", &none(), &opts()).unwrap();
    assert_eq!(imp.mesh.triangle_count(), 1);
    assert!(imp
        .warnings
        .iter()
        .any(|w| w.message == "2 degenerate triangles dropped"));
}

#[test]
fn obj_and_glb_round_trips_keep_counts_and_positions() {
    let quads = shapes::cube_quads(3).unwrap();
    assert_eq!(quads.quad_count(), 54);
    let obj = export::obj(&quads);
    let text = String::from_utf8(obj.clone()).unwrap();
    assert_eq!(text.lines().filter(|l| l.starts_with("f ")).count(), 54);
    assert!(text
        .lines()
        .filter(|l| l.starts_with("f "))
        .all(|l| l.split(' ').count() == 5));
    let back = import(&obj, "q.obj", &none(), &opts()).unwrap();
    assert_eq!(back.mesh.vertex_count(), quads.vertex_count());
    assert_eq!(back.mesh.triangle_count(), 108);
    assert_eq!(back.mesh.positions, quads.positions);

    let lines = vec![vec![Vec3::ZERO, Vec3::X, Vec3::ONE]];
    let glb = export::glb(&quads, &lines).unwrap();
    let back = import(&glb, "q.glb", &none(), &opts()).unwrap();
    assert_eq!(back.mesh.vertex_count(), quads.vertex_count());
    assert_eq!(back.mesh.triangle_count(), 108);
    assert_eq!(back.mesh.positions, quads.positions);
    assert!(back
        .warnings
        .iter()
        .any(|w| w.code == "skipped_primitives" && w.message.starts_with("2 ")));

    let polys = topgen::io::import_polygons(&obj, "q.obj", &opts()).unwrap();
    assert_eq!(polys, quads);
    assert!(topgen::io::import_polygons(&glb, "q.glb", &opts()).is_err());

    let l = String::from_utf8(export::polylines_obj(&lines)).unwrap();
    assert!(l.contains("\nl 1 2 3\n"));
    assert!(export::glb(&PolyMesh::default(), &[]).is_err());
}
