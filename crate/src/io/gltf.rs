//! glTF 2.0 reader (`.glb`, and `.gltf` with data-URI or side-file buffers) on top of the
//! `gltf` crate's document model. Accessor data is read here with checked bounds, so a
//! malformed file is an error, never a panic.
//!
//! What is read: every primitive of mode TRIANGLES, TRIANGLE_STRIP or TRIANGLE_FAN, indexed
//! (u8/u16/u32) or not, with float or (normalized) integer positions; each placed by its
//! node's world transform (negative-determinant transforms flip the winding back). All
//! scenes are merged; a node reachable from several scenes is taken once. A document without
//! nodes contributes its meshes untransformed. Points and lines are skipped with a warning.

use std::collections::BTreeMap;

use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::buffer::Source;
use ::gltf::mesh::{Mode, Semantic};
use ::gltf::{Accessor, Gltf, Primitive};
use base64::Engine;
use glam::{Mat4, Vec3};

use super::RawMesh;
use crate::error::{Error, Result};
use crate::mesh::Warning;

fn err(m: impl Into<String>) -> Error {
    Error::Import(format!("glTF: {}", m.into()))
}

/// Parses a glTF document (binary or JSON) into raw triangles; `limit` is the triangle limit.
pub(super) fn read(
    bytes: &[u8],
    side_files: &BTreeMap<String, Vec<u8>>,
    limit: usize,
) -> Result<RawMesh> {
    let gltf = parse_document(bytes)?;
    let buffers = load_buffers(&gltf, side_files)?;
    let mut raw = RawMesh::default();
    let mut skipped = Vec::new();
    for (mesh_index, matrix) in mesh_instances(&gltf) {
        let Some(mesh) = gltf.meshes().nth(mesh_index) else {
            continue;
        };
        for prim in mesh.primitives() {
            let label = format!("mesh {mesh_index} primitive {}", prim.index());
            match prim.mode() {
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan => {
                    read_primitive(&prim, &buffers, matrix, limit, &mut raw).map_err(
                        |e| match e {
                            Error::Import(m) => {
                                Error::Import(m.replacen("glTF: ", &format!("glTF {label}: "), 1))
                            }
                            other => other,
                        },
                    )?;
                }
                mode => skipped.push(format!("{label} ({mode:?})")),
            }
        }
    }
    if !skipped.is_empty() {
        raw.warnings.push(Warning::new(
            "skipped_primitives",
            format!(
                "{} primitive(s) without triangles skipped: {}",
                skipped.len(),
                skipped.join(", ")
            ),
        ));
    }
    let scenes = gltf.scenes().count();
    if scenes > 1 {
        raw.warnings.push(Warning::new(
            "merged_scenes",
            format!(
                "{scenes} scenes merged into one mesh (TopGen remeshes everything the file holds)"
            ),
        ));
    }
    if raw.triangles.is_empty() {
        return Err(err("the file contains no triangles"));
    }
    Ok(raw)
}

/// Extensions whose data this reader handles although the `gltf` crate's validation does
/// not know them: quantized (integer, normalized) positions.
const HANDLED_EXTENSIONS: [&str; 1] = ["KHR_mesh_quantization"];

/// Parses and validates the glTF JSON (from a GLB's JSON chunk or a `.gltf`), accepting the
/// required extensions this reader handles and naming the ones it cannot (Draco).
fn parse_document(bytes: &[u8]) -> Result<Gltf> {
    let (json, blob) = if bytes.starts_with(b"glTF") {
        split_glb(bytes)?
    } else {
        (bytes, None)
    };
    let mut root: ::gltf::json::Root =
        ::gltf::json::deserialize::from_slice(json).map_err(|e| err(e.to_string()))?;
    if root
        .extensions_required
        .iter()
        .any(|e| e == "KHR_draco_mesh_compression")
    {
        return Err(err(
            "Draco-compressed meshes (KHR_draco_mesh_compression) are not supported; decompress the file first",
        ));
    }
    root.extensions_required
        .retain(|e| !HANDLED_EXTENSIONS.contains(&e.as_str()));
    let document = ::gltf::Document::from_json(root).map_err(|e| err(e.to_string()))?;
    Ok(Gltf {
        document,
        blob: blob.map(<[u8]>::to_vec),
    })
}

