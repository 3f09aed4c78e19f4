//! Structure lines (TopGen Sections 4.2-4.3): from per-edge line probabilities (the
//! decoder's output) to clean polylines of mesh edges. Refine each probability with its
//! neighbourhood ([`LineRefiner`], the learned path's), threshold, bridge one-edge gaps,
//! drop short spurs and short isolated pieces, then chain the edges into polylines between
//! junctions. The classical generator is the same cleanup applied to the salient edges Γ.

mod cleanup;
mod crease;
mod graph;
mod refine;

use glam::Vec3;

use crate::error::{Error, Result};
use crate::mesh::{Topology, TriMesh};
use crate::sample::{check_topology, salient_edges};
pub use crease::{crisp_creases, FLAT_ANGLE};
use graph::LineGraph;
pub use refine::{edge_features, LineRefiner, FEATURES};

/// Settings of the line cleanup (TopGen Section 4.3, "Constraint Integration"). Lengths
/// are fractions of the mesh's bounding-box diagonal; their defaults are a first guess,
/// not tuned on data.
#[derive(Debug, Clone, PartialEq)]
pub struct LinesConfig {
    /// An edge is selected when its probability is at least this (NaN is never selected).
    pub threshold: f32,
    /// Spurs (a chain from a dangling end to a junction) shorter than this are dropped.
    pub min_spur_length: f32,
    /// Connected pieces of lines shorter than this in total are dropped.
    pub min_isolated_length: f32,
    /// Whether to close one-edge gaps between two line ends.
    pub bridge_gaps: bool,
    /// With a direction field, the largest angle (radians) between a bridging edge and
    /// the cross on one of its faces.
    pub bridge_tolerance: f32,
    /// Crisp creases at least this sharp (radians; [`crisp_creases`]) are lines whatever
    /// their probability; `None` keeps only what the probabilities select.
    pub crisp_crease_angle: Option<f32>,
}

impl Default for LinesConfig {
    fn default() -> Self {
        LinesConfig {
            threshold: 0.5,
            min_spur_length: 0.03,
            min_isolated_length: 0.02,
            bridge_gaps: true,
            bridge_tolerance: 25f32.to_radians(),
            crisp_crease_angle: Some(60f32.to_radians()),
        }
    }
}

/// The structure lines of a mesh (TopGen Section 4.3, the remesher's hard constraints): a
/// bit per edge, and the same edges as polylines.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StructureLines {
    /// One flag per edge of the topology: true when the edge is on a structure line.
    pub edge_mask: Vec<bool>,
    /// Vertex chains: each runs between two junctions through degree-2 vertices; a closed
    /// loop without junction repeats its first (smallest) vertex at the end.
    pub polylines: Vec<Vec<u32>>,
    /// The vertices of degree ≠ 2 in the lines (line ends and branchings), ascending.
    pub junctions: Vec<u32>,
}

impl StructureLines {
    /// Number of mesh edges on the lines.
    pub fn edge_count(&self) -> usize {
        self.edge_mask.iter().filter(|m| **m).count()
    }

    /// Number of polylines.
    pub fn polyline_count(&self) -> usize {
        self.polylines.len()
    }

    /// Number of junctions.
    pub fn junction_count(&self) -> usize {
        self.junctions.len()
    }

    /// Number of polylines that end where they start (loops, with or without a junction).
    pub fn closed_count(&self) -> usize {
        self.polylines
            .iter()
            .filter(|p| p.len() > 2 && p.first() == p.last())
            .count()
    }
}

