//! The smooth cross-field solver (TopGen Section 4.3 "field::solve" stage of DESIGN.md), in
//! the spirit of Knöppel, Crane, Pinkall, Schröder 2013, "Globally Optimal Direction
//! Fields": the unknown per face is z = e^{4iθ} (Section 3), the energy is the face-based
//! Dirichlet energy Σ_edges w_e |z_g − r_e z_f|² with the 4-RoSy Levi-Civita transport
//! r_e = e^{4iρ_e} (Section 5.1), one sparse Hermitian positive-definite system factorized
//! once with faer's complex sparse Cholesky (L·Lᴴ), no integer variables.
//!
//! - Hard alignment (Section 6, "alignment"): every face touching a constrained edge (a
//!   structure-line edge, an open-boundary edge or a non-manifold edge) gets z fixed to
//!   the 4th power of that edge's unit tangent. A face touching several constrained edges
//!   takes the longest one (ties: the lower edge id), so the cross is exactly aligned with
//!   at least one of its lines; at a cube corner both choices give the same cross.
//! - Non-manifold edges are not coupled in the energy (there is no single unfolding across
//!   three faces) and are treated as constraints, like boundaries: the edge is where the
//!   sheets meet, so the quads should follow it. Manifold edges whose faces are oppositely
//!   oriented are not coupled either (the transport would be a reflection).
//! - Soft target (Section 6, "smoothness vs. alignment"): λ Σ_f a_f |z_f − t_f|², with
//!   t_f the unit 4-RoSy value of the prediction and a_f the face area over the mean area
//!   (clamped to [0.01, 100]).
//! - Faces joined by coupled edges form islands. An island touching no fixed face and with
//!   no soft target (a sphere without lines) has no right-hand side: there the smoothest
//!   field is the eigenvector of the smallest eigenvalue (Section 5.3), found by inverse
//!   power iteration with the same factorization (a tiny diagonal shift makes it definite).
//!   Each island is normalized on its own, so every connected component is handled
//!   independently. With `curvature_fallback` (the default) an island without constraints
//!   takes the confident principal-curvature directions as a soft target (Section 6),
//!   beside any given target (a network's prediction can be unsure on a smooth closed
//!   surface), and only islands without either (a sphere) get the pure eigenvector.

use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{c64, Mat, Side};
use glam::Vec3;

use super::curvature::curvature_targets;
use super::{angle_rosy, frames, rosy_angle, transports, Complex, Frame, Polyvector};
use crate::error::{Error, Result};
use crate::mesh::{EdgeKind, Topology, TriMesh};
use crate::rng::Rng;

/// A soft target per face for the solver (TopGen: the network's cross-field prediction).
#[derive(Debug, Clone, PartialEq)]
pub enum FieldTarget {
    /// Polyvector coefficients `[Re c0, Im c0, Re c1, Im c1]` per face, in the face frames
    /// of [`super::Frame`]; decoded to the nearest orthogonal cross ([`Polyvector::rosy`])
    /// and weighted by [`Polyvector::confidence`]; faces with zero or non-finite
    /// coefficients are skipped.
    Polyvector(Vec<[f32; 4]>),
    /// A cross angle θ per face in its frame (radians, any representative of θ + kπ/2).
    Angle(Vec<f32>),
    /// The 4-RoSy value z = e^{4iθ} per face as `[Re z, Im z]` (Knöppel's unknown);
    /// normalized first, zero or non-finite entries are skipped.
    Rosy(Vec<[f32; 2]>),
}

/// Options of [`solve_field`].
#[derive(Debug, Clone, PartialEq)]
pub struct FieldOptions {
    /// The soft target per face, if any.
    pub target: Option<FieldTarget>,
    /// λ of the soft target term (≥ 0); larger follows the target more closely.
    pub target_weight: f32,
    /// Also pull the field towards the principal-curvature directions where the surface is
    /// clearly anisotropic ([`super::curvature_targets`]); for organic shapes.
    pub curvature_aligned: bool,
    /// λ of the curvature term (≥ 0), scaled per face by the curvature confidence.
    pub curvature_weight: f32,
    /// On islands with no constraint (a closed surface without lines), also use the
    /// principal-curvature directions as a soft target where they are confident
    /// (Knöppel et al. 2013, Section 6), beside the given target if any, instead of only
    /// the smoothest field. The smoothest field of Section 5.3 is still what islands
    /// without confident curvature or target get (a sphere); on a torus of revolution it
    /// has ± singularity pairs, the curvature one has none. Ignored when
    /// `curvature_aligned` is set (curvature is then a target everywhere).
    pub curvature_fallback: bool,
    /// Maximum inverse power iterations for islands without constraints or target.
    pub power_iterations: usize,
}

