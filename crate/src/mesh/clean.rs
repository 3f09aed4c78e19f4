//! Turning raw imported geometry into a usable [`TriMesh`]: limits, finiteness, welding,
//! degenerate triangles. Every importer goes through [`clean`], so all formats behave alike.

use serde::Serialize;

use super::{weld, TriMesh};
use crate::error::{Error, Result};

/// Something the importer changed or skipped, reported to the user, never silent.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Warning {
    /// Stable machine-readable code, e.g. `degenerate_triangles`.
    pub code: &'static str,
    /// Human-readable explanation.
    pub message: String,
}

impl Warning {
    /// A warning with a code and a message.
    pub fn new(code: &'static str, message: impl Into<String>) -> Warning {
        Warning {
            code,
            message: message.into(),
        }
    }
}

/// Options of [`clean`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CleanOptions {
    /// Vertices closer than this fraction of the bounding-box diagonal are welded.
    pub weld_tolerance: f32,
    /// More triangles than this is an error (the default, 2,000,000, keeps a browser safe).
    pub max_triangles: usize,
}

impl Default for CleanOptions {
    fn default() -> Self {
        CleanOptions {
            weld_tolerance: 1e-6,
            max_triangles: 2_000_000,
        }
    }
}

/// A cleaned mesh and what cleaning did.
#[derive(Debug, Clone, PartialEq)]
pub struct Cleaned {
    /// The welded mesh without degenerate triangles.
    pub mesh: TriMesh,
    /// What was changed or dropped.
    pub warnings: Vec<Warning>,
}

/// Checks, welds and filters raw triangles: errors on an empty input, non-finite
/// coordinates, out-of-range indices or too many triangles; welds vertices (tolerance
/// relative to the bounding box); drops triangles that are degenerate after welding (two
/// equal corners or zero area) and counts them in a warning.
pub fn clean(
    positions: Vec<glam::Vec3>,
    triangles: Vec<[u32; 3]>,
    options: &CleanOptions,
) -> Result<Cleaned> {
    if triangles.is_empty() {
        return Err(Error::InvalidMesh("the input contains no triangles".into()));
    }
    if triangles.len() > options.max_triangles {
        return Err(Error::TooLarge {
            triangles: triangles.len(),
            limit: options.max_triangles,
        });
    }
    let raw = TriMesh::new(positions, triangles)?;
    let mut warnings = Vec::new();
    let diag = raw.aabb().map(|b| b.diagonal()).unwrap_or(0.0);
    let (welded, remap) = weld(
        &raw.positions,
        &raw.triangles,
        options.weld_tolerance * diag,
    );
    let used = remap.iter().filter(|&&r| r != u32::MAX).count();
    if welded.len() < used {
        warnings.push(Warning::new(
            "welded_vertices",
            format!(
                "{} coincident vertices welded (such as glTF seams of UVs or normals)",
                used - welded.len()
            ),
        ));
    }
    let mut mesh = TriMesh {
        positions: welded,
        triangles: Vec::with_capacity(raw.triangles.len()),
    };
    let mut degenerate = 0usize;
    for t in &raw.triangles {
        let t = t.map(|v| remap[v as usize]);
        let [a, b, c] = t.map(|v| mesh.positions[v as usize].as_dvec3());
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || (b - a).cross(c - a).length() == 0.0 {
            degenerate += 1;
        } else {
            mesh.triangles.push(t);
        }
    }
    if degenerate > 0 {
        warnings.push(Warning::new(
            "degenerate_triangles",
            format!("{degenerate} degenerate triangles dropped"),
        ));
    }
    if mesh.triangles.is_empty() {
        return Err(Error::InvalidMesh(
            "every triangle of the input is degenerate".into(),
        ));
    }
    let (positions, remap) = weld(&mesh.positions, &mesh.triangles, 0.0);
    if positions.len() < mesh.positions.len() {
        mesh.triangles = mesh
            .triangles
            .iter()
            .map(|t| t.map(|v| remap[v as usize]))
            .collect();
        mesh.positions = positions;
    }
    Ok(Cleaned { mesh, warnings })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn drops_degenerates_and_reports() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(2.0, 0.0, 0.0)];
        let c = clean(
            p,
            vec![[0, 1, 2], [0, 1, 3], [1, 1, 2]],
            &CleanOptions::default(),
        )
        .unwrap();
        assert_eq!(c.mesh.triangle_count(), 1);
        assert_eq!(c.mesh.vertex_count(), 3);
        assert_eq!(c.warnings[0].code, "degenerate_triangles");
        assert!(c.warnings[0].message.starts_with("2 "));
    }

    #[test]
    fn errors_are_clear() {
        let o = CleanOptions::default();
        assert!(matches!(
            clean(vec![], vec![], &o),
            Err(Error::InvalidMesh(_))
        ));
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        let small = CleanOptions {
            max_triangles: 1,
            ..o
        };
        assert!(matches!(
            clean(p.clone(), vec![[0, 1, 2]; 2], &small),
            Err(Error::TooLarge {
                triangles: 2,
                limit: 1
            })
        ));
        let mut q = p.clone();
        q[0].y = f32::INFINITY;
        assert!(clean(q, vec![[0, 1, 2]], &o).is_err());
        assert!(clean(p.clone(), vec![[0, 1, 7]], &o).is_err());
        assert!(clean(p, vec![[0, 0, 1]], &o)
            .unwrap_err()
            .to_string()
            .contains("degenerate"));
    }
}
