//! Mesh core: the indexed triangle mesh every stage reads, its undirected edge topology,
//! vertex welding, validation, the polygon mesh the remesher writes, and procedural test
//! shapes (DESIGN.md, "Layout" and "Representations").

mod clean;
pub(crate) mod collapse;
mod polymesh;
pub mod shapes;
mod topology;
mod trimesh;
pub(crate) mod union_find;
mod weld;

pub use clean::{clean, CleanOptions, Cleaned, Warning};
pub use polymesh::PolyMesh;
pub use topology::{EdgeKind, Topology};
pub use trimesh::{Aabb, TriMesh};
pub use weld::weld;