impl Default for FieldOptions {
    fn default() -> FieldOptions {
        FieldOptions {
            target: None,
            target_weight: 1.0,
            curvature_aligned: false,
            curvature_weight: 1.0,
            curvature_fallback: true,
            power_iterations: 30,
        }
    }
}

/// A 4-RoSy cross-field: one angle per face in that face's frame (directions θ + kπ/2).
#[derive(Debug, Clone, PartialEq)]
pub struct CrossField {
    /// The face frames the angles are measured in ([`super::frames`]).
    pub frames: Vec<Frame>,
    /// The cross angle θ per face, in (−π/4, π/4].
    pub angles: Vec<f32>,
    /// Whether the face was fixed by a hard constraint (a structure line, boundary or
    /// non-manifold edge).
    pub fixed: Vec<bool>,
}

impl CrossField {
    /// A field from angles in the frames of `mesh` (nothing fixed); `angles` must have one
    /// entry per face.
    pub fn from_angles(mesh: &TriMesh, angles: Vec<f32>) -> Result<CrossField> {
        if angles.len() != mesh.triangle_count() {
            return Err(Error::InvalidOption(format!(
                "cross-field has {} angles for {} faces",
                angles.len(),
                mesh.triangle_count()
            )));
        }
        Ok(CrossField {
            frames: frames(mesh),
            fixed: vec![false; angles.len()],
            angles,
        })
    }

    /// A field from one world-space direction per face (projected into the face; any of
    /// the four cross directions may be given). A direction normal to its face, zero or
    /// non-finite gives θ = 0 there.
    pub fn from_directions(mesh: &TriMesh, directions: &[Vec3]) -> Result<CrossField> {
        if directions.len() != mesh.triangle_count() {
            return Err(Error::InvalidOption(format!(
                "cross-field has {} directions for {} faces",
                directions.len(),
                mesh.triangle_count()
            )));
        }
        let frames = frames(mesh);
        let angles = frames
            .iter()
            .zip(directions)
            .map(|(fr, &d)| rosy_angle(angle_rosy(fr.angle_of(d))) as f32)
            .collect();
        Ok(CrossField {
            fixed: vec![false; directions.len()],
            frames,
            angles,
        })
    }

    /// One world-space unit direction per face: the cross direction at angle θ (the others
    /// are it rotated by multiples of 90° about the face normal).
    pub fn directions(&self) -> Vec<Vec3> {
        self.frames
            .iter()
            .zip(&self.angles)
            .map(|(fr, &t)| fr.direction(t as f64))
            .collect()
    }

    /// The polyvector coefficients `[Re c0, Im c0, Re c1, Im c1]` of each face's
    /// orthogonal unit cross (the network's target layout, TopGen Section 4.3).
    pub fn polyvectors(&self) -> Vec<[f32; 4]> {
        self.angles
            .iter()
            .map(|&t| Polyvector::from_angle(t as f64).to_array())
            .collect()
    }

    /// The 4-RoSy value z = e^{4iθ} of each face.
    pub fn rosy(&self) -> Vec<Complex> {
        self.angles.iter().map(|&t| angle_rosy(t as f64)).collect()
    }
}

/// The edges the field is hard-aligned to: the structure lines (`lines`, one bool per
/// topology edge) plus every open-boundary and non-manifold edge.
pub fn constrained_edges(topo: &Topology, lines: &[bool]) -> Vec<bool> {
    (0..topo.edge_count())
        .map(|e| lines.get(e).copied().unwrap_or(false) || topo.edge_kind(e) != EdgeKind::Manifold)
        .collect()
}

