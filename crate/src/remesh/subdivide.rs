//! Pure quads from the extracted polygons, the Instant Meshes way (Jakob et al. 2015,
//! Section 5.3): extraction runs at twice the target edge length and every k-gon is split
//! once into k quads (corner, edge midpoint, centre, edge midpoint), so the result is all
//! quads and keeps the closed, oriented structure of the extracted mesh.

use std::collections::HashMap;

use glam::{DVec3, Vec3};

use super::extract::{Extracted, Kind};
use crate::metrics::Closest;

/// The subdivided quad mesh with vertex kinds.
#[derive(Debug, Clone, Default)]
pub struct Quads {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Vertex kinds (edge midpoints on a structure line are line vertices).
    pub kinds: Vec<Kind>,
    /// Quads, counter-clockwise from outside.
    pub faces: Vec<[u32; 4]>,
}

/// Whether the edge between vertices `a` and `b` (position and kind) runs along a structure
/// line (`lines`: nearest points on them): both ends are line or corner vertices and its
/// midpoint lies within a quarter of its length of a line (a chord of a circle of six or more
/// such edges does).
pub fn along_line(a: (Vec3, Kind), b: (Vec3, Kind), lines: Option<&Closest>) -> bool {
    a.1 != Kind::Free
        && b.1 != Kind::Free
        && lines
            .and_then(|l| l.query((a.0 + b.0) * 0.5))
            .is_some_and(|h| h.distance_squared < 0.0625 * a.0.distance_squared(b.0))
}

/// Splits every face of `e` into quads. `lines` answers nearest points on the structure
/// lines, to tell whether an edge between two line vertices runs along a line.
pub fn subdivide(e: &Extracted, lines: Option<&Closest>) -> Quads {
    let mut positions = e.positions.clone();
    let mut kinds = e.kinds.clone();
    let mut mids: HashMap<[u32; 2], u32> = HashMap::new();
    let mut faces = Vec::new();
    for face in &e.faces {
        let k = face.len();
        let centre = face
            .iter()
            .map(|&v| e.positions[v as usize].as_dvec3())
            .sum::<DVec3>()
            / k as f64;
        let c = positions.len() as u32;
        positions.push(centre.as_vec3());
        kinds.push(Kind::Free);
        let mut mid = |a: u32, b: u32, positions: &mut Vec<Vec3>, kinds: &mut Vec<Kind>| -> u32 {
            *mids.entry([a.min(b), a.max(b)]).or_insert_with(|| {
                let (pa, pb) = (positions[a as usize], positions[b as usize]);
                let on_line = along_line((pa, kinds[a as usize]), (pb, kinds[b as usize]), lines);
                positions.push((pa + pb) * 0.5);
                kinds.push(if on_line { Kind::Line } else { Kind::Free });
                positions.len() as u32 - 1
            })
        };
        let ms: Vec<u32> = (0..k)
            .map(|i| mid(face[i], face[(i + 1) % k], &mut positions, &mut kinds))
            .collect();
        for i in 0..k {
            faces.push([face[i], ms[i], c, ms[(i + k - 1) % k]]);
        }
    }
    Quads {
        positions,
        kinds,
        faces,
    }
}
