//! Sharp Edge Sampling (TopGen Section 4.1, after Dora): N_desire salient points on and
//! near the salient edges Γ, length-weighted, and N_desire uniform area-weighted surface
//! points, each with the normal of the face it lies on.

use glam::Vec3;

use super::{check_topology, salient_edges};
use crate::error::{Error, Result};
use crate::mesh::{Topology, TriMesh};
use crate::rng::Rng;

/// Settings of Sharp Edge Sampling and of the anchor FPS; the defaults are the paper's
/// (TopGen Section 5.1: N_desire = 16,384, N_u = N_a = 2,048, τ = 30°).
#[derive(Debug, Clone, PartialEq)]
pub struct SampleConfig {
    /// Points in each of P_a and P_u (N_desire).
    pub n_desire: usize,
    /// Anchors drawn by FPS from the uniform points (N_u).
    pub n_uniform_anchors: usize,
    /// Anchors drawn by FPS from the salient points (N_a).
    pub n_salient_anchors: usize,
    /// Dihedral angle threshold τ of the salient edges Γ, in radians.
    pub tau: f32,
    /// How far a salient point may leave its edge, as a fraction of the way to the opposite
    /// vertex of the face it is moved into: 0 puts every point exactly on Γ.
    pub near_band: f32,
    /// Seed of every random choice; the same seed gives the same points and anchors.
    pub seed: u64,
}

impl Default for SampleConfig {
    fn default() -> Self {
        SampleConfig {
            n_desire: 16_384,
            n_uniform_anchors: 2_048,
            n_salient_anchors: 2_048,
            tau: 30f32.to_radians(),
            near_band: 0.05,
            seed: 0,
        }
    }
}

impl SampleConfig {
    /// Checks the ranges: `n_desire` positive, anchors at most `n_desire`, `tau` in [0, π],
    /// `near_band` in [0, 1].
    pub fn validate(&self) -> Result<()> {
        if self.n_desire == 0 {
            return Err(Error::InvalidOption("n_desire must be positive".into()));
        }
        if self.n_uniform_anchors > self.n_desire || self.n_salient_anchors > self.n_desire {
            return Err(Error::InvalidOption(format!(
                "anchor counts ({} uniform, {} salient) cannot exceed n_desire ({})",
                self.n_uniform_anchors, self.n_salient_anchors, self.n_desire
            )));
        }
        if !(0.0..=std::f32::consts::PI).contains(&self.tau) {
            return Err(Error::InvalidOption(format!(
                "tau must be an angle in [0, pi] radians, got {}",
                self.tau
            )));
        }
        if !(0.0..=1.0).contains(&self.near_band) {
            return Err(Error::InvalidOption(format!(
                "near_band must be in [0, 1], got {}",
                self.near_band
            )));
        }
        Ok(())
    }
}

/// A point cloud of TopGen Section 4.1 (P_a, P_u or the anchors P_s): points with unit
/// normals (zero normal only on a degenerate face), as parallel arrays.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointSet {
    /// Positions.
    pub positions: Vec<Vec3>,
    /// Normal of each point, same length as `positions`.
    pub normals: Vec<Vec3>,
}

impl PointSet {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// The points at `indices`, in that order (indices must be in range, as [`super::fps`]
    /// returns them).
    pub fn select(&self, indices: &[u32]) -> PointSet {
        PointSet {
            positions: indices
                .iter()
                .map(|&i| self.positions[i as usize])
                .collect(),
            normals: indices.iter().map(|&i| self.normals[i as usize]).collect(),
        }
    }

    /// The points as one row-major `[len, 6]` array: x, y, z, nx, ny, nz per point, the
    /// layout the encoder's input tensors take.
    pub fn to_flat(&self) -> Vec<f32> {
        self.positions
            .iter()
            .zip(&self.normals)
            .flat_map(|(p, n)| [p.x, p.y, p.z, n.x, n.y, n.z])
            .collect()
    }

    fn with_capacity(n: usize) -> PointSet {
        PointSet {
            positions: Vec::with_capacity(n),
            normals: Vec::with_capacity(n),
        }
    }

    fn push(&mut self, p: Vec3, n: Vec3) {
        self.positions.push(p);
        self.normals.push(n);
    }
}

/// The dense point clouds of Sharp Edge Sampling (TopGen Section 4.1).
#[derive(Debug, Clone, PartialEq)]
pub struct Ses {
    /// P_a: N_desire points on and near Γ; uniform surface points when Γ is empty.
    pub salient: PointSet,
    /// P_u: N_desire uniform area-weighted surface points.
    pub uniform: PointSet,
    /// Γ: one flag per edge of the topology (see [`salient_edges`]), for the decoder's
    /// W_prior and the classical lines.
    pub gamma: Vec<bool>,
}

impl Ses {
    /// Number of mesh edges in Γ (0 means `salient` is uniform).
    pub fn salient_edge_count(&self) -> usize {
        self.gamma.iter().filter(|g| **g).count()
    }
}