/// Solves the smooth cross-field of `mesh` (module doc: Knöppel et al. 2013 with hard
/// alignment to `lines` and boundaries, an optional soft target and curvature term).
/// `lines` has one bool per edge of `topo`. Errors on mismatched sizes or invalid weights;
/// degenerate faces, holes, non-manifold edges and several components are all fine.
pub fn solve_field(
    mesh: &TriMesh,
    topo: &Topology,
    lines: &[bool],
    options: &FieldOptions,
) -> Result<CrossField> {
    let nf = mesh.triangle_count();
    validate(mesh, topo, lines, options)?;
    let frames = frames(mesh);
    let trans = transports(mesh, topo, &frames);
    let constrained = constrained_edges(topo, lines);

    // Hard constraints: the longest constrained edge of each face.
    let mut fixed: Vec<Option<Complex>> = vec![None; nf];
    for (f, fe) in topo.face_edges.iter().enumerate() {
        let mut best: Option<(f64, u32, Complex)> = None;
        for &e in fe {
            if !constrained[e as usize] {
                continue;
            }
            let [a, b] = topo.edges[e as usize];
            let d = (mesh.positions[b as usize] - mesh.positions[a as usize]).as_dvec3();
            let Some(u) = frames[f].to_local(d).normalized(0.0) else {
                continue;
            };
            let len = d.length();
            if best.is_none_or(|(l, id, _)| len > l || (len == l && e < id)) {
                let u2 = u * u;
                best = Some((len, e, u2 * u2));
            }
        }
        fixed[f] = best.map(|(_, _, z)| z);
    }

    // Soft targets, accumulated as diagonal weight and right-hand side.
    let mut target_diag = vec![0.0f64; nf];
    let mut target_rhs = vec![Complex::ZERO; nf];
    let mean_area = (mesh.area() / nf.max(1) as f64).max(f64::MIN_POSITIVE);
    let area_ratio = |f: usize| (mesh.face_area(f) / mean_area).clamp(1e-2, 1e2);
    if let Some(target) = &options.target {
        let lambda = options.target_weight as f64;
        for f in 0..nf {
            let (t, confidence) = match target {
                FieldTarget::Polyvector(p) => {
                    let p = Polyvector::from_array(p[f]);
                    match p.try_rosy() {
                        Some(t) => (t, p.confidence()),
                        None => continue,
                    }
                }
                FieldTarget::Angle(a) if a[f].is_finite() => (angle_rosy(a[f] as f64), 1.0),
                FieldTarget::Angle(_) => continue,
                FieldTarget::Rosy(z) => {
                    match Complex::new(z[f][0] as f64, z[f][1] as f64).normalized(0.0) {
                        Some(t) => (t, 1.0),
                        None => continue,
                    }
                }
            };
            let w = lambda * confidence * area_ratio(f);
            target_diag[f] += w;
            target_rhs[f] = target_rhs[f] + t.scale(w);
        }
    }
    let mut fallback = Vec::new();
    if options.curvature_aligned || options.curvature_fallback {
        let diagonal = mesh.aabb().map_or(1.0, |b| b.diagonal() as f64);
        let lambda = options.curvature_weight as f64;
        for (f, ct) in curvature_targets(mesh, &frames, diagonal)
            .iter()
            .enumerate()
        {
            let w = lambda * ct.confidence * area_ratio(f);
            if options.curvature_aligned {
                target_diag[f] += w;
                target_rhs[f] = target_rhs[f] + ct.rosy.scale(w);
            } else {
                fallback.push((w, ct.rosy));
            }
        }
    }

    // Unknowns: the free faces, numbered in face order.
    let mut unknown = vec![u32::MAX; nf];
    let mut free_faces = Vec::new();
    for f in 0..nf {
        if fixed[f].is_none() {
            unknown[f] = free_faces.len() as u32;
            free_faces.push(f);
        }
    }
    let n = free_faces.len();
    let mut z: Vec<Complex> = fixed.iter().map(|x| x.unwrap_or(Complex::ZERO)).collect();
    if n > 0 {
        let x = solve_free(&Problem {
            mesh,
            topo,
            trans: &trans,
            fixed: &fixed,
            unknown: &unknown,
            free_faces: &free_faces,
            target_diag: &target_diag,
            target_rhs: &target_rhs,
            fallback: &fallback,
            options,
        })?;
        for (k, &f) in free_faces.iter().enumerate() {
            z[f] = x[k];
        }
    }
    let angles = z.iter().map(|&w| rosy_angle(w) as f32).collect();
    Ok(CrossField {
        frames,
        angles,
        fixed: fixed.iter().map(Option::is_some).collect(),
    })
}

/// Checks that the inputs agree in size and that the weights are usable.
fn validate(mesh: &TriMesh, topo: &Topology, lines: &[bool], options: &FieldOptions) -> Result<()> {
    let nf = mesh.triangle_count();
    if topo.face_edges.len() != nf {
        return Err(Error::InvalidMesh(format!(
            "topology has {} faces but the mesh has {nf}",
            topo.face_edges.len()
        )));
    }
    if lines.len() != topo.edge_count() {
        return Err(Error::InvalidOption(format!(
            "structure-line mask has {} entries for {} edges",
            lines.len(),
            topo.edge_count()
        )));
    }
    for (name, w) in [
        ("target weight", options.target_weight),
        ("curvature weight", options.curvature_weight),
    ] {
        if !(w.is_finite() && w >= 0.0) {
            return Err(Error::InvalidOption(format!(
                "{name} must be finite and >= 0, got {w}"
            )));
        }
    }
    let len = match &options.target {
        Some(FieldTarget::Polyvector(p)) => p.len(),
        Some(FieldTarget::Angle(a)) => a.len(),
        Some(FieldTarget::Rosy(z)) => z.len(),
        None => nf,
    };
    if len != nf {
        return Err(Error::InvalidOption(format!(
            "cross-field target has {len} entries for {nf} faces"
        )));
    }
    Ok(())
}