/// Structure lines from `probabilities` (one per edge of `topo`, TopGen Section 4.2's
/// edge classification): threshold, with open-boundary and non-manifold edges always in
/// (they are structure whatever a prediction says; Γ holds them on the classical path),
/// and crisp creases too when `config.crisp_crease_angle` is set,
/// then (if enabled) bridge one-edge gaps, guided by
/// `direction` when given (one cross-field tangent per face), drop spurs and isolated
/// pieces shorter than the configured lengths, and chain the rest into polylines.
/// Deterministic. Errors when the lengths of `probabilities` or `direction` do not match,
/// `topo` is not `mesh`'s, or the config is out of range.
pub fn extract(
    mesh: &TriMesh,
    topo: &Topology,
    probabilities: &[f32],
    config: &LinesConfig,
    direction: Option<&[Vec3]>,
) -> Result<StructureLines> {
    check_topology(mesh, topo)?;
    validate(config)?;
    if probabilities.len() != topo.edge_count() {
        return Err(Error::InvalidOption(format!(
            "{} edge probabilities for {} edges",
            probabilities.len(),
            topo.edge_count()
        )));
    }
    if let Some(d) = direction.filter(|d| d.len() != mesh.triangles.len()) {
        return Err(Error::InvalidOption(format!(
            "{} face directions for {} faces",
            d.len(),
            mesh.triangles.len()
        )));
    }
    let crisp = match config.crisp_crease_angle {
        Some(sharp) => crisp_creases(topo, &topo.dihedral_angles(mesh), sharp),
        None => vec![false; topo.edge_count()],
    };
    let mask = probabilities
        .iter()
        .enumerate()
        .map(|(e, &p)| p >= config.threshold || topo.edge_faces(e).len() != 2 || crisp[e])
        .collect();
    let mut graph = LineGraph::new(mesh, topo, mask);
    if config.bridge_gaps {
        cleanup::bridge_gaps(&mut graph, direction, config.bridge_tolerance);
    }
    let diagonal = mesh.aabb().map_or(0.0, |b| b.diagonal()) as f64;
    cleanup::drop_spurs(&mut graph, config.min_spur_length as f64 * diagonal);
    cleanup::drop_isolated(&mut graph, config.min_isolated_length as f64 * diagonal);
    let polylines = graph.chains().into_iter().map(|c| c.vertices).collect();
    let junctions = (0..graph.degree.len() as u32)
        .filter(|&v| !matches!(graph.degree[v as usize], 0 | 2))
        .collect();
    Ok(StructureLines {
        edge_mask: graph.mask,
        polylines,
        junctions,
    })
}

/// The classical structure lines (the network-free fallback and ablation baseline of
/// DESIGN.md): the salient edges Γ at dihedral threshold `tau` (radians; plus boundary and
/// non-manifold edges, TopGen Section 4.1) as probability 1, everything else 0, through
/// [`extract`] with the default cleanup and no crisp creases.
pub fn classical(mesh: &TriMesh, topo: &Topology, tau: f32) -> Result<StructureLines> {
    if !(0.0..=std::f32::consts::PI).contains(&tau) {
        return Err(Error::InvalidOption(format!(
            "tau must be an angle in [0, pi] radians, got {tau}"
        )));
    }
    check_topology(mesh, topo)?;
    let p: Vec<f32> = salient_edges(mesh, topo, tau)
        .into_iter()
        .map(|s| if s { 1.0 } else { 0.0 })
        .collect();
    // The classical lines are Γ at `tau` alone: crisp creases are sharp edges too, and a
    // `tau` above their angle keeps them out.
    let config = LinesConfig {
        crisp_crease_angle: None,
        ..LinesConfig::default()
    };
    extract(mesh, topo, &p, &config, None)
}