/// Sharp Edge Sampling of `mesh` (TopGen Section 4.1): P_u by area, P_a along Γ by length
/// (each point on a random salient edge, moved up to `near_band` of the way into one of
/// the edge's non-degenerate faces chosen at random, with that face's normal); P_a falls
/// back to uniform sampling when Γ is empty or has no length. Deterministic for
/// `config.seed`. Errors when the mesh has no finite positive area, `topo` is not
/// `mesh`'s, or the config is out of range.
pub fn ses(mesh: &TriMesh, topo: &Topology, config: &SampleConfig) -> Result<Ses> {
    config.validate()?;
    check_topology(mesh, topo)?;
    let area_vectors: Vec<_> = (0..mesh.triangles.len())
        .map(|f| mesh.face_area_vector(f))
        .collect();
    let normals: Vec<Vec3> = area_vectors
        .iter()
        .map(|a| a.normalize_or_zero().as_vec3())
        .collect();
    let area = cumulative(area_vectors.iter().map(|a| 0.5 * a.length()));
    match area.last() {
        Some(&a) if a > 0.0 && a.is_finite() => {}
        _ => {
            return Err(Error::InvalidMesh(
                "the mesh has no finite, positive surface area to sample".into(),
            ))
        }
    }
    let mut rng = Rng::new(config.seed);
    let uniform = sample_faces(mesh, &normals, &area, config.n_desire, &mut rng);
    let gamma = salient_edges(mesh, topo, config.tau);
    let edges: Vec<usize> = (0..gamma.len()).filter(|&e| gamma[e]).collect();
    let length = cumulative(edges.iter().map(|&e| {
        let [a, b] = topo.edges[e];
        mesh.positions[a as usize]
            .as_dvec3()
            .distance(mesh.positions[b as usize].as_dvec3())
    }));
    let salient = if length.last().is_some_and(|&l| l > 0.0) {
        let mut points = PointSet::with_capacity(config.n_desire);
        for _ in 0..config.n_desire {
            let e = edges[pick(&length, &mut rng)];
            let faces = topo.edge_faces(e);
            let usable = faces.iter().filter(|&&f| normals[f as usize] != Vec3::ZERO);
            let [a, b] = topo.edges[e].map(|v| mesh.positions[v as usize]);
            let on_edge = a.lerp(b, rng.next_f32());
            let k = rng.below(usable.clone().count().max(1));
            match usable.clone().nth(k) {
                Some(&f) => {
                    let opposite = topo
                        .opposite_vertex(mesh, f as usize, e)
                        .map_or(on_edge, |v| mesh.positions[v as usize]);
                    let t = config.near_band * rng.next_f32();
                    points.push(on_edge.lerp(opposite, t), normals[f as usize]);
                }
                None => points.push(on_edge, Vec3::ZERO),
            }
        }
        points
    } else {
        sample_faces(mesh, &normals, &area, config.n_desire, &mut rng)
    };
    Ok(Ses {
        salient,
        uniform,
        gamma,
    })
}

/// Running sums of `weights` (f64), for inverse-CDF picking.
fn cumulative(weights: impl Iterator<Item = f64>) -> Vec<f64> {
    weights
        .scan(0.0, |acc, w| {
            *acc += w;
            Some(*acc)
        })
        .collect()
}

/// An index drawn with probability proportional to its weight, from the running sums
/// `cdf` (non-empty, positive total); zero-weight entries are never drawn.
fn pick(cdf: &[f64], rng: &mut Rng) -> usize {
    let total = cdf[cdf.len() - 1];
    let x = rng.next_f64() * total;
    cdf.partition_point(|&c| c <= x).min(cdf.len() - 1)
}

