//! The salient edges Γ of TopGen Section 4.1: creases by dihedral angle, open boundaries
//! and non-manifold edges.

use crate::mesh::{EdgeKind, Topology, TriMesh};

/// One flag per edge of `topo`: true for the salient edges Γ (TopGen Section 4.1), the
/// edges whose dihedral angle (angle between the two face normals, radians) is at least
/// `tau`, plus every boundary and non-manifold edge whatever `tau` is. A NaN `tau` selects
/// no crease. `topo` must be built from `mesh`.
pub fn salient_edges(mesh: &TriMesh, topo: &Topology, tau: f32) -> Vec<bool> {
    topo.dihedral_angles(mesh)
        .iter()
        .enumerate()
        .map(|(e, &angle)| match topo.edge_kind(e) {
            EdgeKind::Manifold => angle >= tau,
            EdgeKind::Boundary | EdgeKind::NonManifold => true,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;
    use std::f32::consts::FRAC_PI_6;

    fn count(m: &TriMesh, tau: f32) -> usize {
        let t = Topology::new(m);
        salient_edges(m, &t, tau).iter().filter(|s| **s).count()
    }

    #[test]
    fn cube_gamma_is_its_twelve_edges() {
        for n in [1, 3, 5] {
            assert_eq!(count(&shapes::cube(n), FRAC_PI_6), 12 * n);
        }
    }

    #[test]
    fn smooth_shapes_have_no_creases_but_boundaries_count() {
        assert_eq!(count(&shapes::sphere(3), FRAC_PI_6), 0);
        assert_eq!(count(&shapes::torus(1.0, 0.3, 48, 24), FRAC_PI_6), 0);
        assert_eq!(count(&shapes::plane(4), FRAC_PI_6), 16);
        assert_eq!(count(&shapes::cylinder(32, 4, 2.0, true), FRAC_PI_6), 64);
        // Fin: the cube's 12 * 2 edges, one of them non-manifold, plus the fin's two
        // boundary edges.
        assert_eq!(count(&shapes::cube_with_fin(2), FRAC_PI_6), 26);
        assert_eq!(count(&shapes::plane(2), f32::NAN), 8);
    }
}
