//! Synthetic training data with exactly known structure (issue 6, DESIGN.md "Training
//! data"; the stand-in for the paper's TopGen-220K of Section 3). Each sample is a
//! procedural shape (boxes with sharp, filleted, chamfered or bevelled edges, surfaces of
//! revolution, tori, extrusions, brackets, gears, SDF unions, blobs) with its exact
//! structure curves and its parametric cross-field, tessellated the way real inputs look
//! (parametric grids, irregular and anisotropic triangulations, marching tetrahedra of the
//! SDF at a random resolution, decimation, noise, random pose). The labels the network of
//! Sections 4.1-4.2 learns from are transferred onto the final mesh: the structure-line
//! flag of every edge and one cross-field direction per face.
//!
//! Geometry only: nothing here needs the `model` feature.

mod decimate;
mod families;
mod grade;
mod labels;
mod marching;
mod profile;
mod shape;
mod tessellate;
#[cfg(test)]
mod tests;
mod triangulate;

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::mesh::{Topology, TriMesh};
use crate::rng::Rng;
use shape::{Pose, Shape};

/// The procedural shape families (issue 6 item 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// A box with sharp edges.
    Box,
    /// A box whose edges are cut by 2 or 3 flat bevel facets (dihedral angles of 30 and
    /// 22.5 degrees, at or below the classical threshold).
    BevelledBox,
    /// A box with round fillets on every edge (no crease at all, only curvature changes).
    FilletedBox,
    /// A box with one 45-degree chamfer on every edge.
    ChamferedBox,
    /// A cylinder, with sharp, filleted or chamfered rims, or open (a tube).
    Cylinder,
    /// A cone or truncated cone.
    Cone,
    /// A cylinder with hemispherical ends.
    Capsule,
    /// A random polygon with holes, extruded.
    Extrusion,
    /// A random profile revolved around an axis (vases, knobs).
    Revolved,
    /// An L-shaped bracket with a filleted inner corner and drilled holes.
    Bracket,
    /// A spur gear with a central bore.
    Gear,
    /// A plate with cylindrical bosses and holes: SDF unions and differences, sharp or
    /// smoothly blended.
    SdfUnion,
    /// A smooth organic blob (smooth union of ellipsoids), without structure lines.
    Blob,
    /// A torus, smooth and without structure lines.
    Torus,
}

impl Family {
    /// Every family, in a fixed order.
    pub const ALL: [Family; 14] = [
        Family::Box,
        Family::BevelledBox,
        Family::FilletedBox,
        Family::ChamferedBox,
        Family::Cylinder,
        Family::Cone,
        Family::Capsule,
        Family::Extrusion,
        Family::Revolved,
        Family::Bracket,
        Family::Gear,
        Family::SdfUnion,
        Family::Blob,
        Family::Torus,
    ];

    /// The snake_case name used in sample names and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Family::Box => "box",
            Family::BevelledBox => "bevelled_box",
            Family::FilletedBox => "filleted_box",
            Family::ChamferedBox => "chamfered_box",
            Family::Cylinder => "cylinder",
            Family::Cone => "cone",
            Family::Capsule => "capsule",
            Family::Extrusion => "extrusion",
            Family::Revolved => "revolved",
            Family::Bracket => "bracket",
            Family::Gear => "gear",
            Family::SdfUnion => "sdf_union",
            Family::Blob => "blob",
            Family::Torus => "torus",
        }
    }
}

/// How the mesh of a sample was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Tessellation {
    /// The shape's own parametric grid (crisp creases on mesh edges, like CAD exports).
    Clean,
    /// A parametric grid or marching mesh with random edge flips and tangential jitter.
    Irregular,
    /// Long thin triangles: a grid much finer in one direction than the other.
    Anisotropic,
    /// Marching tetrahedra of the SDF at a random resolution and orientation (creases are
    /// staircased and bevelled by the grid, as in scans and AI-generated meshes).
    MarchingCubes,
    /// A fine marching mesh simplified by quadric edge collapses.
    Decimated,
}

impl Tessellation {
    /// Every tessellation, in a fixed order.
    pub const ALL: [Tessellation; 5] = [
        Tessellation::Clean,
        Tessellation::Irregular,
        Tessellation::Anisotropic,
        Tessellation::MarchingCubes,
        Tessellation::Decimated,
    ];

