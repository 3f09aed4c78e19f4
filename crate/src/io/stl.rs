//! STL reader, binary and ASCII. STL stores each triangle with its own three corners; the
//! shared cleaning step welds them into a connected mesh.

use glam::Vec3;

use super::RawMesh;
use crate::error::{Error, Result};

/// Whether `bytes` look like an STL file: a binary one whose size matches its triangle
/// count, or ASCII text starting with `solid` and holding `facet`.
pub(super) fn looks_like_stl(bytes: &[u8]) -> bool {
    binary_count(bytes).is_some()
        || (bytes.starts_with(b"solid") && bytes.windows(5).take(4096).any(|w| w == b"facet"))
}

/// The triangle count of a binary STL whose length matches it exactly.
fn binary_count(bytes: &[u8]) -> Option<usize> {
    let n = u32::from_le_bytes(bytes.get(80..84)?.try_into().ok()?) as usize;
    (n.checked_mul(50)?.checked_add(84)? == bytes.len()).then_some(n)
}

/// Parses binary or ASCII STL; `limit` is the triangle limit.
pub(super) fn read(bytes: &[u8], limit: usize) -> Result<RawMesh> {
    let mut raw = RawMesh::default();
    if let Some(n) = binary_count(bytes) {
        if n > limit {
            return Err(Error::TooLarge {
                triangles: n,
                limit,
            });
        }
        for t in 0..n {
            let rec = &bytes[84 + 50 * t..84 + 50 * t + 50];
            let f = |i: usize| f32::from_le_bytes(rec[i..i + 4].try_into().unwrap_or([0; 4]));
            let base = raw.positions.len() as u32;
            for c in 0..3 {
                let o = 12 + 12 * c;
                raw.positions.push(Vec3::new(f(o), f(o + 4), f(o + 8)));
            }
            raw.triangles.push([base, base + 1, base + 2]);
        }
        return Ok(raw);
    }
    let text = std::str::from_utf8(bytes).map_err(|_| {
        Error::Import(
            "STL is neither binary (size does not match its triangle count) nor text".into(),
        )
    })?;
    let mut corner = Vec::with_capacity(3);
    for (n, line) in text.lines().enumerate() {
        let mut parts = line.split_ascii_whitespace();
        match parts.next() {
            Some("vertex") => {
                let mut c = [0f32; 3];
                for slot in &mut c {
                    *slot = parts.next().and_then(|s| s.parse().ok()).ok_or_else(|| {
                        Error::Import(format!("STL line {}: a vertex needs 3 numbers", n + 1))
                    })?;
                }
                corner.push(Vec3::from_array(c));
            }
            Some("endloop") => {
                if corner.len() != 3 {
                    return Err(Error::Import(format!(
                        "STL line {}: a facet needs 3 vertices, got {}",
                        n + 1,
                        corner.len()
                    )));
                }
                let base = raw.positions.len() as u32;
                raw.positions.append(&mut corner);
                raw.push_triangles([[base, base + 1, base + 2]], limit)?;
            }
            _ => {}
        }
    }
    Ok(raw)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_binary_and_ascii() {
        let mut b = vec![0u8; 80];
        b.extend(1u32.to_le_bytes());
        b.extend([0u8; 12]);
        for v in [[0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
            for c in v {
                b.extend(c.to_le_bytes());
            }
        }
        b.extend([0u8; 2]);
        assert!(looks_like_stl(&b));
        let raw = read(&b, 10).unwrap();
        assert_eq!(raw.triangles.len(), 1);
        assert_eq!(raw.positions[1], Vec3::X);
        let text = b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        assert!(looks_like_stl(text));
        assert_eq!(read(text, 10).unwrap().positions[2], Vec3::Y);
        let bad = b"solid t\nfacet\nouter loop\nvertex 0 0 0\nendloop\n";
        assert!(read(bad, 10)
            .unwrap_err()
            .to_string()
            .contains("3 vertices"));
    }
}