/// Dirichlet weight of the dual edge between faces `f` and `g` across an edge of length
/// `len`: primal length over the barycenter distance (the face-based cotan analogue),
/// with the distance floored so degenerate faces cannot blow it up.
fn edge_weight(mesh: &TriMesh, f: usize, g: usize, len: f64, min_dist: f64) -> f64 {
    let d = (mesh.face_center(f) - mesh.face_center(g))
        .as_dvec3()
        .length();
    (len / d.max(min_dist)).clamp(1e-6, 1e6)
}

/// Everything the linear system of the free faces is assembled from.
struct Problem<'a> {
    mesh: &'a TriMesh,
    topo: &'a Topology,
    trans: &'a [Option<super::Transport>],
    /// The hard-constrained z per face.
    fixed: &'a [Option<Complex>],
    /// The unknown index of each face (`u32::MAX` when fixed).
    unknown: &'a [u32],
    free_faces: &'a [usize],
    /// Soft-target weight and weighted target per face.
    target_diag: &'a [f64],
    target_rhs: &'a [Complex],
    /// Curvature (weight, target) per face, used only on islands that have no anchor
    /// (empty when the fallback is off or curvature is already a target).
    fallback: &'a [(f64, Complex)],
    options: &'a FieldOptions,
}

/// Assembles and solves the system for the free faces; returns their z in unknown order.
fn solve_free(p: &Problem) -> Result<Vec<Complex>> {
    let Problem {
        mesh,
        topo,
        trans,
        fixed,
        unknown,
        free_faces,
        target_diag,
        target_rhs,
        fallback,
        options,
    } = *p;
    let n = free_faces.len();
    let mean_len = {
        let total: f64 = topo
            .edges
            .iter()
            .map(|&[a, b]| mesh.positions[a as usize].distance(mesh.positions[b as usize]) as f64)
            .sum();
        total / topo.edge_count().max(1) as f64
    };
    let min_dist = (1e-3 * mean_len).max(f64::MIN_POSITIVE);

    let mut diag = vec![0.0f64; n];
    let mut rhs = vec![Complex::ZERO; n];
    let mut trips: Vec<Triplet<usize, usize, c64>> = Vec::with_capacity(n * 4);
    let mut islands = Islands::new(n);
    // Faces coupled to a fixed face (a line, boundary or non-manifold edge next to them).
    let mut constrained = vec![false; n];
    for (k, &f) in free_faces.iter().enumerate() {
        diag[k] = target_diag[f];
        rhs[k] = target_rhs[f];
    }
    for (e, tr) in trans.iter().enumerate() {
        let Some(tr) = tr else { continue };
        let (f, g) = (tr.f as usize, tr.g as usize);
        let [a, b] = topo.edges[e];
        let len = mesh.positions[a as usize].distance(mesh.positions[b as usize]) as f64;
        let w = edge_weight(mesh, f, g, len, min_dist);
        let r = angle_rosy(tr.angle);
        // Term w |z_g − r z_f|².
        match (unknown[f], unknown[g]) {
            (u32::MAX, u32::MAX) => {}
            (j, u32::MAX) => {
                let j = j as usize;
                diag[j] += w;
                rhs[j] = rhs[j] + (r.conj() * fixed[g].unwrap_or(Complex::ZERO)).scale(w);
                constrained[j] = true;
            }
            (u32::MAX, k) => {
                let k = k as usize;
                diag[k] += w;
                rhs[k] = rhs[k] + (r * fixed[f].unwrap_or(Complex::ZERO)).scale(w);
                constrained[k] = true;
            }
            (j, k) => {
                let (j, k) = (j as usize, k as usize);
                diag[j] += w;
                diag[k] += w;
                islands.union(j, k);
                // A[g][f] = −w r, A[f][g] = conj; store the block below the diagonal.
                let (row, col, c) = if k > j { (k, j, r) } else { (j, k, r.conj()) };
                trips.push(Triplet::new(row, col, c64::new(-w * c.re, -w * c.im)));
            }
        }
    }

    // The curvature fallback on islands without constraints (a closed smooth surface):
    // also where a soft target exists, as a network's prediction can be unsure there and
    // the confident principal directions are then the better guide (a torus of revolution
    // keeps a field without singularities). Islands without any anchor: shift and inverse
    // power iteration.
    let island_of: Vec<usize> = (0..n).map(|k| islands.find(k)).collect();
    let mut island_constrained = vec![false; n];
    for k in 0..n {
        island_constrained[island_of[k]] |= constrained[k];
    }
    let mut island_anchored = island_constrained.clone();
    for (k, &f) in free_faces.iter().enumerate() {
        let curvature = fallback.get(f).copied().unwrap_or((0.0, Complex::ZERO));
        let use_curvature = !island_constrained[island_of[k]] && curvature.0 > 0.0;
        if use_curvature {
            diag[k] += curvature.0;
            rhs[k] = rhs[k] + curvature.1.scale(curvature.0);
        }
        island_anchored[island_of[k]] |= use_curvature || target_diag[f] > 0.0;
    }
    let free_island: Vec<bool> = (0..n).map(|k| !island_anchored[island_of[k]]).collect();
    let mean_diag = diag.iter().sum::<f64>() / n as f64;
    let shift = 1e-8 * mean_diag.max(1e-12);
    for k in 0..n {
        let d = diag[k]
            + if free_island[k] {
                shift
            } else {
                1e-14 * mean_diag
            };
        trips.push(Triplet::new(k, k, c64::new(d, 0.0)));
    }
    let a = SparseColMat::<usize, c64>::try_new_from_triplets(n, n, &trips)
        .map_err(|e| Error::InvalidMesh(format!("cross-field system could not be built: {e:?}")))?;
    drop(trips);
    let llt = a.sp_cholesky(Side::Lower).map_err(|e| {
        Error::InvalidMesh(format!("cross-field system could not be factorized: {e:?}"))
    })?;

    let any_free = free_island.iter().any(|&b| b);
    let mut x: Vec<Complex> = vec![Complex::ZERO; n];
    if any_free {
        let mut rng = Rng::new(0x70_9e_4f);
        for k in 0..n {
            if free_island[k] {
                x[k] = Complex::new(rng.next_f64() - 0.5, rng.next_f64() - 0.5);
            }
        }
        normalize_islands(&mut x, &island_of, &free_island);
    }
    let iterations = if any_free {
        options.power_iterations.max(1)
    } else {
        1
    };
    let mut b = Mat::<c64>::zeros(n, 1);
    for _ in 0..iterations {
        for k in 0..n {
            let v = if free_island[k] { x[k] } else { rhs[k] };
            b[(k, 0)] = c64::new(v.re, v.im);
        }
        llt.solve_in_place(b.as_mut());
        let mut y: Vec<Complex> = (0..n)
            .map(|k| Complex::new(b[(k, 0)].re, b[(k, 0)].im))
            .collect();
        normalize_islands(&mut y, &island_of, &free_island);
        let change = y
            .iter()
            .zip(&x)
            .zip(&free_island)
            .filter(|(_, &fr)| fr)
            .map(|((a, b), _)| (*a - *b).norm_sqr())
            .sum::<f64>();
        x = y;
        if change < 1e-12 * n as f64 {
            break;
        }
    }
    if x.iter().any(|z| !z.is_finite()) {
        return Err(Error::InvalidMesh(
            "cross-field solve produced non-finite values".into(),
        ));
    }
    Ok(x)
}

