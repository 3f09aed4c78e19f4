//! Point sampling for the encoder (TopGen Section 4.1, after Dora): the salient edges Γ,
//! Sharp Edge Sampling of a salient point set P_a near Γ and a uniform point set P_u, and
//! farthest point sampling of the anchors P_s = FPS(P_u, N_u) ∪ FPS(P_a, N_a).

mod fps;
mod salient;
mod ses;

pub use fps::{anchors, fps};
pub use salient::salient_edges;
pub use ses::{ses, PointSet, SampleConfig, Ses};

use crate::error::{Error, Result};
use crate::mesh::{Topology, TriMesh};

/// Checks that `topo` was built from `mesh` (same faces, same edges per face), so that the
/// stages reading both never index out of range.
pub(crate) fn check_topology(mesh: &TriMesh, topo: &Topology) -> Result<()> {
    if topo.face_edges.len() != mesh.triangles.len() {
        return Err(Error::InvalidMesh(format!(
            "the topology has {} faces but the mesh has {} triangles; rebuild it from the mesh",
            topo.face_edges.len(),
            mesh.triangles.len()
        )));
    }
    let consistent = mesh.triangles.iter().zip(&topo.face_edges).all(|(t, fe)| {
        (0..3).all(|i| {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            topo.edges.get(fe[i] as usize) == Some(&[a.min(b), a.max(b)])
        })
    });
    if !consistent {
        return Err(Error::InvalidMesh(
            "the topology does not match the mesh's triangles; rebuild it from the mesh".into(),
        ));
    }
    Ok(())
}
