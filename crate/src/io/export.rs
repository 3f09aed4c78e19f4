//! Writers: OBJ with real quads (and n-gons), GLB with the quad mesh as triangles plus its
//! edges as a LINES primitive, and structure lines as polylines (OBJ `l` or GLB lines).
//! Coordinates are written in Rust's shortest round-trip form, so re-import is exact.

use std::fmt::Write as _;

use glam::Vec3;
use serde_json::json;

use crate::error::{Error, Result};
use crate::mesh::PolyMesh;

/// A polyline as the positions of its vertices, in order (closed loops repeat the first).
pub type Polyline = Vec<Vec3>;

/// OBJ text of `mesh`, one `f` per polygon (quads stay quads).
pub fn obj(mesh: &PolyMesh) -> Vec<u8> {
    let mut s = String::with_capacity(mesh.vertex_count() * 32 + mesh.face_count() * 24);
    s.push_str("# topgen-rs quad mesh\n");
    for p in &mesh.positions {
        let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
    }
    for f in mesh.faces() {
        s.push('f');
        for v in f {
            let _ = write!(s, " {}", v + 1);
        }
        s.push('\n');
    }
    s.into_bytes()
}

/// OBJ text of polylines as `l` elements (structure lines, field crosses).
pub fn polylines_obj(lines: &[Polyline]) -> Vec<u8> {
    let mut s = String::from("# topgen-rs polylines\n");
    for p in lines.iter().flatten() {
        let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
    }
    let mut next = 1usize;
    for line in lines {
        if line.len() >= 2 {
            s.push('l');
            for i in 0..line.len() {
                let _ = write!(s, " {}", next + i);
            }
            s.push('\n');
        }
        next += line.len();
    }
    s.into_bytes()
}

/// Accumulates the binary chunk and the accessor/bufferView JSON of a GLB file.
#[derive(Default)]
struct GlbBuilder {
    bin: Vec<u8>,
    views: Vec<serde_json::Value>,
    accessors: Vec<serde_json::Value>,
}

impl GlbBuilder {
    fn view(&mut self, bytes: &[u8], target: u32) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        self.views.push(json!({
            "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len(), "target": target
        }));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    fn positions(&mut self, p: &[Vec3]) -> usize {
        let bytes: Vec<u8> = p
            .iter()
            .flat_map(|v| v.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        let view = self.view(&bytes, 34962);
        let lo = p.iter().fold(Vec3::splat(f32::MAX), |a, b| a.min(*b));
        let hi = p.iter().fold(Vec3::splat(f32::MIN), |a, b| a.max(*b));
        self.accessors.push(json!({
            "bufferView": view, "componentType": 5126, "count": p.len(), "type": "VEC3",
            "min": lo.to_array(), "max": hi.to_array()
        }));
        self.accessors.len() - 1
    }

    fn indices(&mut self, idx: &[u32]) -> usize {
        let bytes: Vec<u8> = idx.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&bytes, 34963);
        self.accessors.push(json!({
            "bufferView": view, "componentType": 5125, "count": idx.len(), "type": "SCALAR"
        }));
        self.accessors.len() - 1
    }
}

/// A GLB file: node `quads` holds the mesh as triangles (mode TRIANGLES) and its polygon
/// edges (mode LINES); node `structure_lines`, present when `lines` is not empty, holds the
/// polylines as LINES.
pub fn glb(mesh: &PolyMesh, lines: &[Polyline]) -> Result<Vec<u8>> {
    if mesh.face_count() == 0 {
        return Err(Error::Export("the mesh has no faces".into()));
    }
    let mut b = GlbBuilder::default();
    let pos = b.positions(&mesh.positions);
    let tris: Vec<u32> = mesh.triangulate().into_iter().flatten().collect();
    let tri_acc = b.indices(&tris);
    let edges: Vec<u32> = mesh.edges().into_iter().flatten().collect();
    let edge_acc = b.indices(&edges);
    let mut meshes = vec![json!({
        "name": "quads",
        "primitives": [
            {"attributes": {"POSITION": pos}, "indices": tri_acc, "mode": 4},
            {"attributes": {"POSITION": pos}, "indices": edge_acc, "mode": 1}
        ]
    })];
    let line_points: Vec<Vec3> = lines.iter().flatten().copied().collect();
    if !line_points.is_empty() {
        let lp = b.positions(&line_points);
        let mut segs = Vec::new();
        let mut base = 0u32;
        for l in lines {
            for i in 1..l.len() as u32 {
                segs.extend([base + i - 1, base + i]);
            }
            base += l.len() as u32;
        }
        let la = b.indices(&segs);
        meshes.push(json!({
            "name": "structure_lines",
            "primitives": [{"attributes": {"POSITION": lp}, "indices": la, "mode": 1}]
        }));
    }
    while b.bin.len() % 4 != 0 {
        b.bin.push(0);
    }
    let nodes: Vec<_> = meshes
        .iter()
        .enumerate()
        .map(|(i, m)| json!({"mesh": i, "name": m["name"]}))
        .collect();
    let doc = json!({
        "asset": {"version": "2.0", "generator": "topgen-rs"},
        "scene": 0,
        "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [{"byteLength": b.bin.len()}]
    });
    let mut json_bytes = serde_json::to_vec(&doc).map_err(|e| Error::Export(e.to_string()))?;
    while json_bytes.len() % 4 != 0 {
        json_bytes.push(b' ');
    }
    let total = 12 + 8 + json_bytes.len() + 8 + b.bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend(json_bytes);
    out.extend((b.bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend(b.bin);
    Ok(out)
}
