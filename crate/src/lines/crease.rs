//! Crisp creases: the sharp edges between flat faces that CAD exports are made of. They
//! are structure lines whatever a prediction says (TopGen Section 4.3 takes the lines as
//! hard constraints; a missed crease rounds a corner off). The network is trained on
//! gridded synthetic meshes of 500-6,000 triangles (issue 6) and misses creases on the long
//! flat triangles of CAD exports (the embedded sample bracket at W_prior 0.2), while on
//! scans, marching-cubes and noisy meshes hardly any edge has flat faces beside it, so the
//! network keeps deciding there.

use crate::mesh::Topology;

/// Largest dihedral angle (radians) of an edge that counts as flat beside a crisp crease.
pub const FLAT_ANGLE: f32 = 2.0 * std::f32::consts::PI / 180.0;

/// One flag per edge of `topo`: a manifold edge whose dihedral angle (`angles`, from
/// [`Topology::dihedral_angles`]) is at least `sharp` while every other edge of its two
/// faces is flat (under [`FLAT_ANGLE`]) or at least `sharp` too.
pub fn crisp_creases(topo: &Topology, angles: &[f32], sharp: f32) -> Vec<bool> {
    let crisp_or_flat = |e: usize| angles[e] < FLAT_ANGLE || angles[e] >= sharp;
    (0..topo.edge_count())
        .map(|e| {
            topo.edge_faces(e).len() == 2
                && angles[e] >= sharp
                && topo.edge_faces(e).iter().all(|&f| {
                    topo.face_edges[f as usize]
                        .iter()
                        .all(|&o| o as usize == e || crisp_or_flat(o as usize))
                })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    #[test]
    fn a_cube_has_crisp_edges_a_noisy_one_does_not() {
        let sharp = 60f32.to_radians();
        let cube = shapes::cube(3);
        let topo = Topology::new(&cube);
        let crisp = crisp_creases(&topo, &topo.dihedral_angles(&cube), sharp);
        assert_eq!(crisp.iter().filter(|&&c| c).count(), 12 * 3);
        let noisy = shapes::jitter(&cube, 0.05, 5);
        let crisp = crisp_creases(&topo, &topo.dihedral_angles(&noisy), sharp);
        assert!(crisp.iter().all(|&c| !c));
        // A coarse sphere bends everywhere: none.
        let sphere = shapes::sphere(1);
        let topo = Topology::new(&sphere);
        let crisp = crisp_creases(&topo, &topo.dihedral_angles(&sphere), sharp);
        assert!(crisp.iter().all(|&c| !c));
    }
}