/// Splits a GLB container into its JSON chunk and optional BIN chunk, with every length
/// checked (the `gltf` crate's own GLB reader can overflow on truncated headers).
fn split_glb(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>)> {
    let word = |at: usize| -> Option<u32> {
        Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?))
    };
    let truncated = || err("truncated GLB file");
    let version = word(4).ok_or_else(truncated)?;
    if version != 2 {
        return Err(err(format!(
            "GLB version {version} is not supported (only glTF 2.0)"
        )));
    }
    let length = word(8).ok_or_else(truncated)? as usize;
    if length > bytes.len() {
        return Err(err(format!(
            "truncated GLB file: the header says {length} bytes, the file has {}",
            bytes.len()
        )));
    }
    let bytes = &bytes[..length];
    let chunk = |at: usize| -> Result<(&[u8; 4], &[u8], usize)> {
        let len = u32::from_le_bytes(
            bytes
                .get(at..at + 4)
                .ok_or_else(truncated)?
                .try_into()
                .map_err(|_| truncated())?,
        ) as usize;
        let kind: &[u8; 4] = bytes
            .get(at + 4..at + 8)
            .ok_or_else(truncated)?
            .try_into()
            .map_err(|_| truncated())?;
        let end = (at + 8)
            .checked_add(len)
            .filter(|&e| e <= bytes.len())
            .ok_or_else(truncated)?;
        Ok((kind, &bytes[at + 8..end], end))
    };
    let (kind, json, end) = chunk(12)?;
    if kind != b"JSON" {
        return Err(err("the first GLB chunk is not JSON"));
    }
    let next = end.next_multiple_of(4);
    if next + 8 > bytes.len() {
        return Ok((json, None));
    }
    let (kind, bin, _) = chunk(next)?;
    Ok((json, (kind == b"BIN\0").then_some(bin)))
}

/// The bytes of every buffer: the GLB binary chunk, a decoded data URI, or a side file.
fn load_buffers(gltf: &Gltf, side_files: &BTreeMap<String, Vec<u8>>) -> Result<Vec<Vec<u8>>> {
    let mut out = Vec::new();
    for buffer in gltf.buffers() {
        let i = buffer.index();
        let data = match buffer.source() {
            Source::Bin => gltf
                .blob
                .clone()
                .ok_or_else(|| err(format!("buffer {i} refers to the GLB binary chunk, which is missing")))?,
            Source::Uri(uri) if uri.starts_with("data:") => {
                let (head, payload) = uri
                    .split_once(',')
                    .ok_or_else(|| err(format!("buffer {i} has a malformed data URI")))?;
                if !head.ends_with(";base64") {
                    return Err(err(format!("buffer {i}: only base64 data URIs are supported")));
                }
                base64::engine::general_purpose::STANDARD
                    .decode(payload)
                    .map_err(|e| err(format!("buffer {i}: bad base64 data ({e})")))?
            }
            Source::Uri(uri) => side_file(uri, side_files)
                .ok_or_else(|| {
                    err(format!(
                        "buffer {i} refers to '{uri}', which was not supplied (give it together with the .gltf)"
                    ))
                })?
                .clone(),
        };
        if data.len() < buffer.length() {
            return Err(err(format!(
                "buffer {i} is shorter than declared ({} of {} bytes)",
                data.len(),
                buffer.length()
            )));
        }
        out.push(data);
    }
    Ok(out)
}

/// Finds a side file by its URI as written, percent-decoded, or by its base name.
fn side_file<'a>(uri: &str, files: &'a BTreeMap<String, Vec<u8>>) -> Option<&'a Vec<u8>> {
    let decoded = percent_decode(uri);
    let base = |s: &str| s.rsplit(['/', '\\']).next().unwrap_or(s).to_string();
    files.get(uri).or_else(|| files.get(&decoded)).or_else(|| {
        files
            .iter()
            .find(|(k, _)| base(k) == base(&decoded))
            .map(|(_, v)| v)
    })
}

