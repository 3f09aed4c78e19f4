//! The `topgen` binary as a user runs it: the embedded sample, `--json`, exit codes and
//! one-line messages for bad input.

use std::process::Command;

fn topgen(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_topgen"))
        .args(args)
        .output()
        .expect("the topgen binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn temp_file(name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("topgen-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn json_report_on_the_embedded_sample() {
    let (code, stdout, _) = topgen(&["remesh", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).expect("one JSON object");
    assert_eq!(v["input"]["name"], "sample.obj");
    assert_eq!(v["input"]["triangles"], 612);
    assert_eq!(v["input"]["boundary_edges"], 0);
    let stages = v["stages"].as_array().unwrap();
    assert_eq!(stages[0]["name"], "import");
    assert_eq!(stages[0]["status"], "ran");
    assert!(stages.iter().all(|s| s["ms"].as_f64().unwrap() >= 0.0));
    // The built-in trained weights make the learned path the default.
    let default_path = if cfg!(feature = "model") {
        "learned"
    } else {
        "classical"
    };
    assert_eq!(v["path"], default_path);
    assert_eq!(v["quality"]["corrupted"], false);
    let (code, stdout, _) = topgen(&["remesh", "--json", "--classical"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).expect("one JSON object");
    assert_eq!(v["path"], "classical");
    assert_eq!(v["lines"]["polylines"], 18);
}

#[test]
fn remesh_writes_real_quads_and_eval_measures_them() {
    let dir = std::env::temp_dir().join(format!("topgen-eval-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("quads.obj");
    let (code, stdout, stderr) = topgen(&[
        "remesh",
        "-o",
        out.to_str().unwrap(),
        "--faces",
        "1500",
        "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(v["quality"]["corrupted"], false);
    let faces = v["output_faces"].as_u64().unwrap();
    assert!((1275..=1725).contains(&faces), "{faces} faces for 1500");
    let text = std::fs::read_to_string(&out).unwrap();
    let f: Vec<_> = text.lines().filter(|l| l.starts_with("f ")).collect();
    assert_eq!(f.len() as u64, faces);
    assert!(f.iter().all(|l| l.split(' ').count() == 5), "pure quads");

    let sample = temp_file("sample.obj", topgen::pipeline::SAMPLE_OBJ);
    let (code, stdout, stderr) = topgen(&[
        "eval",
        sample.to_str().unwrap(),
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let e: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(e["faces"].as_u64(), Some(faces));
    assert_eq!(e["irregular"], v["quality"]["irregular"]);
    assert_eq!(e["corrupted"], false);
}

#[test]
fn adaptive_density_is_a_remesh_flag() {
    let (code, stdout, stderr) = topgen(&["remesh", "--adaptive", "--faces", "800", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(v["quality"]["corrupted"], false);
    let faces = v["output_faces"].as_u64().unwrap();
    assert!((680..=920).contains(&faces), "{faces} faces for 800");
}

#[test]
fn writes_structure_lines_as_obj_polylines() {
    let path = std::env::temp_dir().join(format!("topgen-lines-{}.obj", std::process::id()));
    let (code, stdout, stderr) = topgen(&["remesh", "--json", "--lines", path.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    let polylines = v["lines"]["polylines"].as_u64().unwrap() as usize;
    assert!(polylines > 0);
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        text.lines().filter(|l| l.starts_with("l ")).count(),
        polylines
    );
}

#[test]
fn bad_input_exits_non_zero_with_one_line() {
    for (name, bytes) in [
        ("empty.obj", &b""[..]),
        ("bad.glb", &b"glTF\x02\x00\x00\x00\xff\xff"[..]),
        ("notgltf.gltf", &b"{\"meshes\": 3}"[..]),
        ("nan.obj", &b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n"[..]),
        ("lines.obj", &b"v 0 0 0\nv 1 0 0\nl 1 2\n"[..]),
    ] {
        let path = temp_file(name, bytes);
        let (code, stdout, stderr) = topgen(&["remesh", path.to_str().unwrap(), "--json"]);
        assert_eq!(code, 1, "{name}");
        assert!(stdout.is_empty(), "{name}: nothing on stdout");
        assert_eq!(stderr.lines().count(), 1, "{name}: {stderr}");
        assert!(stderr.starts_with("topgen: "), "{name}: {stderr}");
    }
    let (code, _, stderr) = topgen(&["remesh", "/nonexistent/x.obj"]);
    assert_eq!(code, 1);
    assert!(stderr.contains("cannot read /nonexistent/x.obj"));
}

#[test]
fn gltf_side_files_are_read_from_the_input_folder() {
    let bin: Vec<u8> = [[0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    temp_file("tri.bin", &bin);
    let gltf = serde_json::json!({
        "asset": {"version": "2.0"},
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "buffers": [{"byteLength": 36, "uri": "tri.bin"}]
    });
    let path = temp_file("tri.gltf", gltf.to_string().as_bytes());
    let (code, stdout, stderr) = topgen(&["remesh", path.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(v["input"]["triangles"], 1);
    assert_eq!(v["input"]["format"], "gltf");
}
