//! The learned path of one mesh up to the network's outputs, for the pipeline (DESIGN.md,
//! "The path of one mesh"): Sharp Edge Sampling and anchors at the network's sizes (Sections
//! 4.1, 5.1), the edge and face queries (Section 4.2), then the network.

use super::backend::BackendKind;
use super::predict::{predict, Model, Prediction};
use crate::clock::now_ms;
use crate::mesh::{Topology, TriMesh};
use crate::query;
use crate::sample::{self, SampleConfig};
use crate::Result;

/// What the network made of one mesh, with the time of each step.
#[derive(Debug, Clone, PartialEq)]
pub struct Learned {
    /// The network's outputs, in edge and face order of the topology.
    pub prediction: Prediction,
    /// Salient edges Γ (dihedral ≥ τ), one flag per edge.
    pub gamma: Vec<bool>,
    /// The backend that ran the network.
    pub backend: BackendKind,
    /// Sharp Edge Sampling + anchor FPS, ms.
    pub sample_ms: f64,
    /// Query construction, ms.
    pub query_ms: f64,
    /// The network (encoder + chunked decoder + readback), ms.
    pub model_ms: f64,
}

/// Samples `mesh` at the sizes of `model`'s config (τ and `seed` from the caller), builds its
/// queries and runs the network, decoding `chunk` queries at a time.
pub fn infer(
    mesh: &TriMesh,
    topo: &Topology,
    model: &Model,
    tau: f32,
    seed: u64,
    chunk: usize,
) -> Result<Learned> {
    let t0 = now_ms();
    let base = SampleConfig {
        tau,
        seed,
        ..SampleConfig::default()
    };
    let sc = model.config().sample_config(&base);
    let ses = sample::ses(mesh, topo, &sc)?;
    let anchors = sample::anchors(&ses, &sc);
    let t1 = now_ms();
    let queries = query::build(mesh, topo, &model.config().query_config())?;
    let t2 = now_ms();
    let prediction = predict(model, &ses, &anchors, &queries, chunk)?;
    let t3 = now_ms();
    Ok(Learned {
        prediction,
        gamma: ses.gamma,
        backend: model.backend(),
        sample_ms: t1 - t0,
        query_ms: t2 - t1,
        model_ms: t3 - t2,
    })
}