/// `n` points uniform on the surface: faces by area, then uniform barycentric coordinates.
fn sample_faces(
    mesh: &TriMesh,
    normals: &[Vec3],
    area: &[f64],
    n: usize,
    rng: &mut Rng,
) -> PointSet {
    let mut points = PointSet::with_capacity(n);
    for _ in 0..n {
        let f = pick(area, rng);
        let [a, b, c] = mesh.corners(f);
        let s = rng.next_f32().sqrt();
        let r = rng.next_f32();
        points.push(
            a * (1.0 - s) + b * (s * (1.0 - r)) + c * (s * r),
            normals[f],
        );
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    fn small() -> SampleConfig {
        SampleConfig {
            n_desire: 2_000,
            n_uniform_anchors: 100,
            n_salient_anchors: 100,
            ..SampleConfig::default()
        }
    }

    /// Distance from `p` to the segment `a`-`b`.
    fn segment_distance(p: Vec3, a: Vec3, b: Vec3) -> f32 {
        let d = b - a;
        let t = ((p - a).dot(d) / d.length_squared()).clamp(0.0, 1.0);
        p.distance(a + d * t)
    }

    #[test]
    fn salient_points_lie_near_gamma_with_adjacent_face_normals() {
        let m = shapes::cube(4);
        let t = Topology::new(&m);
        let s = ses(&m, &t, &small()).unwrap();
        assert_eq!(s.salient_edge_count(), 48);
        assert_eq!(s.salient.len(), 2_000);
        // Band 0.05 of a cell of side 0.5: at most 0.025 from a cube edge.
        for (p, n) in s.salient.positions.iter().zip(&s.salient.normals) {
            let on_box_edge = (p.abs() - Vec3::ONE)
                .to_array()
                .iter()
                .filter(|d| d.abs() < 0.0251)
                .count()
                >= 2;
            assert!(on_box_edge, "{p} is not near a cube edge");
            // The normal is a face normal of the cube side the point lies on.
            assert!((n.length() - 1.0).abs() < 1e-5);
            assert!((p.dot(*n) - 1.0).abs() < 1e-4, "{p} {n}");
        }
        let on = SampleConfig {
            near_band: 0.0,
            ..small()
        };
        let s = ses(&m, &t, &on).unwrap();
        let gamma = salient_edges(&m, &t, on.tau);
        for p in &s.salient.positions {
            let d = (0..t.edge_count())
                .filter(|&e| gamma[e])
                .map(|e| {
                    let [a, b] = t.edges[e].map(|v| m.positions[v as usize]);
                    segment_distance(*p, a, b)
                })
                .fold(f32::INFINITY, f32::min);
            assert!(d < 1e-5);
        }
    }

    #[test]
    fn uniform_points_are_on_the_surface_and_spread_by_area() {
        let m = shapes::sphere(3);
        let t = Topology::new(&m);
        let s = ses(&m, &t, &small()).unwrap();
        for (p, n) in s.uniform.positions.iter().zip(&s.uniform.normals) {
            assert!(p.length() <= 1.0 + 1e-5 && p.length() > 0.98);
            assert!(n.dot(p.normalize()) > 0.99);
        }
        // Half the points on each side of every axis, within sampling noise.
        for axis in 0..3 {
            let up = s.uniform.positions.iter().filter(|p| p[axis] > 0.0).count();
            assert!((850..1150).contains(&up), "axis {axis}: {up}");
        }
    }

    #[test]
    fn salient_set_is_uniform_when_gamma_is_empty() {
        let m = shapes::sphere(3);
        let t = Topology::new(&m);
        let s = ses(&m, &t, &small()).unwrap();
        assert_eq!(s.salient_edge_count(), 0);
        assert_eq!(s.salient.len(), 2_000);
        assert_ne!(s.salient, s.uniform);
        for axis in 0..3 {
            let up = s.salient.positions.iter().filter(|p| p[axis] > 0.0).count();
            assert!((850..1150).contains(&up), "axis {axis}: {up}");
        }
    }

    #[test]
    fn boundary_and_non_manifold_meshes_sample() {
        let m = shapes::plane(4);
        let t = Topology::new(&m);
        let s = ses(&m, &t, &small()).unwrap();
        assert_eq!(s.salient_edge_count(), 16);
        assert!(s
            .salient
            .positions
            .iter()
            .all(|p| { p.z == 0.0 && (p.x.abs().max(p.y.abs()) - 1.0).abs() < 0.0251 }));
        assert!(s.salient.normals.iter().all(|n| *n == Vec3::Z));
        let fin = shapes::cube_with_fin(2);
        let t = Topology::new(&fin);
        let s = ses(&fin, &t, &small()).unwrap();
        assert_eq!(s.salient_edge_count(), 26);
        // The fin's points: some lie off the cube.
        assert!(s.salient.positions.iter().any(|p| p.max_element() > 1.01));
    }

    #[test]
    fn deterministic_for_a_seed() {
        let m = shapes::cube_with_fin(3);
        let t = Topology::new(&m);
        let a = ses(&m, &t, &small()).unwrap();
        assert_eq!(a, ses(&m, &t, &small()).unwrap());
        let other = SampleConfig { seed: 9, ..small() };
        assert_ne!(a, ses(&m, &t, &other).unwrap());
        assert_eq!(a.uniform.to_flat().len(), 2_000 * 6);
        assert_eq!(a.uniform.to_flat()[3..6], a.uniform.normals[0].to_array());
    }

    #[test]
    fn bad_input_is_an_error() {
        let m = shapes::cube(1);
        let t = Topology::new(&m);
        for bad in [
            SampleConfig {
                n_desire: 0,
                ..small()
            },
            SampleConfig {
                n_salient_anchors: 5_000,
                ..small()
            },
            SampleConfig {
                tau: f32::NAN,
                ..small()
            },
            SampleConfig {
                near_band: 2.0,
                ..small()
            },
        ] {
            assert!(matches!(ses(&m, &t, &bad), Err(Error::InvalidOption(_))));
        }
        let flat = TriMesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0], vec![[0, 1, 2]]).unwrap();
        let ft = Topology::new(&flat);
        assert!(matches!(
            ses(&flat, &ft, &small()),
            Err(Error::InvalidMesh(_))
        ));
        assert!(matches!(
            ses(&shapes::cube(2), &t, &small()),
            Err(Error::InvalidMesh(_))
        ));
        assert!(ses(&TriMesh::default(), &Topology::default(), &small()).is_err());
    }
}