/// Scales each unanchored island of `x` to unit RMS modulus (anchored entries untouched).
fn normalize_islands(x: &mut [Complex], island_of: &[usize], free_island: &[bool]) {
    let mut sums = vec![(0.0f64, 0usize); x.len()];
    for k in 0..x.len() {
        if free_island[k] {
            let s = &mut sums[island_of[k]];
            s.0 += x[k].norm_sqr();
            s.1 += 1;
        }
    }
    for k in 0..x.len() {
        if free_island[k] {
            let (s, c) = sums[island_of[k]];
            let rms = (s / c as f64).sqrt();
            if rms > 0.0 && rms.is_finite() {
                x[k] = x[k].scale(1.0 / rms);
            }
        }
    }
}

/// Union-find over the unknowns, joined by coupled edges.
struct Islands {
    parent: Vec<usize>,
}

impl Islands {
    fn new(n: usize) -> Islands {
        Islands {
            parent: (0..n).collect(),
        }
    }

    fn find(&mut self, mut x: usize) -> usize {
        while self.parent[x] != x {
            self.parent[x] = self.parent[self.parent[x]];
            x = self.parent[x];
        }
        x
    }

    fn union(&mut self, a: usize, b: usize) {
        let (a, b) = (self.find(a), self.find(b));
        if a != b {
            self.parent[a.max(b)] = a.min(b);
        }
    }
}
