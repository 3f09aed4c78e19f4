//! Reading meshes from bytes and writing results (DESIGN.md, `io::import` / `io::export`).
//! The browser has no file system, so everything works on byte slices; a `.gltf` with
//! external buffers gets them from a name -> bytes map. Every importer ends in
//! [`crate::mesh::clean`], so all formats weld, check and report alike.

pub mod export;
mod gltf;
mod obj;
mod stl;

use std::collections::BTreeMap;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::mesh::{clean, CleanOptions, PolyMesh, TriMesh, Warning};

/// The formats the importer reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// Binary glTF 2.0.
    Glb,
    /// JSON glTF 2.0 (data-URI or side-file buffers).
    Gltf,
    /// Wavefront OBJ.
    Obj,
    /// STL, binary or ASCII.
    Stl,
}

/// Options of [`import`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImportOptions {
    /// Welding tolerance and triangle limit.
    pub clean: CleanOptions,
}

/// An imported, welded triangle mesh and what the import had to change or skip.
#[derive(Debug, Clone, PartialEq)]
pub struct Imported {
    /// The mesh, welded, without degenerate triangles.
    pub mesh: TriMesh,
    /// The format it was read as.
    pub format: Format,
    /// Triangles read from the file before cleaning.
    pub source_triangles: usize,
    /// Skipped primitives, welded vertices, dropped triangles, ...
    pub warnings: Vec<Warning>,
}

/// Raw geometry as an importer read it, before cleaning.
#[derive(Debug, Default)]
struct RawMesh {
    positions: Vec<glam::Vec3>,
    triangles: Vec<[u32; 3]>,
    warnings: Vec<Warning>,
}

impl RawMesh {
    /// Adds triangles, failing as soon as the running total passes the limit (so a huge
    /// file is refused before its triangles are all in memory).
    fn push_triangles(
        &mut self,
        tris: impl IntoIterator<Item = [u32; 3]>,
        limit: usize,
    ) -> Result<()> {
        for t in tris {
            if self.triangles.len() >= limit {
                return Err(Error::TooLarge {
                    triangles: self.triangles.len() + 1,
                    limit,
                });
            }
            self.triangles.push(t);
        }
        Ok(())
    }
}

/// Guesses the format from the first bytes, then the file name's extension.
pub fn detect_format(bytes: &[u8], name: &str) -> Option<Format> {
    let ext = name.rsplit('.').next().unwrap_or("").to_ascii_lowercase();
    if bytes.starts_with(b"glTF") {
        return Some(Format::Glb);
    }
    match ext.as_str() {
        "glb" => return Some(Format::Glb),
        "gltf" => return Some(Format::Gltf),
        "obj" => return Some(Format::Obj),
        "stl" => return Some(Format::Stl),
        _ => {}
    }
    let head = bytes
        .iter()
        .skip_while(|b| b.is_ascii_whitespace())
        .copied()
        .next();
    if head == Some(b'{') {
        Some(Format::Gltf)
    } else if stl::looks_like_stl(bytes) {
        Some(Format::Stl)
    } else if std::str::from_utf8(&bytes[..bytes.len().min(4096)]).is_ok() {
        Some(Format::Obj)
    } else {
        None
    }
}

/// An external file a `.gltf` refers to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReferencedFile {
    /// The URI as written in the glTF (the side-file key).
    pub uri: String,
    /// The URI percent-decoded: a relative path inside the `.gltf`'s folder.
    pub path: String,
}

/// The external buffers a `.gltf` refers to, so a caller with a file system can supply them
/// as side files. Data URIs, absolute paths, URLs and paths with `..` are left out (a file
/// must not make the reader open files outside its folder). Empty for other formats or
/// unreadable JSON (the import itself then reports the problem).
pub fn referenced_files(bytes: &[u8], name: &str) -> Vec<ReferencedFile> {
    if detect_format(bytes, name) != Some(Format::Gltf) {
        return Vec::new();
    }
    let Ok(doc) = serde_json::from_slice::<serde_json::Value>(bytes) else {
        return Vec::new();
    };
    doc["buffers"]
        .as_array()
        .map(|bs| {
            bs.iter()
                .filter_map(|b| b["uri"].as_str())
                .filter(|u| !u.contains(':'))
                .map(|uri| ReferencedFile {
                    uri: uri.to_string(),
                    path: gltf::percent_decode(uri),
                })
                .filter(|f| {
                    !f.path.starts_with(['/', '\\'])
                        && !f.path.split(['/', '\\']).any(|part| part == "..")
                })
                .collect()
        })
        .unwrap_or_default()
}