fn validate(c: &LinesConfig) -> Result<()> {
    let lengths_ok = [c.min_spur_length, c.min_isolated_length]
        .iter()
        .all(|l| *l >= 0.0 && !l.is_nan());
    let tolerance_ok = (0.0..=std::f32::consts::FRAC_PI_2).contains(&c.bridge_tolerance);
    let crisp_ok = c
        .crisp_crease_angle
        .is_none_or(|a| (FLAT_ANGLE..=std::f32::consts::PI).contains(&a));
    if !c.threshold.is_finite() || !lengths_ok || !tolerance_ok || !crisp_ok {
        return Err(Error::InvalidOption(format!(
            "line settings out of range: threshold {} (finite), min lengths {} and {} (>= 0), \
             bridge tolerance {} (radians in [0, pi/2]), crisp crease angle {:?} (radians \
             in [{FLAT_ANGLE}, pi])",
            c.threshold,
            c.min_spur_length,
            c.min_isolated_length,
            c.bridge_tolerance,
            c.crisp_crease_angle
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;
    use std::f32::consts::FRAC_PI_6;

    fn classic(m: &TriMesh) -> StructureLines {
        classical(m, &Topology::new(m), FRAC_PI_6).unwrap()
    }

    /// Every polyline is a chain of selected mesh edges and every selected edge is in one.
    fn check_consistent(m: &TriMesh, l: &StructureLines) {
        let t = Topology::new(m);
        let mut seen = vec![0; t.edge_count()];
        for p in &l.polylines {
            for w in p.windows(2) {
                let e = t
                    .find_edge(w[0], w[1])
                    .expect("polyline step is a mesh edge");
                assert!(l.edge_mask[e as usize]);
                seen[e as usize] += 1;
            }
        }
        for (e, &s) in seen.iter().enumerate() {
            assert_eq!(s, l.edge_mask[e] as i32, "edge {e}");
        }
    }

    #[test]
    fn cube_lines_are_its_twelve_edges() {
        for n in [1, 2, 4] {
            let m = shapes::cube(n);
            let l = classic(&m);
            assert_eq!(l.edge_count(), 12 * n);
            assert_eq!(l.polyline_count(), 12);
            assert_eq!(l.junction_count(), 8);
            assert!(l.polylines.iter().all(|p| p.len() == n + 1));
            for &j in &l.junctions {
                assert_eq!(m.positions[j as usize].abs(), Vec3::ONE);
            }
            check_consistent(&m, &l);
            // At a threshold above 90° the cube has no sharp edge, crisp or not.
            let blunt = classical(&m, &Topology::new(&m), 100f32.to_radians()).unwrap();
            assert_eq!(blunt.edge_count(), 0);
        }
    }

    #[test]
    fn cylinder_lines_are_its_two_rims() {
        let m = shapes::cylinder(32, 4, 2.0, true);
        let l = classic(&m);
        assert_eq!(l.edge_count(), 64);
        assert_eq!(
            (l.polyline_count(), l.closed_count(), l.junction_count()),
            (2, 2, 0)
        );
        for p in &l.polylines {
            let z = m.positions[p[0] as usize].z;
            assert!(z.abs() == 1.0 && p.iter().all(|&v| m.positions[v as usize].z == z));
            assert_eq!(p.len(), 33);
        }
        check_consistent(&m, &l);
        let open = classic(&shapes::cylinder(32, 4, 2.0, false));
        assert_eq!(
            (
                open.edge_count(),
                open.closed_count(),
                open.junction_count()
            ),
            (64, 2, 0)
        );
    }

    #[test]
    fn noisy_cube_keeps_its_edges_smooth_box_has_none() {
        let m = shapes::jitter(&shapes::cube(6), 0.01, 3);
        let l = classic(&m);
        assert_eq!(
            (l.edge_count(), l.polyline_count(), l.junction_count()),
            (72, 12, 8)
        );
        check_consistent(&m, &l);
        assert_eq!(classic(&shapes::rounded_box(24, 0.3)).edge_count(), 0);
    }

    #[test]
    fn torus_has_none_plane_has_one_loop_fin_runs() {
        let l = classic(&shapes::torus(1.0, 0.3, 48, 24));
        assert_eq!((l.edge_count(), l.polyline_count()), (0, 0));
        let p = shapes::plane(4);
        let l = classic(&p);
        assert_eq!(
            (l.edge_count(), l.polyline_count(), l.closed_count()),
            (16, 1, 1)
        );
        assert_eq!(l.junction_count(), 0);
        check_consistent(&p, &l);
        let fin = shapes::cube_with_fin(2);
        let l = classic(&fin);
        assert_eq!(l.edge_count(), 26);
        assert_eq!(l.junction_count(), 9);
        assert_eq!(l.polyline_count(), 14);
        check_consistent(&fin, &l);
    }

    /// The default settings without crisp creases: the lines are the probabilities' alone.
    fn probabilities_only() -> LinesConfig {
        LinesConfig {
            crisp_crease_angle: None,
            ..LinesConfig::default()
        }
    }

    /// Probabilities 0.9 on the cube's edges, 0.1 elsewhere.
    fn cube_probabilities(m: &TriMesh, t: &Topology) -> Vec<f32> {
        salient_edges(m, t, FRAC_PI_6)
            .iter()
            .map(|&s| if s { 0.9 } else { 0.1 })
            .collect()
    }

    #[test]
    fn one_edge_gaps_are_bridged_along_the_direction() {
        let m = shapes::cube(4);
        let t = Topology::new(&m);
        let mut p = cube_probabilities(&m, &t);
        let gap = t.find_edge(
            m.positions
                .iter()
                .position(|q| *q == Vec3::new(1.0, 1.0, 0.0))
                .unwrap() as u32,
            m.positions
                .iter()
                .position(|q| *q == Vec3::new(1.0, 1.0, 0.5))
                .unwrap() as u32,
        );
        p[gap.unwrap() as usize] = 0.2;
        let l = extract(&m, &t, &p, &probabilities_only(), None).unwrap();
        assert_eq!((l.edge_count(), l.polyline_count()), (48, 12));
        // A field along the cube's axes supports the gap edge (along z); one at 45° does not.
        let axes: Vec<Vec3> = (0..m.triangle_count())
            .map(|f| m.face_normal(f).any_orthonormal_vector())
            .map(|u| Vec3::new(u.x.round(), u.y.round(), u.z.round()))
            .collect();
        let l = extract(&m, &t, &p, &probabilities_only(), Some(&axes)).unwrap();
        assert_eq!(l.edge_count(), 48);
        let diagonal: Vec<Vec3> = (0..m.triangle_count())
            .map(|f| {
                let n = m.face_normal(f);
                let u = axes[f];
                (u + n.cross(u)).normalize()
            })
            .collect();
        let l = extract(&m, &t, &p, &probabilities_only(), Some(&diagonal)).unwrap();
        assert_eq!(l.edge_count(), 47);
        let off = LinesConfig {
            bridge_gaps: false,
            ..probabilities_only()
        };
        let l = extract(&m, &t, &p, &off, None).unwrap();
        assert_eq!(
            (l.edge_count(), l.polyline_count(), l.junction_count()),
            (47, 13, 10)
        );
    }

    #[test]
    fn spurs_and_isolated_bits_are_dropped() {
        // Cells of 0.05 on a cube of diagonal 3.46: one edge is below both default lengths
        // (0.104 for spurs, 0.069 for isolated pieces).
        let m = shapes::cube(40);
        let t = Topology::new(&m);
        let mut p = cube_probabilities(&m, &t);
        let at = |q: Vec3| {
            m.positions
                .iter()
                .position(|x| x.distance(q) < 1e-5)
                .unwrap() as u32
        };
        // A one-edge spur from the corner (1, 1, 1) across the top face.
        let spur = t
            .find_edge(at(Vec3::ONE), at(Vec3::new(0.95, 0.95, 1.0)))
            .unwrap();
        p[spur as usize] = 0.8;
        // A lone edge in the middle of a face.
        let lone = t.find_edge(at(Vec3::new(0.0, 0.0, 1.0)), at(Vec3::new(0.05, 0.0, 1.0)));
        p[lone.unwrap() as usize] = 0.8;
        let l = extract(&m, &t, &p, &LinesConfig::default(), None).unwrap();
        assert_eq!(
            (l.edge_count(), l.polyline_count(), l.junction_count()),
            (480, 12, 8)
        );
        let keep = LinesConfig {
            min_spur_length: 0.0,
            min_isolated_length: 0.0,
            ..LinesConfig::default()
        };
        let l = extract(&m, &t, &p, &keep, None).unwrap();
        assert_eq!((l.edge_count(), l.polyline_count()), (482, 14));
        check_consistent(&m, &l);
    }

    #[test]
    fn bad_input_is_an_error() {
        let m = shapes::cube(2);
        let t = Topology::new(&m);
        let c = LinesConfig::default();
        assert!(extract(&m, &t, &[0.5; 3], &c, None).is_err());
        let p = vec![0.0; t.edge_count()];
        assert!(extract(&m, &t, &p, &c, Some(&[Vec3::X; 2])).is_err());
        let nan = LinesConfig {
            threshold: f32::NAN,
            ..c.clone()
        };
        assert!(extract(&m, &t, &p, &nan, None).is_err());
        let wide = LinesConfig {
            bridge_tolerance: 2.0,
            ..c.clone()
        };
        assert!(extract(&m, &t, &p, &wide, None).is_err());
        assert!(classical(&m, &t, -1.0).is_err());
        assert!(classical(&shapes::cube(1), &t, 0.5).is_err());
        let flat = LinesConfig {
            crisp_crease_angle: Some(0.0),
            ..c.clone()
        };
        assert!(extract(&m, &t, &p, &flat, None).is_err());
        let nan_p = vec![f32::NAN; t.edge_count()];
        let only = probabilities_only();
        assert_eq!(
            extract(&m, &t, &nan_p, &only, None).unwrap().edge_count(),
            0
        );
        // The cube's edges are crisp creases: lines whatever the probabilities say.
        assert_eq!(extract(&m, &t, &nan_p, &c, None).unwrap().edge_count(), 24);
    }
}