/// Decodes `%XX` escapes of a URI (invalid escapes stay as written).
pub(super) fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = b
            .get(i + 1..i + 3)
            .and_then(|h| std::str::from_utf8(h).ok());
        match (b[i], hex.and_then(|h| u8::from_str_radix(h, 16).ok())) {
            (b'%', Some(v)) => {
                out.push(v);
                i += 3;
            }
            (c, _) => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Every (mesh, world matrix) placed by the scenes' node trees; each node once.
fn mesh_instances(gltf: &Gltf) -> Vec<(usize, Mat4)> {
    let node_count = gltf.nodes().count();
    if node_count == 0 {
        return gltf.meshes().map(|m| (m.index(), Mat4::IDENTITY)).collect();
    }
    let nodes: Vec<_> = gltf.nodes().collect();
    let mut visited = vec![false; node_count];
    let mut out = Vec::new();
    let mut stack: Vec<(usize, Mat4)> = Vec::new();
    let roots: Vec<usize> = if gltf.scenes().count() > 0 {
        gltf.scenes()
            .flat_map(|s| s.nodes().map(|n| n.index()).collect::<Vec<_>>())
            .collect()
    } else {
        let mut is_child = vec![false; node_count];
        for n in &nodes {
            for c in n.children() {
                is_child[c.index()] = true;
            }
        }
        (0..node_count).filter(|&i| !is_child[i]).collect()
    };
    for r in roots.into_iter().rev() {
        stack.push((r, Mat4::IDENTITY));
    }
    while let Some((i, parent)) = stack.pop() {
        if std::mem::replace(&mut visited[i], true) {
            continue;
        }
        let node = &nodes[i];
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            out.push((mesh.index(), world));
        }
        let children: Vec<usize> = node.children().map(|c| c.index()).collect();
        for c in children.into_iter().rev() {
            stack.push((c, world));
        }
    }
    out
}

/// A bounds-checked view of one accessor's elements in its buffer.
struct ElementView<'a> {
    data: &'a [u8],
    stride: usize,
    count: usize,
    component: DataType,
    components: usize,
    normalized: bool,
}