/// Imports a mesh from `bytes`. `name` is the file name (used for format detection and
/// messages); `side_files` holds files referenced by a `.gltf` (its `.bin` buffers), by
/// name as written in the glTF `uri`.
pub fn import(
    bytes: &[u8],
    name: &str,
    side_files: &BTreeMap<String, Vec<u8>>,
    options: &ImportOptions,
) -> Result<Imported> {
    if bytes.is_empty() {
        return Err(Error::Import(format!("{name}: the file is empty")));
    }
    let format = detect_format(bytes, name).ok_or_else(|| {
        Error::Import(format!(
            "{name}: unknown format (expected .glb, .gltf, .obj or .stl)"
        ))
    })?;
    let limit = options.clean.max_triangles;
    let raw = match format {
        Format::Glb if !bytes.starts_with(b"glTF") => Err(Error::Import(
            "not a binary glTF file (the 'glTF' header is missing)".into(),
        )),
        Format::Glb | Format::Gltf => gltf::read(bytes, side_files, limit),
        Format::Obj => obj::read(bytes, limit),
        Format::Stl => stl::read(bytes, limit),
    }
    .map_err(|e| match e {
        Error::Import(m) => Error::Import(format!("{name}: {m}")),
        other => other,
    })?;
    let source_triangles = raw.triangles.len();
    let cleaned = clean(raw.positions, raw.triangles, &options.clean)?;
    let mut warnings = raw.warnings;
    warnings.extend(cleaned.warnings);
    Ok(Imported {
        mesh: cleaned.mesh,
        format,
        source_triangles,
        warnings,
    })
}

/// Imports a polygon mesh from OBJ bytes keeping faces whole (quads stay quads), as
/// `topgen eval` needs for a remesher's output. Vertices are not welded: a quad mesh is
/// evaluated exactly as written. Errors like [`import`].
pub fn import_polygons(bytes: &[u8], name: &str, options: &ImportOptions) -> Result<PolyMesh> {
    if bytes.is_empty() {
        return Err(Error::Import(format!("{name}: the file is empty")));
    }
    if detect_format(bytes, name) != Some(Format::Obj) {
        return Err(Error::Import(format!(
            "{name}: polygon meshes are read from OBJ files only"
        )));
    }
    let mut raw = RawMesh::default();
    let faces =
        obj::read_polygons(bytes, options.clean.max_triangles, &mut raw).map_err(|e| match e {
            Error::Import(m) => Error::Import(format!("{name}: {m}")),
            other => other,
        })?;
    if faces.is_empty() {
        return Err(Error::InvalidMesh(format!(
            "{name}: the file contains no faces"
        )));
    }
    if let Some(i) = raw.positions.iter().position(|p| !p.is_finite()) {
        return Err(Error::InvalidMesh(format!(
            "{name}: vertex {i} has a non-finite coordinate"
        )));
    }
    PolyMesh::new(raw.positions, &faces)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detects_formats() {
        assert_eq!(detect_format(b"glTF\x02\0\0\0", "x"), Some(Format::Glb));
        assert_eq!(detect_format(b"  {\"asset\":{}}", "x"), Some(Format::Gltf));
        assert_eq!(detect_format(b"v 0 0 0", "mesh.bin"), Some(Format::Obj));
        assert_eq!(detect_format(b"v 0 0 0", "a.STL"), Some(Format::Stl));
        assert_eq!(detect_format(&[0xff, 0xfe, 0x00, 0x81], "x"), None);
    }

    #[test]
    fn referenced_files_stay_inside_the_folder() {
        let doc = br#"{"asset": {"version": "2.0"}, "buffers": [
            {"uri": "a%20b.bin"}, {"uri": "data:,x"}, {"uri": "../up.bin"},
            {"uri": "/etc/passwd"}, {"uri": "http://x/y.bin"}, {"uri": "sub/c.bin"}]}"#;
        let files = referenced_files(doc, "m.gltf");
        let paths: Vec<_> = files.iter().map(|f| f.path.as_str()).collect();
        assert_eq!(paths, ["a b.bin", "sub/c.bin"]);
        assert_eq!(files[0].uri, "a%20b.bin");
        assert!(referenced_files(b"v 0 0 0", "m.obj").is_empty());
    }

    #[test]
    fn empty_and_unknown_are_errors() {
        let o = ImportOptions::default();
        let none = BTreeMap::new();
        let e = import(b"", "a.obj", &none, &o).unwrap_err();
        assert_eq!(e.to_string(), "cannot import: a.obj: the file is empty");
        assert!(import(&[0xff, 0xfe, 0, 0x81], "x", &none, &o)
            .unwrap_err()
            .to_string()
            .contains("unknown format"));
    }
}
