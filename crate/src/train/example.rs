//! One training mesh made ready for the network (TopGen Sections 4.1-4.2 inputs, Section
//! 5.1 supervision): the mesh in the unit-diagonal frame, its Sharp Edge Sampling and
//! anchors, the per-edge structure-line labels, and per face the polyvector target of the
//! cross-field with its loss weight D_p (eq. 11). Each training step draws from it: a
//! random rotation (augmentation), a 1:2 positive:negative subset of edge queries and a
//! uniform subset of face queries.

use glam::{Quat, Vec3};

use crate::field::{distance_to_lines, loss_weights, Frame, Polyvector, RHO_FEATURE};
use crate::mesh::{Topology, TriMesh};
use crate::model::ModelConfig;
use crate::query::{training_edges, QueryBuilder, QuerySet, TrainingSample};
use crate::rng::Rng;
use crate::sample::{self, PointSet, SampleConfig, Ses};
use crate::{Error, Result};

/// A labelled mesh prepared for training or validation.
#[derive(Debug, Clone)]
pub struct Example {
    /// Name of the sample, for logs.
    pub name: String,
    mesh: TriMesh,
    topo: Topology,
    ses: Ses,
    anchors: PointSet,
    line_edges: Vec<bool>,
    face_targets: Vec<[f32; 4]>,
    face_weights: Vec<f32>,
    config: ModelConfig,
}

/// What one step feeds the network for one example: the encoder's point sets and the
/// drawn queries with their targets, all in the (rotated) unit-diagonal frame.
#[derive(Debug, Clone)]
pub struct Draw {
    /// P_u.
    pub uniform: PointSet,
    /// P_a.
    pub salient: PointSet,
    /// P_s.
    pub anchors: PointSet,
    /// The drawn edge queries.
    pub edges: QuerySet,
    /// 1 for a drawn edge in Γ (W_prior), else 0.
    pub gamma: Vec<f32>,
    /// 1 for a drawn edge on a structure line, else 0.
    pub edge_labels: Vec<f32>,
    /// The drawn face queries.
    pub faces: QuerySet,
    /// Target (Re c0, Im c0, Re c1, Im c1) of each drawn face, row-major `[n, 4]`.
    pub face_targets: Vec<f32>,
    /// D_p of each drawn face.
    pub face_weights: Vec<f32>,
}

impl Example {
    /// Prepares `mesh` with its labels: `line_edges` (one flag per edge of
    /// `Topology::new(mesh)`, true on a structure line) and `face_dirs` (one tangent per
    /// face, any of its cross's four directions). The points are sampled at the sizes of
    /// `config` with Γ at dihedral threshold `tau` and `seed`. Errors on mismatched label
    /// counts or a mesh without area.
    pub fn new(
        name: &str,
        mesh: &TriMesh,
        line_edges: Vec<bool>,
        face_dirs: &[Vec3],
        config: &ModelConfig,
        tau: f32,
        seed: u64,
    ) -> Result<Example> {
        let (mesh, _, _) = mesh.normalized();
        let topo = Topology::new(&mesh);
        if line_edges.len() != topo.edge_count() || face_dirs.len() != mesh.triangle_count() {
            return Err(Error::InvalidOption(format!(
                "{name}: {} line labels for {} edges, {} face directions for {} faces",
                line_edges.len(),
                topo.edge_count(),
                face_dirs.len(),
                mesh.triangle_count()
            )));
        }
        let sc = config.sample_config(&SampleConfig {
            tau,
            seed,
            ..SampleConfig::default()
        });
        let ses = sample::ses(&mesh, &topo, &sc)?;
        let anchors = sample::anchors(&ses, &sc);
        let face_targets = face_dirs
            .iter()
            .enumerate()
            .map(|(f, &d)| Polyvector::from_angle(Frame::of_face(&mesh, f).angle_of(d)).to_array())
            .collect();
        let face_weights = loss_weights(&distance_to_lines(&mesh, &topo, &ses.gamma)?, RHO_FEATURE);
        Ok(Example {
            name: name.to_string(),
            mesh,
            topo,
            ses,
            anchors,
            line_edges,
            face_targets,
            face_weights,
            config: config.clone(),
        })
    }