impl<'a> ElementView<'a> {
    fn new(acc: &Accessor, buffers: &'a [Vec<u8>], what: &str) -> Result<ElementView<'a>> {
        if acc.sparse().is_some() {
            return Err(err(format!("{what}: sparse accessors are not supported")));
        }
        let view = acc.view().ok_or_else(|| {
            err(format!(
                "{what}: accessor {} has no buffer view",
                acc.index()
            ))
        })?;
        let buffer = &buffers[view.buffer().index()];
        let components = acc.dimensions().multiplicity();
        let elem = acc.data_type().size() * components;
        let stride = view.stride().unwrap_or(elem);
        let count = acc.count();
        let view_end = view.offset().checked_add(view.length());
        let needed = match count.checked_sub(1) {
            Some(last) => last
                .checked_mul(stride)
                .and_then(|x| x.checked_add(acc.offset()))
                .and_then(|x| x.checked_add(elem)),
            None => Some(0),
        };
        match (view_end, needed) {
            (Some(end), Some(need))
                if end <= buffer.len() && need <= view.length() && stride >= elem =>
            {
                Ok(ElementView {
                    data: &buffer[view.offset() + acc.offset().min(view.length())..end],
                    stride,
                    count,
                    component: acc.data_type(),
                    components,
                    normalized: acc.normalized(),
                })
            }
            _ => Err(err(format!(
                "{what}: accessor {} reaches past the end of its buffer view or buffer",
                acc.index()
            ))),
        }
    }

    /// Component `c` of element `i` as f32 (normalized integers mapped to [-1, 1] / [0, 1]).
    fn float(&self, i: usize, c: usize) -> f32 {
        let at = i * self.stride + c * self.component.size();
        let b = &self.data[at..at + self.component.size()];
        let n = self.normalized;
        match self.component {
            DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            DataType::U8 if n => b[0] as f32 / 255.0,
            DataType::U8 => b[0] as f32,
            DataType::I8 if n => (b[0] as i8 as f32 / 127.0).max(-1.0),
            DataType::I8 => b[0] as i8 as f32,
            DataType::U16 if n => u16::from_le_bytes([b[0], b[1]]) as f32 / 65535.0,
            DataType::U16 => u16::from_le_bytes([b[0], b[1]]) as f32,
            DataType::I16 if n => (i16::from_le_bytes([b[0], b[1]]) as f32 / 32767.0).max(-1.0),
            DataType::I16 => i16::from_le_bytes([b[0], b[1]]) as f32,
            DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
        }
    }

    /// Element `i` of a scalar unsigned-integer accessor.
    fn index(&self, i: usize) -> u32 {
        let at = i * self.stride;
        let b = &self.data[at..at + self.component.size()];
        match self.component {
            DataType::U8 => b[0] as u32,
            DataType::U16 => u16::from_le_bytes([b[0], b[1]]) as u32,
            _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        }
    }
}

/// Appends one triangle primitive, transformed by `matrix`, to `raw`.
fn read_primitive(
    prim: &Primitive,
    buffers: &[Vec<u8>],
    matrix: Mat4,
    limit: usize,
    raw: &mut RawMesh,
) -> Result<()> {
    let pos_acc = prim
        .get(&Semantic::Positions)
        .ok_or_else(|| err("the primitive has no POSITION attribute"))?;
    if pos_acc.dimensions() != Dimensions::Vec3 {
        return Err(err("POSITION must be a VEC3 accessor"));
    }
    let pos = ElementView::new(&pos_acc, buffers, "POSITION")?;
    let base = raw.positions.len() as u32;
    for i in 0..pos.count {
        let p = Vec3::new(pos.float(i, 0), pos.float(i, 1), pos.float(i, 2));
        raw.positions.push(matrix.transform_point3(p));
    }
    let indices: Vec<u32> = match prim.indices() {
        Some(acc) => {
            let scalar_uint = acc.dimensions() == Dimensions::Scalar
                && matches!(
                    acc.data_type(),
                    DataType::U8 | DataType::U16 | DataType::U32
                );
            if !scalar_uint {
                return Err(err("indices must be a SCALAR accessor of u8, u16 or u32"));
            }
            let view = ElementView::new(&acc, buffers, "indices")?;
            debug_assert_eq!(view.components, 1);
            (0..view.count).map(|i| view.index(i)).collect()
        }
        None => (0..pos.count as u32).collect(),
    };
    if prim.mode() == Mode::Triangles && indices.len() % 3 != 0 {
        raw.warnings.push(Warning::new(
            "incomplete_triangle",
            format!(
                "a TRIANGLES primitive has {} indices, not a multiple of 3: the last {} ignored",
                indices.len(),
                indices.len() % 3
            ),
        ));
    }
    if let Some(&bad) = indices.iter().find(|&&i| i as usize >= pos.count) {
        return Err(err(format!(
            "index {bad} is out of range ({} vertices)",
            pos.count
        )));
    }
    let flip = matrix.determinant() < 0.0;
    let n = indices.len();
    let corner = |i: usize| base + indices[i];
    let tris: Box<dyn Iterator<Item = [u32; 3]>> = match prim.mode() {
        Mode::TriangleStrip => Box::new((0..n.saturating_sub(2)).map(move |i| {
            if i % 2 == 0 {
                [corner(i), corner(i + 1), corner(i + 2)]
            } else {
                [corner(i + 1), corner(i), corner(i + 2)]
            }
        })),
        Mode::TriangleFan => {
            Box::new((1..n.saturating_sub(1)).map(move |i| [corner(0), corner(i), corner(i + 1)]))
        }
        _ => {
            Box::new((0..n / 3).map(move |i| [corner(3 * i), corner(3 * i + 1), corner(3 * i + 2)]))
        }
    };
    raw.push_triangles(
        tris.map(|[a, b, c]| if flip { [a, c, b] } else { [a, b, c] }),
        limit,
    )
}