    /// The snake_case name used in sample names and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Tessellation::Clean => "clean",
            Tessellation::Irregular => "irregular",
            Tessellation::Anisotropic => "anisotropic",
            Tessellation::MarchingCubes => "marching_cubes",
            Tessellation::Decimated => "decimated",
        }
    }
}

/// The held-out split of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// Used for training.
    Train,
    /// Held out for validation and evaluation.
    Val,
}

/// One training sample: a triangle mesh with per-edge structure-line labels and per-face
/// cross-field directions (the supervision of TopGen Sections 4.1-4.2).
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// `<index>-<family>-<tessellation>`, e.g. `0000042-filleted_box-marching_cubes`.
    pub name: String,
    /// The shape family.
    pub family: Family,
    /// How the mesh was made.
    pub tessellation: Tessellation,
    /// Noise amplitude relative to the bounding-box diagonal (0 = none).
    pub noise: f32,
    /// The mesh: welded, without degenerate triangles, closed manifold where the shape is.
    pub mesh: TriMesh,
    /// One flag per edge of `Topology::new(&mesh)`, in that order: true = structure line.
    pub line_edges: Vec<bool>,
    /// One unit vector per face, tangent to the face: a direction of the exact cross-field.
    pub face_dirs: Vec<Vec3>,
    /// The exact structure curves (polylines) the labels came from, in the mesh's frame.
    pub curves: Vec<Vec<Vec3>>,
    /// Quality level 1 (best) to 3 from automatic checks (after the paper's Section 3 levels).
    pub grade: u8,
}

/// Settings of [`generate`].
#[derive(Debug, Clone, PartialEq)]
pub struct SynthOptions {
    /// The largest number of triangles a sample aims at.
    pub max_faces: usize,
    /// The smallest number of triangles a sample aims at.
    pub min_faces: usize,
}

impl Default for SynthOptions {
    fn default() -> Self {
        SynthOptions {
            max_faces: 8000,
            min_faces: 500,
        }
    }
}

/// Sample `index` of the data set of `seed`: family, tessellation, shape, pose and noise
/// are drawn from a generator seeded by both, so the result depends only on them.
pub fn generate(seed: u64, index: usize, options: &SynthOptions) -> Result<Sample> {
    let mut rng = sample_rng(seed, index);
    let family = Family::ALL[rng.below(Family::ALL.len())];
    let tessellation = pick_tessellation(family, &mut rng);
    build(rng, index, family, tessellation, options)
}

/// Like [`generate`], with the family and the tessellation chosen by the caller (for
/// evaluation on one kind of input). Errors when `family` has no parametric grid and
/// `tessellation` is [`Tessellation::Clean`] (see [`supports`]).
pub fn generate_as(
    seed: u64,
    index: usize,
    family: Family,
    tessellation: Tessellation,
    options: &SynthOptions,
) -> Result<Sample> {
    if !supports(family, tessellation) {
        return Err(Error::InvalidOption(format!(
            "the {} family has no {} tessellation (it has no parametric grid)",
            family.name(),
            tessellation.name()
        )));
    }
    let mut rng = sample_rng(seed, index);
    // Draw what `generate` would have drawn, so the shape stream stays the same.
    rng.below(Family::ALL.len());
    pick_tessellation(family, &mut rng);
    build(rng, index, family, tessellation, options)
}

/// Whether `family` can be tessellated by `tessellation` (every family but the ones without
/// a parametric grid supports all of them).
pub fn supports(family: Family, tessellation: Tessellation) -> bool {
    tessellation != Tessellation::Clean || families::has_grid(family)
}

/// The held-out split of sample `index`: every tenth sample is validation.
pub fn split_of(index: usize) -> Split {
    // A multiplicative hash, so the held-out set does not follow any stride of the
    // generator and stays at ~10% of every range of indices.
    let h = (index as u64 ^ 0x5851_F42D_4C95_7F2D).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    if (h >> 32) % 10 == 0 {
        Split::Val
    } else {
        Split::Train
    }
}

fn sample_rng(seed: u64, index: usize) -> Rng {
    let mut mix = Rng::new(seed);
    let a = mix.next_u64();
    Rng::new(a ^ (index as u64).wrapping_mul(0xD1B5_4A32_D192_ED03))
}

