//! Wavefront OBJ reader: `v` positions, `f` faces with `a`, `a/b`, `a//c` and `a/b/c`
//! vertex forms, negative (relative) indices, polygons fan-split into triangles. Texture
//! coordinates, normals, groups and materials are ignored; `l` and `p` elements are
//! skipped with a warning.

use glam::Vec3;

use super::RawMesh;
use crate::error::{Error, Result};
use crate::mesh::Warning;

/// Parses OBJ text into raw geometry, polygons fan-split; `limit` is the triangle limit.
pub(super) fn read(bytes: &[u8], limit: usize) -> Result<RawMesh> {
    let mut raw = RawMesh::default();
    let polygons = read_polygons(bytes, limit, &mut raw)?;
    for face in polygons {
        let tris = (1..face.len() - 1).map(|i| [face[0], face[i], face[i + 1]]);
        raw.push_triangles(tris, limit)?;
    }
    Ok(raw)
}

/// Parses OBJ text keeping polygons whole (for evaluating quad meshes); positions and
/// warnings go to `raw`, the faces are returned. `limit` bounds the triangles the polygons
/// would make.
pub(super) fn read_polygons(
    bytes: &[u8],
    limit: usize,
    raw: &mut RawMesh,
) -> Result<Vec<Vec<u32>>> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| Error::Import(format!("OBJ is not UTF-8 text (byte {})", e.valid_up_to())))?;
    let mut skipped_elements = 0usize;
    let mut faces: Vec<Vec<u32>> = Vec::new();
    let mut triangles = 0usize;
    for (n, line) in text.lines().enumerate() {
        let line_no = n + 1;
        let line = line.split('#').next().unwrap_or("").trim();
        let mut parts = line.split_ascii_whitespace();
        match parts.next() {
            Some("v") => {
                let mut c = [0f32; 3];
                for slot in &mut c {
                    let s = parts.next().ok_or_else(|| {
                        Error::Import(format!("OBJ line {line_no}: a vertex needs 3 coordinates"))
                    })?;
                    *slot = s.parse().map_err(|_| {
                        Error::Import(format!("OBJ line {line_no}: '{s}' is not a number"))
                    })?;
                }
                raw.positions.push(Vec3::from_array(c));
            }
            Some("f") => {
                let face = parts
                    .map(|token| vertex_index(token, raw.positions.len(), line_no))
                    .collect::<Result<Vec<u32>>>()?;
                if face.len() < 3 {
                    return Err(Error::Import(format!(
                        "OBJ line {line_no}: a face needs at least 3 vertices"
                    )));
                }
                triangles += face.len() - 2;
                if triangles > limit {
                    return Err(Error::TooLarge { triangles, limit });
                }
                faces.push(face);
            }
            Some("l") | Some("p") => skipped_elements += 1,
            _ => {}
        }
    }
    if skipped_elements > 0 {
        raw.warnings.push(Warning::new(
            "skipped_elements",
            format!("{skipped_elements} OBJ line/point elements skipped (only faces are remeshed)"),
        ));
    }
    Ok(faces)
}

/// Resolves one face-vertex token (`7`, `7/1`, `7//3`, `-1/2/3`) to a 0-based index.
fn vertex_index(token: &str, vertex_count: usize, line_no: usize) -> Result<u32> {
    let first = token.split('/').next().unwrap_or("");
    let i: i64 = first.parse().map_err(|_| {
        Error::Import(format!(
            "OBJ line {line_no}: '{token}' is not a vertex index"
        ))
    })?;
    let resolved = match i {
        0 => None,
        i if i > 0 => Some(i - 1),
        i => Some(vertex_count as i64 + i),
    };
    match resolved {
        Some(r) if r >= 0 && (r as usize) < vertex_count => Ok(r as u32),
        _ => Err(Error::Import(format!(
            "OBJ line {line_no}: vertex index {i} is out of range ({vertex_count} vertices so far)"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_polygons_negative_indices_and_slash_forms() {
        let text = b"# quad and triangle\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\n\
f 1//1 2//1 3//1 4//1\nf -4/1 -3/2/1 -2\nl 1 2\n";
        let raw = read(text, 100).unwrap();
        assert_eq!(raw.positions.len(), 4);
        assert_eq!(raw.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 1, 2]]);
        assert_eq!(raw.warnings[0].code, "skipped_elements");
    }

    #[test]
    fn bad_obj_gives_line_numbers() {
        let e = |t: &[u8]| read(t, 100).unwrap_err().to_string();
        assert!(e(b"v 0 0\n").contains("line 1"));
        assert!(e(b"v 0 0 x\n").contains("'x' is not a number"));
        assert!(e(b"v 0 0 0\nf 1 2 3\n").contains("out of range"));
        assert!(e(b"v 0 0 0\nf 0 1 1\n").contains("out of range"));
        assert!(e(b"v 0 0 0\nf 1 1\n").contains("at least 3"));
        assert!(e(b"v 0 0 0\nf a b c\n").contains("not a vertex index"));
        assert!(e(&[0xff, 0xfe]).contains("UTF-8"));
        let big = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 3\n";
        assert!(matches!(read(big, 1), Err(Error::TooLarge { .. })));
    }
}