    /// The structure-line label of every edge.
    pub fn line_edges(&self) -> &[bool] {
        &self.line_edges
    }

    /// The inputs and targets of one step: the example turned by a random rotation (when
    /// `rotate`) and moved back into the unit-diagonal frame, `edge_queries` edges drawn
    /// 1:2 positive:negative ([`training_edges`]) and `face_queries` faces drawn
    /// uniformly, all from `rng`.
    pub fn draw(
        &self,
        rotate: bool,
        edge_queries: usize,
        face_queries: usize,
        rng: &mut Rng,
    ) -> Result<Draw> {
        let rotation = if rotate {
            random_rotation(rng)
        } else {
            Quat::IDENTITY
        };
        let turned: Vec<Vec3> = self.mesh.positions.iter().map(|&p| rotation * p).collect();
        let (center, scale) = unit_frame(&turned);
        let place = |p: Vec3| (rotation * p - center) * scale;
        let mesh = TriMesh {
            positions: turned.iter().map(|&p| (p - center) * scale).collect(),
            triangles: self.mesh.triangles.clone(),
        };
        let points = |set: &PointSet| PointSet {
            positions: set.positions.iter().map(|&p| place(p)).collect(),
            normals: set.normals.iter().map(|&n| rotation * n).collect(),
        };
        let edges = training_edges(
            &self.line_edges,
            &TrainingSample {
                max_queries: edge_queries,
                negatives_per_positive: 2,
                seed: rng.next_u64(),
            },
        );
        let faces = draw_faces(self.mesh.triangle_count(), face_queries, rng);
        let builder = QueryBuilder::new(&mesh, &self.topo, &self.config.query_config())?;
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        Ok(Draw {
            uniform: points(&self.ses.uniform),
            salient: points(&self.ses.salient),
            anchors: points(&self.anchors),
            gamma: edges
                .iter()
                .map(|&e| flag(self.ses.gamma[e as usize]))
                .collect(),
            edge_labels: edges
                .iter()
                .map(|&e| flag(self.line_edges[e as usize]))
                .collect(),
            edges: builder.edges(&edges)?,
            face_targets: faces
                .iter()
                .flat_map(|&f| self.face_targets[f as usize])
                .collect(),
            face_weights: faces
                .iter()
                .map(|&f| self.face_weights[f as usize])
                .collect(),
            faces: builder.faces(&faces)?,
        })
    }
}

/// Centre and scale that move `points` into the unit-diagonal frame.
fn unit_frame(points: &[Vec3]) -> (Vec3, f32) {
    let (lo, hi) = points.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    let d = (hi - lo).length();
    let scale = if d.is_finite() && d > 0.0 {
        1.0 / d
    } else {
        1.0
    };
    ((lo + hi) * 0.5, scale)
}

/// A rotation drawn uniformly from SO(3) (Shoemake's unit quaternion).
fn random_rotation(rng: &mut Rng) -> Quat {
    let tau = std::f32::consts::TAU;
    let (u1, u2, u3) = (rng.next_f32(), rng.next_f32(), rng.next_f32());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    Quat::from_xyzw(
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
        b * (tau * u3).cos(),
    )
    .normalize()
}

/// `k` distinct faces of `n` (all of them when `k >= n`), ascending.
fn draw_faces(n: usize, k: usize, rng: &mut Rng) -> Vec<u32> {
    let mut all: Vec<u32> = (0..n as u32).collect();
    let k = k.min(n);
    for i in 0..k {
        let j = i + rng.below(n - i);
        all.swap(i, j);
    }
    let mut out = all[..k].to_vec();
    out.sort_unstable();
    out
}