fn pick_tessellation(family: Family, rng: &mut Rng) -> Tessellation {
    // Weights: clean 2, irregular 2, anisotropic 1.5, marching 3, decimated 1.5.
    let weights = [2.0, 2.0, 1.5, 3.0, 1.5];
    let allowed: Vec<(Tessellation, f64)> = Tessellation::ALL
        .iter()
        .zip(weights)
        .filter(|(t, _)| supports(family, **t))
        .map(|(t, w)| (*t, w))
        .collect();
    let total: f64 = allowed.iter().map(|a| a.1).sum();
    let mut x = rng.next_f64() * total;
    for (t, w) in &allowed {
        if x < *w {
            return *t;
        }
        x -= w;
    }
    allowed[allowed.len() - 1].0
}

fn build(
    mut rng: Rng,
    index: usize,
    family: Family,
    tessellation: Tessellation,
    options: &SynthOptions,
) -> Result<Sample> {
    if options.min_faces == 0 || options.min_faces > options.max_faces {
        return Err(Error::InvalidOption(format!(
            "synthetic face counts need 0 < min_faces <= max_faces, got {} and {}",
            options.min_faces, options.max_faces
        )));
    }
    let grid_based = families::has_grid(family)
        && matches!(
            tessellation,
            Tessellation::Clean | Tessellation::Irregular | Tessellation::Anisotropic
        );
    let shape: Shape = families::build(family, grid_based, &mut rng);
    let pose = Pose::random(&mut rng);
    let target = log_uniform(&mut rng, options.min_faces as f64, options.max_faces as f64);
    let mesh = tessellate::tessellate(&shape, &pose, tessellation, target, options, &mut rng)?;
    let curves: Vec<Vec<Vec3>> = shape
        .curves
        .iter()
        .map(|c| c.iter().map(|p| pose.apply(*p)).collect())
        .collect();
    let topo = Topology::new(&mesh);
    let line_edges = labels::transfer(&mesh, &topo, &curves);
    let noise = if rng.next_f32() < 0.5 {
        0.0
    } else {
        0.0002 + 0.0013 * rng.next_f32()
    };
    let mesh = tessellate::add_noise(&mesh, noise, &mut rng);
    let face_dirs = labels::face_directions(&mesh, &shape, &pose);
    let grade = grade::checks(&mesh, &topo, &line_edges, &curves, &shape, options).grade();
    Ok(Sample {
        name: format!("{index:07}-{}-{}", family.name(), tessellation.name()),
        family,
        tessellation,
        noise,
        mesh,
        line_edges,
        face_dirs,
        curves,
        grade,
    })
}

fn log_uniform(rng: &mut Rng, lo: f64, hi: f64) -> usize {
    (lo.ln() + (hi.ln() - lo.ln()) * rng.next_f64())
        .exp()
        .round() as usize
}

impl Sample {
    /// The labelled edges as two-point polylines (for `io::export::polylines_obj`).
    pub fn line_polylines(&self) -> Vec<Vec<Vec3>> {
        let topo = Topology::new(&self.mesh);
        topo.edges
            .iter()
            .zip(&self.line_edges)
            .filter(|(_, l)| **l)
            .map(|(e, _)| e.iter().map(|&v| self.mesh.positions[v as usize]).collect())
            .collect()
    }

    /// The labelled edges as vertex index pairs (smaller first), which survive re-reading
    /// the mesh from an OBJ file in any edge order.
    pub fn line_vertex_pairs(&self) -> Vec<[u32; 2]> {
        let topo = Topology::new(&self.mesh);
        topo.edges
            .iter()
            .zip(&self.line_edges)
            .filter(|(_, l)| **l)
            .map(|(e, _)| *e)
            .collect()
    }

    /// The sample's labels as a JSON object: family, tessellation, noise, grade, split,
    /// counts, `line_edges` as vertex pairs and `face_dirs` as triples (to 5 decimals, an
    /// angle error below 0.001 degrees, which keeps the files a third of the size).
    pub fn labels_json(&self, index: usize) -> serde_json::Value {
        serde_json::json!({
            "name": self.name,
            "family": self.family,
            "tessellation": self.tessellation,
            "noise": self.noise,
            "grade": self.grade,
            "split": split_of(index),
            "vertices": self.mesh.vertex_count(),
            "faces": self.mesh.triangle_count(),
            "line_edges": self.line_vertex_pairs(),
            "face_dirs": self
                .face_dirs
                .iter()
                .map(|d| d.to_array().map(|c| (c as f64 * 1e5).round() / 1e5))
                .collect::<Vec<_>>(),
        })
    }
}
