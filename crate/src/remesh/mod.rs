//! The quad remesher (TopGen Section 4.3; issue 4): an Instant Meshes pipeline (Jakob et al.
//! 2015) with structure lines as hard constraints and the cross-field as soft guidance.
//!
//! Per manifold piece of the input ([`pieces`]): refine long edges ([`refine`]), build the
//! multiresolution hierarchy ([`hierarchy`]), smooth the orientation field ([`orientation`],
//! line vertices hold the line tangent, the optional per-face directions pull softly) and
//! the position field at twice the target edge length ([`position`], line vertices keep a
//! lattice line through them, corners are lattice points, optionally with fixed stations
//! along the lines, [`stations`]; the spacing varies by the conformal factor of [`scale`] and,
//! with adaptive density, by the curvature factor of [`adaptive`]; a field without
//! singularities on a closed piece without lines gets a global seamless lattice instead,
//! [`seamless`], solved by a sparse Cholesky factorisation), extract polygons by
//! collapsing vertices that share a lattice point and tracing the rotation system of the
//! remaining unit edges ([`extract`]), merge triangle pairs ([`cleanup`]), split every
//! polygon into quads ([`subdivide`]),
//! project onto the input and the lines and relax ([`project`]). Each piece's result is
//! checked against the contract (boundary loops as the input, manifold, oriented, no
//! degenerate or flipped face, same Euler characteristic, all quads, every input vertex near
//! the output). A result with the lines that keeps the contract but is cluttered with
//! irregular vertices (a twentieth of its quads: short noise-like lines, each end a
//! singularity) is measured against the first try without the lines that keeps the
//! contract, which replaces it only where it has a quarter of the irregular vertices or
//! fewer and is about as close to the input ([`cluttered`], [`nearly_as_close`]); the lines
//! stay hard constraints everywhere else. The first run's layout
//! search explores lattice spacings with few sweeps on the hierarchy levels much finer than
//! the lattice ([`position::Sweeps`]) and solves the chosen layout in full only where a
//! layout could still beat it; a piece whose
//! result fails is run again with full sweeps (and the local position solve where the first
//! run took the seamless lattice), then retried with another seed (a retry whose field
//! set-up repeats an earlier try's reuses its extractions), then without its
//! structure lines on smoothed normals (noise read as creases), unguided and then guided by
//! the field solved without them where the caller gives one ([`Guidance::unlined`]), then
//! without them with adaptive density (smaller quads on thin, curved parts), then on
//! finer lattices (thin parts), and finally replaced by the split of its own triangles into
//! quads, so the output is never broken; before that split, the first failed try at the
//! target density whose only fault is a few flipped quads (at most a hundredth of them) is
//! mended by collapsing them ([`mend`]) where it then keeps the contract; before the split
//! the piece's triangles are brought to the count whose split lands on its share of the
//! target ([`density`]) and adjacent triangles are paired into quads ([`pairing`]: a pair
//! splits into four quads around a regular vertex, a lone triangle into three around a
//! valence-3 one), and thin pieces
//! that passed only on finer lattices give way to that fallback while the total is over
//! the target (the finer retries stop where their result would give way to it whatever
//! the later pieces give). Pieces that cannot come down to their share (their fallback's
//! decimation stops at their lines) leave the other pieces a coarser density
//! ([`rebalance`]), so the total stays within the contract's face count.
//!
//! Everything is deterministic and independent of the thread count: the Gauss-Seidel
//! sweeps run in vertex order, the per-vertex, per-edge and per-face loops of extraction,
//! projection and the checks write one slot each, independent solves (the seamless
//! lattice's coordinates, the two tries of line stations) are separate tasks ([`par`],
//! rayon natively, one thread in wasm), tie-breaks are sorted and nothing depends on hash
//! order.

pub mod adaptive;
pub mod cleanup;
pub mod density;
pub mod extract;
pub mod hierarchy;
pub mod holes;
mod lanes;
pub mod mend;
pub mod multigrid;
pub mod orientation;
pub mod pairing;
pub mod par;
pub mod pieces;
pub mod position;
pub mod project;
pub mod refine;
pub mod scale;
pub mod seamless;
pub mod stations;
pub mod subdivide;
pub mod sweep;

use std::collections::{HashMap, HashSet};

use glam::Vec3;

use crate::error::{Error, Result};
use crate::mesh::{PolyMesh, Topology, TriMesh};
use crate::metrics::{self, Closest};
use extract::{Extracted, Fields, Kind};
use hierarchy::{Constraint, Hierarchy};
use pieces::Piece;

/// Density and behaviour of the remesher (the options users know from Instant Meshes and
/// QuadriFlow).
#[derive(Debug, Clone, PartialEq)]
pub struct RemeshOptions {
    /// Target number of output quads (used when `target_edge_length` is `None`).
    pub target_faces: usize,
    /// Target edge length in input units; overrides `target_faces` when set.
    pub target_edge_length: Option<f32>,
    /// Smaller quads where curvature is high, larger where the surface is flat, at about the
    /// same quad count ([`adaptive`]).
    pub adaptive: bool,
    /// Seed of the random initial orientation.
    pub seed: u64,
    /// Weight of the pull towards the given cross-field, relative to the neighbours.
    pub field_pull: f32,
    /// Gauss-Seidel sweeps per hierarchy level for each field.
    pub smoothing_iterations: usize,
    /// Relaxation rounds after extraction.
    pub relax_iterations: usize,
    /// How often the extracted polygons are split into quads (1 to 5; the lattice is
    /// 2^k times the target edge length). `None` tries 1, 2 and more while the coarsest
    /// lattice keeps 8 cells, and keeps the cleanest whose quad count fits.
    pub subdivisions: Option<u32>,
}

impl Default for RemeshOptions {
    fn default() -> Self {
        RemeshOptions {
            target_faces: 5000,
            target_edge_length: None,
            adaptive: false,
            seed: 0,
            field_pull: 0.5,
            smoothing_iterations: 8,
            relax_iterations: 3,
            subdivisions: None,
        }
    }
}

/// The remesher's result with how each piece was produced.
#[derive(Debug, Clone, Default)]
pub struct Remeshed {
    /// The quad mesh.
    pub mesh: PolyMesh,
    /// Manifold pieces the input was split into.
    pub pieces: usize,
    /// Pieces that needed a retry of the field pipeline.
    pub retried_pieces: usize,
    /// Pieces that fell back to splitting their triangles into quads.
    pub fallback_pieces: usize,
    /// Pieces whose layout with the structure lines gave way to one without them: the
    /// lines' layout kept the contract, but its irregular vertices were cluttered and the
    /// free layout's far fewer, about as close to the input ([`CLUTTER`],
    /// [`LINES_GIVE_WAY`], [`nearly_as_close`]); or the piece's lines held so many quads
    /// that the total could not come near the target, and its fallback ran without them
    /// ([`hold_the_count`]; also counted in `fallback_pieces`); or every try with the lines
    /// failed and a retry without them kept the contract (also counted in
    /// `retried_pieces`).
    pub unlined_pieces: usize,
    /// Tries of the field pipeline over all pieces ([`attempts`], with the free layout that
    /// a cluttered one is measured against): what the retries cost.
    pub field_tries: usize,
    /// The quad count that the density asks for (the target face count, or the area over
    /// the square of the target edge length).
    pub target_faces: f64,
}

/// How far (relative error) the quad count may land from the target: the contract's ±15%.
pub const COUNT_TOLERANCE: f64 = 0.15;

impl Remeshed {
    /// The quad count's relative error against the target (positive when over; 0 without a
    /// target).
    pub fn count_error(&self) -> f64 {
        if self.target_faces > 0.0 {
            self.mesh.face_count() as f64 / self.target_faces - 1.0
        } else {
            0.0
        }
    }

    /// Whether the quad count lands outside [`COUNT_TOLERANCE`] of the target: where small
    /// pieces hold more quads than the target even without their structure lines and with
    /// the other pieces coarser ([`hold_the_count`]; pyvista's ant of 912 triangles in 15
    /// parts at 600 quads).
    pub fn off_target(&self) -> bool {
        self.count_error().abs() > COUNT_TOLERANCE
    }
}

/// The field directions without the structure lines, one per face of the input: the
/// caller's cross-field solved again with only the open boundaries as constraints, made
/// when a piece first needs it ([`Guidance::unlined`]).
pub type UnlinedField<'a> = dyn Fn() -> Option<Vec<Vec3>> + Sync + 'a;

/// The remesher's soft guidance (TopGen Section 4.3: the cross-field guides the lattice).
#[derive(Clone, Copy, Default)]
pub struct Guidance<'a> {
    /// One unit tangent per input face (one direction of the cross), solved with the
    /// structure lines: the orientation field is pulled towards it.
    pub directions: Option<&'a [Vec3]>,
    /// The field solved without the structure lines, for the tries that drop them (noise
    /// read as lines): on the Stanford bunny, whose network lines are the scan's noise,
    /// those tries kept the contract only with it (I 176 against 1,176 for the fallback).
    /// Without it they run unguided.
    pub unlined: Option<&'a UnlinedField<'a>>,
}

/// Remeshes `mesh` into pure quads (TopGen Section 4.3). `line_edges` marks the structure
/// lines per edge of `topo` (open boundaries are always lines); `face_directions` is an
/// optional per-face unit tangent (one direction of the cross) used as soft guidance.
pub fn quadrangulate(
    mesh: &TriMesh,
    topo: &Topology,
    line_edges: &[bool],
    face_directions: Option<&[Vec3]>,
    options: &RemeshOptions,
) -> Result<PolyMesh> {
    quadrangulate_detailed(mesh, topo, line_edges, face_directions, options).map(|r| r.mesh)
}

/// [`quadrangulate`] with per-piece statistics.
pub fn quadrangulate_detailed(
    mesh: &TriMesh,
    topo: &Topology,
    line_edges: &[bool],
    face_directions: Option<&[Vec3]>,
    options: &RemeshOptions,
) -> Result<Remeshed> {
    let guidance = Guidance {
        directions: face_directions,
        unlined: None,
    };
    quadrangulate_guided(mesh, topo, line_edges, guidance, options)
}

/// [`quadrangulate_detailed`] with the [`Guidance`] of a field solved with and without
/// the structure lines.
pub fn quadrangulate_guided(
    mesh: &TriMesh,
    topo: &Topology,
    line_edges: &[bool],
    guidance: Guidance,
    options: &RemeshOptions,
) -> Result<Remeshed> {
    let face_directions = guidance.directions;
    if mesh.triangles.is_empty() {
        return Err(Error::InvalidMesh(
            "the mesh has no triangles to remesh".into(),
        ));
    }
    if line_edges.len() != topo.edge_count() {
        return Err(Error::InvalidOption(format!(
            "line_edges has {} entries but the mesh has {} edges",
            line_edges.len(),
            topo.edge_count()
        )));
    }
    if let Some(d) = face_directions {
        if d.len() != mesh.triangles.len() {
            return Err(Error::InvalidOption(format!(
                "face_directions has {} entries but the mesh has {} faces",
                d.len(),
                mesh.triangles.len()
            )));
        }
    }
    if options
        .subdivisions
        .is_some_and(|k| !(1..=MAX_SPLITS).contains(&k))
    {
        return Err(Error::InvalidOption(
            "subdivisions must be 1 to 5 (or automatic)".into(),
        ));
    }
    let area = mesh.area();
    let edge = match options.target_edge_length {
        Some(l) if l.is_finite() && l > 0.0 => l as f64,
        Some(l) => {
            return Err(Error::InvalidOption(format!(
                "target edge length must be positive, got {l}"
            )))
        }
        None if options.target_faces > 0 => (area / options.target_faces as f64).sqrt(),
        None => {
            return Err(Error::InvalidOption(
                "target face count must be positive".into(),
            ))
        }
    };
    if edge.is_nan() || edge <= 0.0 || !edge.is_finite() {
        return Err(Error::InvalidMesh("the mesh has zero area".into()));
    }
    let parts = pieces::split(mesh, topo, line_edges, face_directions);
    let mut out = Remeshed {
        pieces: parts.len(),
        ..Remeshed::default()
    };
    let target = area / (edge * edge);
    out.target_faces = target;
    let mut whole = Whole::new(mesh, topo);
    whole.unlined = guidance.unlined;
    let results = remesh_pieces(&parts, &whole, &[], edge, target, options);
    let results = hold_the_count(&parts, &whole, results, edge, target, options);
    let mut positions = Vec::new();
    let mut faces: Vec<Vec<u32>> = Vec::new();
    for r in results {
        let q = r.quads;
        match r.outcome {
            Outcome::Direct => {}
            Outcome::Retried => out.retried_pieces += 1,
            Outcome::Fallback => out.fallback_pieces += 1,
            Outcome::Unlined => out.unlined_pieces += 1,
            Outcome::UnlinedFallback => {
                out.fallback_pieces += 1;
                out.unlined_pieces += 1;
            }
            Outcome::UnlinedRetry => {
                out.retried_pieces += 1;
                out.unlined_pieces += 1;
            }
        }
        // Only vertices used by a face are kept (extraction leaves pruned clusters behind).
        let mut index = vec![u32::MAX; q.vertex_count()];
        for f in q.faces() {
            let face: Vec<u32> = f
                .iter()
                .map(|&v| {
                    if index[v as usize] == u32::MAX {
                        index[v as usize] = positions.len() as u32;
                        positions.push(q.positions[v as usize]);
                    }
                    index[v as usize]
                })
                .collect();
            faces.push(face);
        }
    }
    out.field_tries = whole.tries.into_inner();
    out.mesh = PolyMesh::new(positions, &faces)?;
    Ok(out)
}

/// Remeshes every piece of `parts` at the lattice spacing `edge` (target density), except
/// those whose result `kept` already holds, then keeps the total count near `target`
/// ([`keep_the_count`]). Each piece gets the room the earlier pieces leave under the count
/// allowance.
fn remesh_pieces(
    parts: &[Piece],
    whole: &Whole,
    kept: &[Option<PieceQuads>],
    edge: f64,
    target: f64,
    options: &RemeshOptions,
) -> Vec<PieceQuads> {
    // A piece needs the earlier pieces' results only for its finer retries: the pieces run
    // side by side until then ([`par::in_order`]).
    let mut results = par::in_order(parts.len(), |k, earlier| match kept.get(k) {
        Some(Some(r)) => r.clone(),
        _ => {
            let room = || {
                earlier.wait(|done| {
                    (1.0 + COUNT_SLACK) * target - done.map(PieceQuads::floor).sum::<usize>() as f64
                })
            };
            remesh_piece(&parts[k], whole, edge as f32, &room, options)
        }
    });
    keep_the_count(&mut results, target);
    results
}

/// Most a rebalance may coarsen the other pieces' density: a quarter of their quads.
const LEAST_REBALANCE: f64 = 0.25;

/// Where the pieces' total quad count is more than [`COUNT_SLACK`] over `target` because
/// some pieces cannot come down to their share (a leg whose structure lines the
/// decimation of the fallback cannot pass: pyvista's ant at 2,000 quads had two pieces of
/// 218 quads with shares of 42), remeshes the other pieces at the coarser density that
/// brings the total back to the target, and returns that result when its total is nearer
/// the target. The lines keep their quads; the contract bounds the total count.
fn rebalance(
    parts: &[Piece],
    whole: &Whole,
    results: &[PieceQuads],
    edge: f64,
    target: f64,
    options: &RemeshOptions,
) -> Option<Vec<PieceQuads>> {
    let total = |rs: &[PieceQuads]| rs.iter().map(|r| r.quads.face_count()).sum::<usize>() as f64;
    let before = total(results);
    if before <= (1.0 + COUNT_SLACK) * target {
        return None;
    }
    let over = |(piece, r): (&Piece, &PieceQuads)| {
        r.quads.face_count() as f64 > (1.0 + COUNT_SLACK) * piece.mesh.area() / (edge * edge)
    };
    let kept: Vec<Option<PieceQuads>> = parts
        .iter()
        .zip(results.iter())
        .map(|pr| over(pr).then(|| pr.1.clone()))
        .collect();
    let stuck: f64 = kept
        .iter()
        .flatten()
        .map(|r| r.quads.face_count() as f64)
        .sum();
    let others = before - stuck;
    if others <= 0.0 {
        return None;
    }
    // The share of their quads that the other pieces may keep.
    let ratio = (target - stuck) / others;
    if ratio >= 1.0 {
        return None;
    }
    let coarser = edge / ratio.max(LEAST_REBALANCE).sqrt();
    let after = remesh_pieces(parts, whole, &kept, coarser, target, options);
    ((total(&after) - target).abs() < (before - target).abs()).then_some(after)
}

/// Relative changes of the chosen layout's lattice spacing that the layout search also
/// explores ([`field_quads`]), nearest first. Steps of 1%: the lattice closes at some
/// spacings and not at their neighbours (the comparison's icosphere at 5,000 quads: 8
/// defects at 3% under the fitted spacing, 10 at 1% and 2%, and 8 at 4% only with 12.6%
/// more quads than the target, out of the band). Up to 6%: at 4% the capped cylinder of the
/// comparison at 10,000 quads kept 15 irregular vertices (CD 0.007) where a 6% step gives
/// 14 (CD 0.001).
const NUDGES: [f32; 12] = [
    -0.01, 0.01, -0.02, 0.02, -0.03, 0.03, -0.04, 0.04, -0.05, 0.05, -0.06, 0.06,
];

/// Most quad splits of the automatic choice (the lattice is then 2^5 times the edge length).
const MAX_SPLITS: u32 = 5;

/// Fewest extracted cells for a choice with more than two splits (a sphere's cube-like
/// layout has 6).
const MIN_CELLS: f64 = 8.0;

/// Most normal turn (radians) across one cell of the coarsest lattice, at the curvature of
/// the most curved tenth of the surface: a torus tube of radius r gets cells of at most
/// 1.25 r (five around it; four broke the contract on a 100K-triangle torus).
const MAX_BEND: f32 = 1.25;

/// The hierarchy level whose averaged normals measure the curvature (about eight input
/// vertices each, so that noise does not count as curvature).
const BENDING_LEVEL: usize = 3;

/// The curvature (normal turn per length) that nine tenths of the edges of a hierarchy
/// level stay under; creases and corners, a small share of the edges, do not count.
fn bending(level: &hierarchy::Level) -> f32 {
    let mut k: Vec<f32> = Vec::new();
    for a in 0..level.len() {
        for &b in level.neighbours(a) {
            let b = b as usize;
            if a < b {
                let len = level.p[a].distance(level.p[b]);
                if len > 0.0 {
                    k.push(level.n[a].dot(level.n[b]).clamp(-1.0, 1.0).acos() / len);
                }
            }
        }
    }
    if k.is_empty() {
        return 0.0;
    }
    let i = (k.len() * 9 / 10).min(k.len() - 1);
    *k.select_nth_unstable_by(i, f32::total_cmp).1
}

/// How a piece's quads were made.
#[derive(Clone, Copy)]
enum Outcome {
    Direct,
    Retried,
    Fallback,
    /// By the first try without the structure lines, in place of a layout with them that
    /// kept the contract ([`Remeshed::unlined_pieces`]).
    Unlined,
    /// By the fallback without the structure lines ([`PieceQuads::unlined`]).
    UnlinedFallback,
    /// By a retry without the structure lines, every try with them having failed.
    UnlinedRetry,
}

/// One piece's quads, how they were made, and the fewer quads it could give way to, should
/// the total need it.
#[derive(Clone)]
struct PieceQuads {
    quads: PolyMesh,
    outcome: Outcome,
    /// For a piece that kept the contract only on a finer lattice, with far more quads than
    /// its share of the target: the fallback at its share ([`density`]).
    at_density: Option<PolyMesh>,
    /// For a piece whose fallback with its structure lines, or whose layout ([`FAR_OVER`]),
    /// stays far over its share: the fallback at its share without the lines
    /// ([`without_lines`]), where that has fewer quads. The decimation
    /// moves line vertices only along their lines and never moves a line's corners, so a
    /// thin part whose every other edge is a line keeps several times its share (pyvista's
    /// ant's legs: 24 of a leg's 45 vertices are line corners).
    unlined: Option<PolyMesh>,
}

impl PieceQuads {
    /// The fewest quads this piece can end with ([`keep_the_count`] may replace its result
    /// by its fallback at the target density).
    fn floor(&self) -> usize {
        let n = self.quads.face_count();
        self.at_density
            .as_ref()
            .map_or(n, |d| d.face_count().min(n))
    }
}

/// How far over the target the total quad count may be before thin pieces remeshed on finer
/// lattices give way to their fallback at the target density (the contract allows 15%).
const COUNT_SLACK: f64 = 0.1;

/// How many times its share of the quads a piece that kept the contract must have before
/// its fallback without the lines is made, should the total need it ([`PieceQuads::unlined`]):
/// the layout search holds the count within [`COUNT_BAND`] where the lines let it, and the
/// generated spheres whose every edge is a line kept 30 times their share.
const FAR_OVER: f64 = 2.0;

/// Replaces, largest saving first, the results of pieces that have a fallback at the target
/// density ([`PieceQuads::at_density`]) while the total quad count is more than
/// [`COUNT_SLACK`] over `target`: a thin part (an insect's antenna) keeps the contract only
/// on lattices much finer than the target spacing, whose quad count can be many times its
/// share; where the total allows it, the field-aligned result stays.
fn keep_the_count(results: &mut [PieceQuads], target: f64) {
    give_way(results, target, |r| &mut r.at_density, Outcome::Fallback);
}

/// Replaces, largest saving first, results by the alternative that `alternative` points at
/// (taken out of the piece) while the total quad count is more than [`COUNT_SLACK`] over
/// `target`; a replaced piece's outcome becomes `outcome`.
fn give_way(
    results: &mut [PieceQuads],
    target: f64,
    alternative: fn(&mut PieceQuads) -> &mut Option<PolyMesh>,
    outcome: Outcome,
) {
    let mut total: usize = results.iter().map(|r| r.quads.face_count()).sum();
    while total as f64 > (1.0 + COUNT_SLACK) * target {
        let saving = |r: &mut PieceQuads| {
            let n = r.quads.face_count();
            alternative(r)
                .as_ref()
                .map_or(0, |d| n.saturating_sub(d.face_count()))
        };
        let Some((k, s)) = results
            .iter_mut()
            .enumerate()
            .map(|(k, r)| (k, saving(r)))
            .filter(|&(_, s)| s > 0)
            .max_by_key(|&(k, s)| (s, std::cmp::Reverse(k)))
        else {
            break;
        };
        let r = &mut results[k];
        if let Some(d) = alternative(r).take() {
            r.quads = d;
            r.outcome = outcome;
            total -= s;
        }
    }
}

/// The pieces' results with the total quad count held near `target`: where it is more
/// than [`COUNT_SLACK`] over, the other pieces coarser ([`rebalance`]); where that still
/// leaves it outside the contract ([`COUNT_TOLERANCE`]: small pieces whose structure lines
/// hold many times their share), those pieces' fallbacks without their lines
/// ([`PieceQuads::unlined`], largest saving first, until the total is within
/// [`COUNT_SLACK`]), then the other pieces coarser again. Of these, the result whose total
/// is nearest the target.
fn hold_the_count(
    parts: &[Piece],
    whole: &Whole,
    results: Vec<PieceQuads>,
    edge: f64,
    target: f64,
    options: &RemeshOptions,
) -> Vec<PieceQuads> {
    let total = |rs: &[PieceQuads]| rs.iter().map(|r| r.quads.face_count()).sum::<usize>() as f64;
    let rebalanced = rebalance(parts, whole, &results, edge, target, options);
    if total(rebalanced.as_deref().unwrap_or(&results)) <= (1.0 + COUNT_TOLERANCE) * target {
        return rebalanced.unwrap_or(results);
    }
    let lined = rebalanced.unwrap_or_else(|| results.clone());
    let mut unlined = results;
    give_way(
        &mut unlined,
        target,
        |r| &mut r.unlined,
        Outcome::UnlinedFallback,
    );
    let mut candidates = vec![lined];
    if let Some(rebalanced) = rebalance(parts, whole, &unlined, edge, target, options) {
        candidates.push(rebalanced);
    }
    candidates.push(unlined);
    candidates
        .into_iter()
        .min_by(|a, b| {
            (total(a) - target)
                .abs()
                .total_cmp(&(total(b) - target).abs())
        })
        .unwrap_or_default()
}

/// Vertex constraints from the line edges: two line edges meeting almost straight make a
/// line vertex, anything else on a line (ends, junctions, corners sharper than 45 degrees)
/// a corner.
fn constraints(m: &TriMesh, lines: &HashSet<[u32; 2]>, normals: &[Vec3]) -> Vec<Constraint> {
    let mut nbrs: Vec<Vec<u32>> = vec![Vec::new(); m.vertex_count()];
    let mut sorted: Vec<&[u32; 2]> = lines.iter().collect();
    sorted.sort_unstable();
    for &[a, b] in sorted {
        nbrs[a as usize].push(b);
        nbrs[b as usize].push(a);
    }
    (0..m.vertex_count())
        .map(|v| match nbrs[v][..] {
            [] => Constraint::Free,
            [a, b] => {
                let p = m.positions[v];
                let e1 = (m.positions[a as usize] - p).normalize_or_zero();
                let e2 = (m.positions[b as usize] - p).normalize_or_zero();
                if e1.dot(e2) > -std::f32::consts::FRAC_1_SQRT_2 {
                    Constraint::Corner
                } else {
                    Constraint::Line(orientation::tangent(e1 - e2, normals[v]))
                }
            }
            _ => Constraint::Corner,
        })
        .collect()
}

/// Euler characteristic V - E + F of a polygon mesh (vertices used by faces only).
fn poly_euler(m: &PolyMesh) -> i64 {
    let mut used = vec![false; m.vertex_count()];
    for f in m.faces() {
        for &v in f {
            used[v as usize] = true;
        }
    }
    used.iter().filter(|u| **u).count() as i64 - m.edges().len() as i64 + m.face_count() as i64
}

/// Euler characteristic of an extracted polygon mesh (vertices used by faces only).
fn extracted_euler(e: &Extracted) -> i64 {
    let mut used = vec![false; e.positions.len()];
    let mut edges: Vec<[u32; 2]> = Vec::new();
    for f in &e.faces {
        for (i, &v) in f.iter().enumerate() {
            used[v as usize] = true;
            let w = f[(i + 1) % f.len()];
            edges.push([v.min(w), v.max(w)]);
        }
    }
    edges.sort_unstable();
    edges.dedup();
    used.iter().filter(|u| **u).count() as i64 - edges.len() as i64 + e.faces.len() as i64
}

/// Euler characteristic of a triangle mesh.
fn tri_euler(m: &TriMesh, topo: &Topology) -> i64 {
    let mut used = vec![false; m.vertex_count()];
    for t in &m.triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    used.iter().filter(|u| **u).count() as i64 - topo.edge_count() as i64
        + m.triangle_count() as i64
}

/// The whole input mesh that the pieces were cut from, with its topology and nearest-point
/// queries: a piece's result is also judged against all of it ([`acceptable`]), as
/// `topgen eval` judges the assembled output.
struct Whole<'a> {
    mesh: &'a TriMesh,
    topo: &'a Topology,
    closest: Closest,
    /// Tries of the field pipeline so far, over all pieces and rounds
    /// ([`Remeshed::field_tries`]).
    tries: std::sync::atomic::AtomicUsize,
    /// The field without the lines ([`Guidance::unlined`]) and, once asked for, its
    /// directions.
    unlined: Option<&'a UnlinedField<'a>>,
    unlined_directions: std::sync::OnceLock<Option<Vec<Vec3>>>,
}

impl<'a> Whole<'a> {
    /// The input `mesh` with its topology `topo`.
    fn new(mesh: &'a TriMesh, topo: &'a Topology) -> Whole<'a> {
        Whole {
            mesh,
            topo,
            closest: Closest::new(mesh),
            tries: Default::default(),
            unlined: None,
            unlined_directions: Default::default(),
        }
    }

    /// The directions of the field without the lines on the triangles of `piece`, solved
    /// when first asked for; `None` without that field (or where its solve failed).
    fn unlined_on(&self, piece: &Piece) -> Option<Vec<Vec3>> {
        let field = self.unlined?;
        let d = self.unlined_directions.get_or_init(field).as_ref()?;
        Some(
            piece
                .source_faces
                .iter()
                .map(|&f| d.get(f as usize).copied().unwrap_or(Vec3::ZERO))
                .collect(),
        )
    }
}

/// Whether `out` keeps the contract for `piece` (topology `topo`, `closest` built on it) of
/// `whole`: all quads, no corruption, no face flipped against the whole input either
/// (pieces of one component meet at pinched vertices, where a face of one can lie nearest
/// to the other's triangles: pyvista's ant), the same Euler characteristic, and every input
/// vertex within `reach` of the output ([`uncovered`]).
fn acceptable(
    piece: &TriMesh,
    topo: &Topology,
    closest: &Closest,
    out: &PolyMesh,
    reach: f32,
    whole: &Whole,
) -> bool {
    out.face_count() > 0
        && out.quad_count() == out.face_count()
        && !metrics::corruption_in(piece, topo, out, closest).is_corrupted()
        && poly_euler(out) == tri_euler(piece, topo)
        && uncovered(piece, out) <= reach
        // A piece that is the whole input has just been judged against it.
        && (piece == whole.mesh
            || metrics::flipped_faces(whole.mesh, whole.topo, out, &whole.closest) == 0)
}

/// Share of a field layout's quads that [`mended`] collapses where they are flipped: a few
/// folds over thin rims and tips (the cow's graded layouts, [`attempts`]: 23 of 4,640 quads
/// at its two horns and the root of its tail at 5,000 quads, 43 of 9,688 at 10,000); a
/// layout with more has folded over a whole part. At least [`MENDED_FLIPS`].
const MENDED_SHARE: f64 = 0.01;

/// Fewest flipped quads that [`mended`] collapses, whatever the layout's size (the
/// Stanford bunny's ears at 2,000 quads: 2).
const MENDED_FLIPS: usize = 8;

/// `out` with its flipped quads collapsed ([`mend::collapse_flipped`]) where flipped quads
/// are all that keeps it from the contract for `piece` ([`acceptable`]'s other checks pass:
/// all quads, one output boundary loop per input one, the same Euler characteristic, every
/// input vertex within `reach`) and they are at most [`MENDED_SHARE`] of its quads (at
/// least [`MENDED_FLIPS`]); `None` elsewhere.
/// The caller checks the whole contract again.
fn mended(
    out: &PolyMesh,
    piece: &Piece,
    topo: &Topology,
    closest: &Closest,
    reach: f32,
    whole: &Whole,
) -> Option<PolyMesh> {
    let m = &piece.mesh;
    let mut topology = metrics::topology_corruption(out);
    topology.input_boundary_loops = metrics::tri_boundary_loops(m, topo);
    let sound = out.quad_count() == out.face_count()
        && !topology.is_corrupted()
        && poly_euler(out) == tri_euler(m, topo);
    if !sound {
        return None;
    }
    let marked = flipped_quads(out, m, topo, closest, whole);
    let flips = marked.iter().filter(|f| **f).count();
    let most = MENDED_FLIPS.max((MENDED_SHARE * out.face_count() as f64) as usize);
    if !(1..=most).contains(&flips) || uncovered(m, out) > reach {
        return None;
    }
    mend::collapse_flipped(out, marked, closest, |q| {
        flipped_quads(q, m, topo, closest, whole)
    })
}

/// The largest distance from a vertex of `piece` to the quad mesh `out`. A lattice too
/// coarse for a thin part (an insect's leg) can extract a closed, clean surface that covers
/// only part of it; the topological checks cannot see that the rest vanished.
fn uncovered(piece: &TriMesh, out: &PolyMesh) -> f32 {
    let triangles: Vec<[u32; 3]> = out
        .faces()
        .flat_map(|f| (1..f.len() - 1).map(move |i| [f[0], f[i], f[i + 1]]))
        .collect();
    let surface = Closest::new(&TriMesh {
        positions: out.positions.clone(),
        triangles,
    });
    par::map(piece.vertex_count(), |v| {
        surface
            .query(piece.positions[v])
            .map_or(f32::INFINITY, |h| h.distance_squared)
    })
    .into_iter()
    .fold(0.0f32, f32::max)
    .sqrt()
}

/// The structure lines of a mesh as degenerate triangles, for nearest-point queries.
fn line_closest(positions: &[Vec3], lines: &HashSet<[u32; 2]>) -> Option<Closest> {
    if lines.is_empty() {
        return None;
    }
    let mut l: Vec<[u32; 2]> = lines.iter().copied().collect();
    l.sort_unstable();
    let tri = TriMesh {
        positions: positions.to_vec(),
        triangles: l.iter().map(|&[a, b]| [a, b, b]).collect(),
    };
    Some(Closest::new(&tri))
}

/// The piece with only its boundary edges (open boundaries and the cuts of non-manifold
/// edges) as lines and no guidance (the guided tries add the field without the lines,
/// [`Whole::unlined_on`]), solved on smoothed normals ([`smooth_normals`]): the
/// lattice is free where the structure lines could not be honoured. Noise read as creases
/// (a scan a quarter of whose edges pass the dihedral threshold) and low-poly meshes whose
/// every other edge is sharp leave line networks too dense for any lattice; without them the
/// field pipeline still meets the contract. `None` when the piece has no other lines and no
/// guidance (the retry would repeat an earlier one).
fn without_lines(piece: &Piece, topo: &Topology) -> Option<Piece> {
    let boundary: HashSet<[u32; 2]> = (0..topo.edge_count())
        .filter(|&e| topo.edge_faces(e).len() == 1)
        .map(|e| {
            let [a, b] = topo.edges[e];
            [a.min(b), a.max(b)]
        })
        .collect();
    let lines: HashSet<[u32; 2]> = piece.lines.intersection(&boundary).copied().collect();
    (lines.len() < piece.lines.len() || piece.directions.is_some()).then(|| Piece {
        mesh: piece.mesh.clone(),
        lines,
        directions: None,
        source_faces: piece.source_faces.clone(),
    })
}

/// The longest edge of the refined mesh that the fields are solved on, in lattice
/// spacings. Half (Instant Meshes' bound) was tried on the 14 comparison meshes at 5,000
/// quads (2026-12-13): the median remesh time went from 0.49 s to 0.39 s (0.30 s without
/// [`follows_lines`]' coverage), but the layouts of the coarser lattices lost line points:
/// the capped cylinder's rims came out chamfered (CD 0.002 → 0.059) or, where the search
/// must follow them, had I 19 instead of 8. So it stays at 0.4.
const REFINE: f32 = 0.4;

/// Rounds of one-ring averaging of the normals for a piece without its lines.
const NORMAL_ROUNDS: usize = 4;

/// Vertex normals averaged with their neighbours' over [`NORMAL_ROUNDS`] rounds: about 1.6
/// lattice spacings on the refined mesh (edges of at most [`REFINE`] spacings). On noise the
/// facet normals turn by tens of degrees from one vertex to the next; the orientation and
/// position fields and the extraction's rotation order then follow the noise and fold.
fn smooth_normals(normals: &[Vec3], edges: &[[u32; 2]]) -> Vec<Vec3> {
    let mut n = normals.to_vec();
    for _ in 0..NORMAL_ROUNDS {
        let mut acc = n.clone();
        for &[a, b] in edges {
            acc[a as usize] += n[b as usize];
            acc[b as usize] += n[a as usize];
        }
        n = acc
            .into_iter()
            .zip(normals)
            .map(|(s, &fallback)| {
                let s = s.normalize_or_zero();
                if s == Vec3::ZERO {
                    fallback
                } else {
                    s
                }
            })
            .collect();
    }
    n
}

/// Whether a try keeps the piece's structure lines, or drops them ([`without_lines`]) with
/// no guidance, guided by the field without them ([`Guidance::unlined`]), or guided by that
/// field where the caller gave it and unguided elsewhere.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Lines {
    Kept,
    Dropped,
    DroppedGuided,
    DroppedGuidedWherever,
}

/// One try of the field pipeline on a piece: its solve, seed offset, forced split count,
/// how often the lattice shrinks by [`SHRINK`] (thin parts), what it does with the
/// structure lines, and whether it grades the quad size by curvature ([`adaptive`]) where
/// the options do not.
struct Attempt {
    sweeps: position::Sweeps,
    seed: u64,
    splits: Option<u32>,
    shrink: i32,
    lines: Lines,
    adaptive: bool,
}

impl Attempt {
    /// Whether the try drops the structure lines.
    fn free(&self) -> bool {
        self.lines != Lines::Kept
    }
}

/// How far, in base lattice spacings, an input vertex may lie from a piece's result: parts
/// that vanished lie much further off (9 to 17 spacings on the legs of pyvista's ant), while
/// a lattice row short of an open boundary is a shortfall of quality, not of the contract
/// (up to 2.3 spacings on an open cylinder at 3,000 quads).
const COVER: f32 = 3.0;

/// Lattice shrink factor per finer retry.
const SHRINK: f32 = 0.65;

/// The finer retries stop when a try's lattice, [`SHRINK`] times finer than the last one's
/// or than the target density's, still leaves an input vertex at least this share of that
/// one's distance from the result (and out of reach): the missing part then lies beyond a
/// neck much thinner than any of these lattices (pyvista's ant: a knee 0.03 wide, 8.1 units
/// of leg beyond it at lattices 0.36 and 0.23; the next, 0.15, cost 5 s per leg and left the
/// same 8.1 units; the legs' tries at the target density left 8.1 to 9.1 units, the first
/// finer one as much). The lattices compared are the tries' own (the target density's
/// spacing times [`SHRINK`] per finer try), whatever split count the layout search chose.
const STALL: f32 = 0.95;

/// The tries of [`remesh_piece`] in order. The first explores the layouts with few sweeps on
/// the levels much finer than the lattice; then full sweeps: other seeds and one and two
/// splits at the same density, the same without the structure lines (unguided), then
/// without them guided by the field without them where the caller gave it, and four finer
/// lattices with the lines (the face count may then exceed the target). The guided tries
/// come after the unguided ones: on a noisy torus at 2,000 quads the guided layout kept
/// the contract with CD 3.58 where the unguided one had 0.26. Their one-split try keeps thin
/// parts that the layout search's coarser layouts lose: the Stanford bunny's ears vanished
/// in every layout of two or more splits (an input vertex 0.23-0.30 units from the result,
/// for a reach of 0.08) and stayed with one. Where the options do not grade the quad size
/// (`adaptive`), the two guided tries are then repeated with adaptive density (unguided
/// where the caller gave no field without the lines, as on the classical path): smaller quads
/// on the thin, curved parts that a uniform lattice loses (pymeshlab's cow at 5,000 quads:
/// its tail and horn tips vanished or folded in every uniform try, the lower legs too in those
/// with the lines; graded, every part stays and 23 flipped quads at the horns and the root of
/// the tail are left, which [`mended`] collapses).
fn attempts(adaptive: bool) -> Vec<Attempt> {
    use position::Sweeps::{Explore, Full};
    use Lines::{Dropped, DroppedGuided, DroppedGuidedWherever, Kept};
    let at = |sweeps, seed, splits, shrink, lines| Attempt {
        sweeps,
        seed,
        splits,
        shrink,
        lines,
        adaptive: false,
    };
    let mut out = vec![
        at(Explore, 0, None, 0, Kept),
        at(Full, 0, None, 0, Kept),
        at(Full, 1, None, 0, Kept),
        at(Full, 2, Some(1), 0, Kept),
        at(Full, 3, Some(2), 0, Kept),
        at(Explore, 0, None, 0, Dropped),
        at(Full, 0, None, 0, Dropped),
        at(Full, 1, None, 0, Dropped),
        at(Explore, 0, None, 0, DroppedGuided),
        at(Full, 2, Some(1), 0, DroppedGuided),
    ];
    if !adaptive {
        out.extend(
            [
                at(Explore, 0, None, 0, DroppedGuidedWherever),
                at(Full, 2, Some(1), 0, DroppedGuidedWherever),
            ]
            .map(|a| Attempt {
                adaptive: true,
                ..a
            }),
        );
    }
    out.extend((1..=4).map(|k| at(Full, 3 + k as u64, None, k, Kept)));
    out
}

/// Share of a piece's quads from which the irregular vertices of a layout with structure
/// lines are cluttered ([`cluttered`]): the network's 1,279 line edges in 234 short
/// polylines on a noisy torus (tests/compare's `noisy-torus`) left 550 irregular vertices in
/// 4,766 quads (11.5%); the pieces of the other comparison meshes that kept the contract
/// with their lines have at most 3.8% (a leg of pyvista's ant, 24 in 624), the clean
/// shapes under 0.6%.
const CLUTTER: f64 = 0.05;

/// Fewest irregular vertices of a cluttered layout: a small piece's few line corners are
/// not clutter (pyvista's airplane has a piece of 40 quads with 11).
const CLUTTER_MIN: usize = 32;

/// How many times more irregular vertices than the free layout's a cluttered layout with
/// the lines must have before the free one replaces it: on the noisy torus the free layout
/// had 23 against 550 (24 times fewer); where real lines cost irregular vertices, the free
/// layouts of the comparison meshes' pieces had at most 2.8 times fewer (11 against 4 on
/// the airplane's small piece, 24 against 10 on the ant's leg), the clean shapes as many.
const LINES_GIVE_WAY: usize = 4;

/// Whether the quads `q` of a layout with structure lines have cluttered irregular
/// vertices: more than [`CLUTTER`] of its quads and at least [`CLUTTER_MIN`].
fn cluttered(q: &PolyMesh) -> bool {
    let i = irregular(q);
    i >= CLUTTER_MIN && i as f64 > CLUTTER * q.face_count() as f64
}

/// Irregular vertices of a piece's quads: valence other than 4 inside, other than 3 on the
/// boundary (the metrics' I, without its allowance for the input's corners).
fn irregular(q: &PolyMesh) -> usize {
    q.valences()
        .iter()
        .filter(|&&(n, b)| n > 0 && n != if b { 3 } else { 4 })
        .count()
}

/// How much farther from the piece (in Chamfer distance) the layout without lines may be
/// than the cluttered one with them ([`nearly_as_close`]): noise moves the distance by about
/// a tenth either way, dropped creases by multiples.
const CD_SLACK: f64 = 1.25;

/// Whether the quads `free` of `piece` are at most [`CD_SLACK`] times as far from it as
/// `lined` (the Chamfer distance of [`metrics::report`]). Dropping real creases cuts their
/// corners (a piece of pyvista's ant at 5,000 quads: 0.187 with its lines, 0.777 without; a
/// piece of 24 triangles of it at 2,000 quads, I 51 with its lines, 10 without, the mesh's
/// CD 0.624 with them, 0.693 without); dropping noise-like lines smooths the noise that
/// they held or moves it a little (the noisy torus: 0.130 with them and 0.107 without, or
/// 0.108 and 0.120, by the lattice).
fn nearly_as_close(piece: &TriMesh, free: &PolyMesh, lined: &PolyMesh) -> bool {
    at_most_as_far(piece, free, lined, CD_SLACK)
}

/// How much farther from the piece (in Chamfer distance) a mended try may be than the
/// fallback it replaces ([`mended`]): it has far fewer irregular vertices and better shaped
/// quads (pymeshlab's 10K bunny at 2,000 quads: CD 1.73 against 0.74, I 108 against 618,
/// SJ 0.92 against 0.55), where the mended pieces of pyvista's airplane, which lost whole
/// parts within the reach of the contract, were 100 to 600,000 times as far.
const MENDED_CD_SLACK: f64 = 3.0;

/// Whether the quads `a` of `piece` are at most `times` times as far from it as `b` (the
/// Chamfer distance of [`metrics::report`]).
fn at_most_as_far(piece: &TriMesh, a: &PolyMesh, b: &PolyMesh, times: f64) -> bool {
    metrics::report(piece, a).chamfer_e5 <= times * metrics::report(piece, b).chamfer_e5
}

/// How much a finer lattice's quad count grows at least from one finer retry to the next,
/// for [`remesh_piece`]'s stop: in theory `1 / SHRINK²` (2.37); from 2.0 to 6.0 on the
/// finer retries of pyvista's airplane and ant.
const GROWTH: f64 = 1.5;

/// Quads of one piece: the field pipeline through [`attempts`] until one result keeps the
/// contract, else the fallback. A result with the structure lines at the target density
/// whose irregular vertices are [`cluttered`] is compared with the first try without them
/// ([`without_lines`]) that keeps the contract, which takes its place where it has at most a
/// [`LINES_GIVE_WAY`]th of its irregular vertices and is [`nearly_as_close`] to the piece
/// ([`Outcome::Unlined`]); only then do the extra tries run. `room` gives how many quads the
/// piece may have before the total is over the count allowance of [`keep_the_count`]
/// whatever the later pieces give (the allowance less the earlier pieces' fewest quads; it
/// waits for the earlier pieces, so it is asked only where it matters, [`par::in_order`]):
/// the finer retries stop where their result, or the next finer one's (at least [`GROWTH`]
/// times as many quads), would give way to the fallback at the target density there
/// (pyvista's airplane solved finer lattices of up to 28,000 quads, 9 s each, for pieces
/// whose share is 960 quads).
fn remesh_piece(
    piece: &Piece,
    whole: &Whole,
    edge: f32,
    room: &dyn Fn() -> f64,
    options: &RemeshOptions,
) -> PieceQuads {
    let topo = Topology::new(&piece.mesh);
    let closest = Closest::new(&piece.mesh);
    let lines = line_closest(&piece.mesh.positions, &piece.lines);
    let free = without_lines(piece, &topo);
    // `free` guided by the field without the lines, made when the first guided try runs
    // (`None` without that field).
    let guided = std::cell::OnceCell::new();
    let free_guided = || {
        guided
            .get_or_init(|| {
                let f = free.as_ref()?;
                Some(Piece {
                    directions: Some(whole.unlined_on(piece)?),
                    ..f.clone()
                })
            })
            .as_ref()
    };
    let free_lines = free
        .as_ref()
        .and_then(|f| line_closest(&f.mesh.positions, &f.lines));
    let diag = piece.mesh.aabb().map_or(0.0, |b| b.diagonal());
    let target = (piece.mesh.area() / (edge as f64 * edge as f64)).max(1.0);
    let base = (2.0 * edge).min(diag * 0.29);
    let area = piece.mesh.area();
    // How far the previous finer lattice left an input vertex from its result.
    let mut last_gap: Option<f32> = None;
    // The failed tries at the target density with whether they dropped the lines, and
    // (measured when a finer try first needs them, the finer tries coming after them all)
    // how far those that left an input vertex out of reach left it.
    let mut failed: Vec<(PolyMesh, bool)> = Vec::new();
    let far = std::cell::OnceCell::<Vec<f32>>::new();
    // What the tries at the target density share, for retries that repeat it.
    let mut memo = Memo::default();
    // The fallback at the piece's share of the target, made once when first needed.
    let dense = std::cell::OnceCell::new();
    let at_target =
        || dense.get_or_init(|| at_density(piece, whole, &topo, &closest, target, COVER * base));
    // The fallback at the piece's share without its structure lines, for a fallback with
    // them of `n` quads far over the share: where it has fewer quads
    // ([`PieceQuads::unlined`]).
    let unlined_at_target = |n: usize| {
        let f = free
            .as_ref()
            .filter(|_| n as f64 > (1.0 + COUNT_SLACK) * target)?;
        at_density(f, whole, &topo, &closest, target, COVER * base).filter(|u| u.face_count() < n)
    };
    // Whether a finer lattice's result with `n` quads would be replaced by the fallback at
    // the target density: it is over the count allowance beside the earlier pieces and
    // over its share ([`PieceQuads::at_density`]), and the fallback saves quads.
    let gives_way = |n: f64| {
        n > room()
            && n > (1.0 + COUNT_SLACK) * target
            && at_target()
                .as_ref()
                .is_some_and(|d| n > d.face_count() as f64)
    };
    // One try of the field pipeline, with its lattice spacing; `global` allows the seamless
    // lattice.
    let mut field_try = |a: &Attempt, global: bool| -> Option<PolyMesh> {
        let (p, l) = match a.lines {
            Lines::Kept => (piece, lines.as_ref()),
            Lines::Dropped => (free.as_ref()?, free_lines.as_ref()),
            Lines::DroppedGuided => (free_guided()?, free_lines.as_ref()),
            Lines::DroppedGuidedWherever => (free_guided().or(free.as_ref())?, free_lines.as_ref()),
        };
        whole
            .tries
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let scale = base * SHRINK.powi(a.shrink);
        let retry = RemeshOptions {
            subdivisions: options.subdivisions.or(a.splits),
            adaptive: options.adaptive || a.adaptive,
            ..options.clone()
        };
        let seed = options.seed.wrapping_add(a.seed);
        let fit = (a.shrink == 0).then_some(target);
        // The finer retries each have their own spacing: their refinement is not kept.
        let reuse = a.shrink == 0;
        field_quads(
            p,
            &closest,
            l,
            scale,
            fit,
            seed,
            a.sweeps,
            global,
            a.free(),
            &retry,
            &mut memo,
            reuse,
        )
    };
    let passes = |q: &PolyMesh| acceptable(&piece.mesh, &topo, &closest, q, COVER * base, whole);
    // A result that keeps the contract, from a try `shrink` steps of [`SHRINK`] finer than
    // the target density, with the fallback at the target density where a finer one is over its share
    // ([`PieceQuads::at_density`]) and the fallback without the lines where it has many
    // times its share ([`PieceQuads::unlined`]).
    let kept = |out: PolyMesh, outcome: Outcome, shrink: i32| {
        let count = out.face_count() as f64;
        let over = count > (1.0 + COUNT_SLACK) * target;
        let at_density = (shrink > 0 && over).then(|| at_target().clone()).flatten();
        // A layout with many times its share holds its quads by its lines (the field
        // pipeline's search keeps the count in its band where it can).
        let unlined = (count > FAR_OVER * target)
            .then(|| {
                let n = at_target()
                    .as_ref()
                    .map_or(usize::MAX, PolyMesh::face_count);
                unlined_at_target(n.min(out.face_count()))
            })
            .flatten();
        PieceQuads {
            quads: out,
            outcome,
            at_density,
            unlined,
        }
    };
    let tries = attempts(options.adaptive);
    for (run, a) in tries.iter().enumerate() {
        let scale = base * SHRINK.powi(a.shrink);
        // Refinement to [`REFINE`] scale must stay bounded (about 2M triangles).
        let refined = area / (((REFINE * scale) as f64).powi(2)) * 2.3;
        if !(scale > 0.0 && scale.is_finite()) || (a.shrink > 0 && refined > 2.0e6) {
            break;
        }
        let Some(out) = field_try(a, run == 0) else {
            continue;
        };
        let count = out.face_count() as f64;
        if passes(&out) {
            if a.shrink > 0 && gives_way(count) {
                break;
            }
            let mut outcome = if run == 0 {
                Outcome::Direct
            } else if a.free() {
                Outcome::UnlinedRetry
            } else {
                Outcome::Retried
            };
            let mut out = out;
            // A layout with the lines whose irregular vertices are cluttered: the first of
            // the tries without them that keeps the contract replaces it where that one is
            // regular by a wide margin and about as close to the input ([`CLUTTER`],
            // [`LINES_GIVE_WAY`], [`nearly_as_close`]).
            if !a.free() && a.shrink == 0 && free.is_some() && cluttered(&out) {
                let lined = irregular(&out);
                let unlined = tries.iter().filter(|t| t.free()).find_map(|t| {
                    field_try(t, false).filter(|f| {
                        acceptable(&piece.mesh, &topo, &closest, f, COVER * base, whole)
                    })
                });
                let better = |f: &PolyMesh| {
                    irregular(f) * LINES_GIVE_WAY <= lined && nearly_as_close(&piece.mesh, f, &out)
                };
                if let Some(f) = unlined.filter(better) {
                    out = f;
                    outcome = Outcome::Unlined;
                }
            }
            return kept(out, outcome, a.shrink);
        }
        if a.shrink == 0 {
            failed.push((out, a.free()));
        } else {
            if gives_way(GROWTH * count) {
                break;
            }
            let gap = uncovered(&piece.mesh, &out);
            let far = || {
                far.get_or_init(|| {
                    failed
                        .iter()
                        .map(|(q, _)| uncovered(&piece.mesh, q))
                        .filter(|&g| g > COVER * base)
                        .collect()
                })
            };
            let stalled = |g: f32| gap >= STALL * g;
            if gap > COVER * base
                && (last_gap.is_some_and(stalled) || far().iter().copied().any(stalled))
            {
                break;
            }
            last_gap = Some(gap);
        }
    }
    let quads = at_target()
        .clone()
        .unwrap_or_else(|| split_triangles(&piece.mesh, &piece.lines, lines.as_ref()));
    // Before the fallback: the first failed try at the target density whose only fault was
    // a few flipped quads, mended ([`mended`]), where it is at most [`MENDED_CD_SLACK`] times
    // as far from the piece as the fallback (the Stanford bunny at 2,000 quads: I 100 and CD
    // 0.99 instead of the fallback's I 615). Mended where it failed, before the later tries,
    // a try took the place of their better layouts: the noisy torus at 5,000 quads had I 213
    // instead of a later try's 23.
    // A try that repeats an earlier one's result (other seeds often give the same layout)
    // is not mended again.
    let mended = failed.iter().enumerate().find_map(|(k, (out, free))| {
        if failed[..k].iter().any(|(earlier, _)| earlier == out) {
            return None;
        }
        mended(out, piece, &topo, &closest, COVER * base, whole)
            .filter(|m| passes(m) && at_most_as_far(&piece.mesh, m, &quads, MENDED_CD_SLACK))
            .map(|m| (m, *free))
    });
    if let Some((out, free)) = mended {
        let outcome = if free {
            Outcome::UnlinedRetry
        } else {
            Outcome::Retried
        };
        return kept(out, outcome, 0);
    }
    let unlined = unlined_at_target(quads.face_count());
    PieceQuads {
        quads,
        outcome: Outcome::Fallback,
        at_density: None,
        unlined,
    }
}

/// Share of a decimated piece's triangles that [`pairing::pair_triangles`] is first
/// assumed to pair, to choose how many triangles the paired fallback decimates to; the
/// measured share corrects it once ([`at_density`]).
const PAIRED_SHARE: f64 = 0.85;

/// Relative error of the paired fallback's quad count under which its first decimation
/// stands.
const PAIRED_SLACK: f64 = 0.1;

/// The fallback at the piece's share `target` of the quad count: its triangles brought to
/// the count ([`density`]) whose split lands near it, adjacent triangles paired into quads
/// ([`pairing`]; a merged pair splits into four quads, a triangle left alone into three),
/// then every face split. Where the paired split breaks the contract ([`acceptable`],
/// `reach`), the triangles are brought to a third of the target and split unpaired; `None`
/// when that leaves them as they are (the count is already about right) or breaks the
/// contract too.
fn at_density(
    piece: &Piece,
    whole: &Whole,
    topo: &Topology,
    closest: &Closest,
    target: f64,
    reach: f32,
) -> Option<PolyMesh> {
    let m = &piece.mesh;
    let mut lines = piece.lines.clone();
    for e in 0..topo.edge_count() {
        if topo.edge_faces(e).len() == 1 {
            let [a, b] = topo.edges[e];
            lines.insert([a.min(b), a.max(b)]);
        }
    }
    let normals = m.vertex_normals();
    let cons = constraints(m, &lines, &normals);
    // A triangle may stand when none of its three quads faces away from the input surface
    // nearest to it, as the contract's flip check judges them ([`metrics::corruption`]).
    let keeps = |t: [Vec3; 3]| {
        let n = (t[1] - t[0]).cross(t[2] - t[0]);
        let c = (t[0] + t[1] + t[2]) / 3.0;
        (0..3).all(|k| {
            let (a, b, p) = (t[(k + 1) % 3], t[(k + 2) % 3], t[k]);
            let centre = (p + (p + a) * 0.5 + c + (p + b) * 0.5) * 0.25;
            closest.query(centre).is_none_or(|h| {
                n.dot(metrics::surface_normal(m, &normals, &h)) >= 0.0
                    || n.dot(m.face_normal(h.face as usize)) >= 0.0
            })
        })
    };
    // The piece brought to `quads / per_triangle` triangles (unchanged within the
    // tolerance of [`density::to_triangle_count`]).
    let decimated = |quads: f64, per_triangle: f64| {
        let triangles = (quads / per_triangle).round().max(1.0) as usize;
        density::to_triangle_count(m, &lines, &cons, triangles, &keeps)
    };
    // The split's new vertices (edge midpoints and face centres) lie on the decimated
    // triangles; they go onto the input surface, and onto its lines where they are line
    // vertices, except the corners of the quads that this flips
    // ([`project::project_unless_flipped`]; the cow at 5,000 quads: CD 5.71 → 0.72).
    let input_lines = line_closest(&m.positions, &lines);
    let targets = project::Targets {
        mesh: m,
        normals: &normals,
        surface: closest,
        lines: input_lines.as_ref(),
    };
    let flipped = |q: &PolyMesh| flipped_quads(q, m, topo, closest, whole);
    // The split of `faces` (triangles of `d` and merged pairs of them), projected or as it
    // is, where it keeps the contract. Where neither does, the merged pairs with a flipped
    // quad are split back into their two triangles and the split is tried again, up to
    // [`UNPAIR_ROUNDS`] times.
    let split = |d: &density::Lined, faces: Vec<Vec<u32>>| {
        let near = line_closest(&d.mesh.positions, &d.lines);
        let mut faces = faces;
        for _ in 0..=UNPAIR_ROUNDS {
            let quads = split_quads(&d.mesh, faces.clone(), &d.lines, near.as_ref());
            let q = quad_mesh(&quads);
            let projected = project::project_unless_flipped(&q, &quads.kinds, &targets, flipped);
            if acceptable(m, topo, closest, &projected, reach, whole) {
                return Some(projected);
            }
            if acceptable(m, topo, closest, &q, reach, whole) {
                return Some(q);
            }
            let flipped = flipped_pairs(&faces, &q, piece, topo, closest, whole);
            if !flipped.contains(&true) {
                return None;
            }
            faces = unpair(&d.mesh.triangles, faces, &flipped);
        }
        None
    };
    let paired = |d: &density::Lined| {
        let faces = pairing::pair_triangles(&d.mesh.positions, &d.mesh.triangles, &d.lines);
        // Quads after the split: four per merged pair, three per triangle left.
        let quads: usize = faces.iter().map(|f| if f.len() == 4 { 4 } else { 3 }).sum();
        let triangles = d.mesh.triangle_count();
        let pairs = triangles - faces.len();
        let share = 2.0 * pairs as f64 / triangles.max(1) as f64;
        (faces, quads as f64, share)
    };
    let with_pairs = || {
        let d = decimated(target, 3.0 - PAIRED_SHARE);
        let (faces, quads, share) = paired(&d);
        if (quads / target - 1.0).abs() <= PAIRED_SLACK {
            return split(&d, faces);
        }
        let d = decimated(target, 3.0 - share);
        let (faces, _, _) = paired(&d);
        split(&d, faces)
    };
    with_pairs().or_else(|| {
        let d = decimated(target, 3.0);
        if d.mesh.triangle_count() == m.triangle_count() {
            return None;
        }
        let faces = d.mesh.triangles.iter().map(|t| t.to_vec()).collect();
        split(&d, faces)
    })
}

/// Rounds of [`at_density`]'s paired split that split merged pairs with a flipped quad back
/// into their triangles: pymeshlab's cow at 5,000 quads had 7 flipped quads (its udder) in
/// the first paired split.
const UNPAIR_ROUNDS: usize = 3;

/// Per face of `faces`, whether it is a merged pair (four corners) of which a quad of its
/// split `q` faces away from the input, judged against the piece (`topo`, `closest`) and
/// against the whole input as [`acceptable`] does. The split gives each face as many
/// quads as it has corners, in order ([`subdivide::subdivide`]).
fn flipped_pairs(
    faces: &[Vec<u32>],
    q: &PolyMesh,
    piece: &Piece,
    topo: &Topology,
    closest: &Closest,
    whole: &Whole,
) -> Vec<bool> {
    let flipped = flipped_quads(q, &piece.mesh, topo, closest, whole);
    let mut first = 0;
    faces
        .iter()
        .map(|f| {
            let quads = first..first + f.len();
            first = quads.end;
            f.len() == 4 && quads.into_iter().any(|k| flipped[k])
        })
        .collect()
}

/// Per face of `q`, whether it faces away from the input: from the piece `piece` (`topo`,
/// `closest`) or from the whole input, the two checks of [`acceptable`].
fn flipped_quads(
    q: &PolyMesh,
    piece: &TriMesh,
    topo: &Topology,
    closest: &Closest,
    whole: &Whole,
) -> Vec<bool> {
    let own = metrics::flipped_face_mask(piece, topo, q, closest);
    let against_whole = metrics::flipped_face_mask(whole.mesh, whole.topo, q, &whole.closest);
    own.iter()
        .zip(against_whole)
        .map(|(a, b)| *a || b)
        .collect()
}

/// `faces` with each merged pair marked in `split_back` replaced by the two of `triangles`
/// it was merged from (the triangle on the corners `a, b, c` of the pair `[a, b, c, d]`
/// tells which diagonal they shared).
fn unpair(triangles: &[[u32; 3]], faces: Vec<Vec<u32>>, split_back: &[bool]) -> Vec<Vec<u32>> {
    let corners = |t: [u32; 3]| {
        let mut t = t;
        t.sort_unstable();
        t
    };
    let present: HashSet<[u32; 3]> = triangles.iter().map(|t| corners(*t)).collect();
    let mut out = Vec::with_capacity(faces.len());
    for (f, back) in faces.into_iter().zip(split_back) {
        if !back {
            out.push(f);
            continue;
        }
        let [a, b, c, d] = [f[0], f[1], f[2], f[3]];
        if present.contains(&corners([a, b, c])) {
            out.push(vec![a, b, c]);
            out.push(vec![a, c, d]);
        } else {
            out.push(vec![a, b, d]);
            out.push(vec![b, c, d]);
        }
    }
    out
}

/// Splits every triangle of `mesh` (structure lines `lines`, nearest points on them
/// `near`) into three quads: always valid for a manifold piece.
fn split_triangles(mesh: &TriMesh, lines: &HashSet<[u32; 2]>, near: Option<&Closest>) -> PolyMesh {
    let faces = mesh.triangles.iter().map(|t| t.to_vec()).collect();
    split_faces(mesh, faces, lines, near)
}

/// Splits every face of `faces` (over the vertices of `mesh`, whose structure lines are
/// `lines`, nearest points on them `near`) into as many quads as it has corners.
fn split_faces(
    mesh: &TriMesh,
    faces: Vec<Vec<u32>>,
    lines: &HashSet<[u32; 2]>,
    near: Option<&Closest>,
) -> PolyMesh {
    quad_mesh(&split_quads(mesh, faces, lines, near))
}

/// The quads of [`split_faces`] with their vertices' kinds: the new vertices (edge
/// midpoints and face centres) come after those of `mesh`.
fn split_quads(
    mesh: &TriMesh,
    faces: Vec<Vec<u32>>,
    lines: &HashSet<[u32; 2]>,
    near: Option<&Closest>,
) -> subdivide::Quads {
    let normals = mesh.vertex_normals();
    let kinds = constraints(mesh, lines, &normals)
        .into_iter()
        .map(|c| match c {
            Constraint::Free => Kind::Free,
            Constraint::Line(_) => Kind::Line,
            Constraint::Corner => Kind::Corner,
        })
        .collect();
    let e = Extracted {
        positions: mesh.positions.clone(),
        normals,
        kinds,
        faces,
    };
    subdivide::subdivide(&e, near)
}

/// `quads` as a polygon mesh.
fn quad_mesh(quads: &subdivide::Quads) -> PolyMesh {
    let faces: Vec<Vec<u32>> = quads.faces.iter().map(|f| f.to_vec()).collect();
    PolyMesh::new(quads.positions.clone(), &faces).unwrap_or_default()
}

/// Irregular faces and vertices of an extracted mesh (non-quads; valences other than 4, or
/// 2 on a boundary line; corners not counted), to compare two extractions.
fn defects(e: &Extracted) -> usize {
    let mut valence = vec![0usize; e.positions.len()];
    for f in &e.faces {
        for &v in f {
            valence[v as usize] += 1;
        }
    }
    e.faces.iter().filter(|f| f.len() != 4).count()
        + valence
            .iter()
            .zip(&e.kinds)
            .filter(|(v, k)| match k {
                Kind::Free => **v > 0 && **v != 4,
                Kind::Line => **v > 0 && **v != 4 && **v != 2,
                Kind::Corner => false,
            })
            .count()
}

/// How far (relative error) a layout's quad count may land from the target and still be
/// chosen for its defects: within the contract's ±15% once the layouts of several pieces
/// add up. At 0.12 the comparison's l-bracket at 5,000 quads took a layout with 3 defects
/// (5,344 quads, I 14) over its 22-cell layout without any (5,632 quads, +12.6%: I 12, its
/// corners only, SJ 1.000); at 0.13 the icosphere at 10,000 quads also takes its cube-like
/// layout (8,704 quads, I 10 → 8) and pv-ant moves by a few irregular vertices (857 → 861 at
/// 5,000); nothing else of the 14 meshes at 2,000, 5,000 and 10,000 quads or of the
/// `singularities` rows changes.
const COUNT_BAND: f64 = 0.13;

/// Whether a quad count `err` (relative error) off the target is within [`COUNT_BAND`].
fn in_band(err: f64) -> bool {
    err <= COUNT_BAND
}

/// Least share of the structure lines' length that an extraction's edges must run along
/// ([`subdivide::along_line`]).
const LINE_SHARE: f64 = 0.85;

/// Whether extraction `e` follows structure lines of total length `length` (`lines`: nearest
/// points on them): its edges that run along them add up to [`LINE_SHARE`] of it. A lattice
/// too coarse for the lines leaves most of their lattice points out (a capped cylinder at
/// four splits kept 3 line vertices on two rims of 5.7 cells each), and one that misses a
/// line point joins its neighbours across the line; the quads then cut across the lines (a
/// capped cylinder's rims came out chamfered, CD 1.9 against 0.13; with the fields on
/// edges of half a spacing, three arcs of its rim of 31° to 57° cut at three splits, CD
/// 0.059 against 0.002).
fn follows_lines(e: &Extracted, length: f64, lines: Option<&Closest>) -> bool {
    if length <= 0.0 {
        return true;
    }
    let mut edges: Vec<[u32; 2]> = e
        .faces
        .iter()
        .flat_map(|f| (0..f.len()).map(move |i| (f[i], f[(i + 1) % f.len()])))
        .map(|(a, b)| [a.min(b), a.max(b)])
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let at = |v: u32| (e.positions[v as usize], e.kinds[v as usize]);
    let along: f64 = edges
        .iter()
        .filter(|&&[a, b]| subdivide::along_line(at(a), at(b), lines))
        .map(|&[a, b]| at(a).0.distance(at(b).0) as f64)
        .sum();
    along >= LINE_SHARE * length
}

/// How the layout search ranks an extraction, lower first: whether its quad count is out
/// of [`COUNT_BAND`], whether it does not [`follows_lines`], and its [`defects`].
type Rank = (bool, bool, usize);

/// An extraction's lattice spacing (bits), whether it has line stations, and its sweeps.
type ExtractionKey = (u32, bool, position::Sweeps);

/// What a try's position solves and extractions depend on besides their [`ExtractionKey`]:
/// the piece with or without its lines (and smoothed normals), the spacing it was refined
/// for, whether the lattice is the seamless one, and the orientation field and spacing
/// factors (bit for bit). The retries of [`attempts`] change the seed, the sweeps and the
/// split count; where the guidance fixes the orientation field whatever the seed and
/// exploring skipped no sweep, a retry has the set-up of an earlier try and its extractions
/// are those (a noisy torus ran the same search four times, 1.4 s each).
struct SetUp {
    free: bool,
    refined: u32,
    seamless: bool,
    q: Vec<u32>,
    factor: Vec<u32>,
    extractions: std::sync::Mutex<HashMap<ExtractionKey, (Extracted, f64)>>,
}

impl SetUp {
    /// Whether `other` has the same inputs (its extractions aside).
    fn same(&self, other: &SetUp) -> bool {
        self.free == other.free
            && self.refined == other.refined
            && self.seamless == other.seamless
            && self.q == other.q
            && self.factor == other.factor
    }
}

/// What the tries of one piece share ([`field_quads`]): the pieces refined per lattice
/// spacing with what is built on them before the lattice, and the extractions per set-up.
#[derive(Default)]
struct Memo {
    refined: Vec<Refined>,
    set_ups: Vec<SetUp>,
}

/// A piece refined for one lattice spacing, with or without its lines and guidance, and what the field
/// pipeline builds on it before the position field: the topology, normals, constraints,
/// hierarchy and guidance, and the orientation fields with their spacing factors by seed.
/// The same for every try at that spacing whatever its sweeps and split count, so the
/// retries at the target density build it once (on pyvista's airplane and ant a third of
/// each try went into it).
struct Refined {
    free: bool,
    guided: bool,
    scale: u32,
    m: TriMesh,
    topo: Topology,
    normals: Vec<Vec3>,
    lines: HashSet<[u32; 2]>,
    cons: Vec<Constraint>,
    boundary: Vec<bool>,
    h: Hierarchy,
    guides: Vec<Vec<Vec3>>,
    euler: i64,
    unconstrained: bool,
    /// Orientation fields so far, with their spacing factors.
    fields: Vec<Oriented>,
}

/// One orientation field of a [`Refined`] piece ([`Refined::field`]).
struct Oriented {
    /// The seed (0 where the seed does not matter) and whether the try asked for adaptive
    /// density.
    key: (u64, bool),
    /// The orientation field per vertex of the refined piece.
    q: Vec<Vec3>,
    /// Its lattice spacing factors per vertex.
    factor: Vec<f32>,
    /// Whether adaptive density grades the factors.
    graded: bool,
}

impl Refined {
    /// `piece` refined to edges of at most [`REFINE`] times `scale`, with its normals
    /// smoothed where `smoothed_normals` ([`smooth_normals`]); `closest` finds the faces
    /// whose directions guide the orientation field.
    fn new(piece: &Piece, closest: &Closest, scale: f32, smoothed_normals: bool) -> Refined {
        let mut positions = piece.mesh.positions.clone();
        let mut triangles = piece.mesh.triangles.clone();
        let mut lines = piece.lines.clone();
        refine::refine(&mut positions, &mut triangles, &mut lines, scale * REFINE);
        let m = TriMesh {
            positions,
            triangles,
        };
        let topo = Topology::new(&m);
        let mut normals = m.vertex_normals();
        if smoothed_normals {
            normals = smooth_normals(&normals, &topo.edges);
        }
        let mut area = vec![0.0f32; m.vertex_count()];
        for (f, t) in m.triangles.iter().enumerate() {
            let a = (m.face_area(f) / 3.0) as f32;
            for &v in t {
                area[v as usize] += a;
            }
        }
        for e in 0..topo.edge_count() {
            if topo.edge_faces(e).len() == 1 {
                lines.insert(topo.edges[e]);
            }
        }
        let cons = constraints(&m, &lines, &normals);
        let mut boundary = vec![false; m.vertex_count()];
        for e in 0..topo.edge_count() {
            if topo.edge_faces(e).len() == 1 {
                for v in topo.edges[e] {
                    boundary[v as usize] = true;
                }
            }
        }
        let guide: Vec<Vec3> = match &piece.directions {
            Some(d) => par::map(m.vertex_count(), |v| {
                let n = normals[v];
                closest
                    .query(m.positions[v])
                    .and_then(|h| d.get(h.face as usize))
                    .map_or(Vec3::ZERO, |g| (*g - n * n.dot(*g)).normalize_or_zero())
            }),
            None => vec![Vec3::ZERO; m.vertex_count()],
        };
        let h = Hierarchy::new(
            m.positions.clone(),
            normals.clone(),
            area,
            cons.clone(),
            &topo.edges,
        );
        let guides = orientation::guidance_levels(&h, &guide);
        let euler = tri_euler(&m, &topo);
        let unconstrained =
            cons.iter().all(|c| *c == Constraint::Free) && !boundary.contains(&true);
        Refined {
            free: smoothed_normals,
            guided: piece.directions.is_some(),
            scale: scale.to_bits(),
            m,
            topo,
            normals,
            lines,
            cons,
            boundary,
            h,
            guides,
            euler,
            unconstrained,
            fields: Vec::new(),
        }
    }

    /// The index in `fields` of the orientation field for `seed` with its spacing factors
    /// (graded where `options` ask for adaptive density), made when first asked for. The
    /// seed only starts the coarsest level's unguided vertices ([`orientation::smooth`]):
    /// where the guidance covers that level, every seed gives the same field.
    fn field(&mut self, seed: u64, options: &RemeshOptions) -> usize {
        let seeded = self.guides.last().is_none_or(|g| g.contains(&Vec3::ZERO));
        let key = (if seeded { seed } else { 0 }, options.adaptive);
        if let Some(k) = self.fields.iter().position(|f| f.key == key) {
            return k;
        }
        let (m, h, normals, cons) = (&self.m, &self.h, &self.normals, &self.cons);
        // Adaptive density changes only the spacing factors: the field of the same seed
        // with the other density is reused.
        let q = match self.fields.iter().find(|f| f.key.0 == key.0) {
            Some(f) => f.q.clone(),
            None => orientation::guided(
                h,
                &self.guides,
                options.field_pull,
                options.smoothing_iterations,
                seed,
                self.unconstrained && self.euler == 0,
                |q| scale::triangle_indices(m, q, normals, cons),
            ),
        };
        let mut factor = scale::lattice_factors(m, h, &q, normals, cons, &self.boundary);
        // Whether adaptive density varies the quad size (by more than a quarter either way).
        let mut graded = false;
        if options.adaptive {
            let density = adaptive::curvature_factors(h, f32::from_bits(self.scale));
            let (lo, hi) = density.iter().fold((f32::INFINITY, 0.0f32), |(lo, hi), f| {
                (lo.min(*f), hi.max(*f))
            });
            graded = hi > 1.25 * lo;
            factor = adaptive::compose(&factor, &density, &h.levels[0].area);
        }
        self.fields.push(Oriented {
            key,
            q,
            factor,
            graded,
        });
        self.fields.len() - 1
    }
}

/// The field pipeline on one piece at lattice `scale`; with a `target` quad count, the scale
/// is adjusted up to three times so that the count lands near it. The layout search solves
/// with `sweeps`, the chosen layout with all of them; `global` allows the seamless lattice
/// ([`seamless`]) where it applies; `smoothed_normals` averages the vertex normals over a
/// few rings first (the retry of a noisy piece without its lines). What the piece's tries
/// share comes from `memo`, and with `reuse` the refined piece is kept there ([`Refined`]).
/// Returns the quads.
#[allow(clippy::too_many_arguments)]
fn field_quads(
    piece: &Piece,
    closest: &Closest,
    lines_closest: Option<&Closest>,
    scale: f32,
    target: Option<f64>,
    seed: u64,
    sweeps: position::Sweeps,
    global: bool,
    smoothed_normals: bool,
    options: &RemeshOptions,
    memo: &mut Memo,
    reuse: bool,
) -> Option<PolyMesh> {
    let same = |r: &Refined| {
        r.scale == scale.to_bits()
            && r.free == smoothed_normals
            && r.guided == piece.directions.is_some()
    };
    let mut own = None;
    let refined = match memo.refined.iter().position(same) {
        Some(k) => &mut memo.refined[k],
        None if reuse => {
            memo.refined
                .push(Refined::new(piece, closest, scale, smoothed_normals));
            memo.refined.last_mut()?
        }
        None => own.insert(Refined::new(piece, closest, scale, smoothed_normals)),
    };
    let field = refined.field(seed, options);
    let refined: &Refined = refined;
    let (m, topo, normals, lines) = (&refined.m, &refined.topo, &refined.normals, &refined.lines);
    let (cons, boundary, h) = (&refined.cons, &refined.boundary, &refined.h);
    let (euler, unconstrained) = (refined.euler, refined.unconstrained);
    let Oriented {
        q, factor, graded, ..
    } = &refined.fields[field];
    let graded = *graded;
    // A field without singularities on a closed piece without lines is integrated globally
    // ([`seamless`]): its lattice then has no position singularities. With adaptive density
    // the spacing is no longer the conformal one, and the retries take the local solve.
    let seamless = if global && !options.adaptive {
        seamless::Parametrisation::new(m, topo, q, normals, factor, cons, boundary)
    } else {
        None
    };
    // The local position solver, set up when first needed: the seamless lattice needs none.
    let solver = std::sync::OnceLock::new();
    let solver = || solver.get_or_init(|| position::Solver::new(h, q, factor));
    // [`position::Solver::effective`]; all sweeps stay all sweeps without the solver.
    let effective = |mode: position::Sweeps, scale: f32| match mode {
        position::Sweeps::Full => position::Sweeps::Full,
        position::Sweeps::Explore => solver().effective(mode, scale),
    };
    // Extractions by lattice spacing, stations and sweeps: the choices of split count can
    // land on the same spacing (the size limit), and each costs a position solve; a retry
    // with the same set-up as an earlier try shares its extractions ([`SetUp`]). The search
    // explores with [`position::Sweeps::Explore`]; the chosen layout is solved in full.
    // A solve's lattice spacing and whether it has line stations.
    type Spacing = (f32, bool);
    let set_up = SetUp {
        free: smoothed_normals,
        refined: scale.to_bits(),
        seamless: seamless.is_some(),
        q: q.iter()
            .flat_map(|v| v.to_array())
            .map(f32::to_bits)
            .collect(),
        factor: factor.iter().map(|f| f.to_bits()).collect(),
        extractions: Default::default(),
    };
    let at = match memo.set_ups.iter().position(|s| s.same(&set_up)) {
        Some(k) => k,
        None => {
            memo.set_ups.push(set_up);
            memo.set_ups.len() - 1
        }
    };
    let cache = &memo.set_ups[at].extractions;
    // A set-up without extractions yet needs the solver for its first probe: made here, on
    // the caller's thread, its parallel loops have every thread (made when the layout
    // search's first two probes start side by side, one thread built it while the other
    // waited for it: 24 ms of the l-bracket's remesh at 5,000 quads on one core).
    if seamless.is_none() && cache.lock().is_ok_and(|c| c.is_empty()) {
        solver();
    }
    let cached = |key: &ExtractionKey| cache.lock().ok().and_then(|c| c.get(key).cloned());
    let stored = |key: &ExtractionKey| cache.lock().is_ok_and(|c| c.contains_key(key));
    // The extraction at lattice `scale` with or without line stations, or `None` where
    // `stop` says, during its solve, that the search no longer needs it (a later layout of
    // a batch that its first has ended: started beside the first, it ran to its end after
    // it; the l-bracket at 5,000 quads waited 27 ms for one). Nothing is stored then.
    let extract_unless = |scale: f32,
                          fix_lines: bool,
                          sweeps: position::Sweeps,
                          stop: &(dyn Fn() -> bool + Sync)|
     -> Option<(Extracted, f64)> {
        let sweeps = effective(sweeps, scale);
        let key: ExtractionKey = (scale.to_bits(), fix_lines, sweeps);
        if let Some(hit) = cached(&key) {
            return Some(hit);
        }
        let fixed = if fix_lines {
            stations::line_stations(&m.positions, cons, lines, scale)
        } else {
            Vec::new()
        };
        let o = match &seamless {
            Some(g) => g.lattice(&m.positions, normals, factor, scale),
            None => solver().smooth(&fixed, scale, options.smoothing_iterations, sweeps, stop)?,
        };
        let fields = Fields {
            p: &m.positions,
            n: normals,
            q,
            o: &o,
            constraint: cons,
            boundary,
            factor,
        };
        let e = extract::extract(&fields, &topo.edges, scale);
        let quads: usize = e.faces.iter().map(|f| f.len()).sum();
        let result = (e, quads as f64);
        if let Ok(mut c) = cache.lock() {
            c.insert(key, result.clone());
        }
        Some(result)
    };
    // [`extract_unless`] to its end.
    let extract_with = |scale: f32, fix_lines: bool, sweeps: position::Sweeps| {
        extract_unless(scale, fix_lines, sweeps, &|| false)
    };
    // The seamless lattice needs no sweeps: nothing to explore.
    let explore = if seamless.is_some() {
        position::Sweeps::Full
    } else {
        sweeps
    };
    let target = target.filter(|t| *t >= 50.0);
    // The structure lines' total length (open boundaries included), for [`follows_lines`];
    // with graded density the spacing varies along them, and the check is left out.
    let line_length: f64 = if graded {
        0.0
    } else {
        lines
            .iter()
            .map(|&[a, b]| m.positions[a as usize].distance(m.positions[b as usize]) as f64)
            .sum()
    };
    // The largest lattice spacing that the curvature allows ([`MAX_BEND`]), and not more than
    // a few cells across the piece; a try's own spacing stays allowed.
    let limit = (m.aabb().map_or(0.0, |b| b.diagonal()) * 0.29)
        .min(MAX_BEND / bending(&h.levels[BENDING_LEVEL.min(h.levels.len() - 1)]));
    let cap = limit.max(scale);
    // The search ends at a layout no other can beat: on a closed surface without lines as
    // few defects as its Euler characteristic allows; elsewhere as few as the orientation
    // field has cones (each a vertex of valence 3 or 5 in any lattice that follows the
    // field: the capped cylinder's 8 on its caps, which no lattice spacing removes). Layouts
    // are taken in order and the first of equal rank wins, so stopping there keeps the
    // layout that the whole search would have chosen unless a later one has fewer defects
    // than the field has cones (none had on the comparison meshes or the generated shapes of
    // the `singularities` example: the same outputs).
    let cones = scale::triangle_indices(m, q, normals, cons)
        .iter()
        .filter(|i| **i != 0)
        .count();
    let least = |e: &Extracted| -> usize {
        if !unconstrained {
            cones
        } else if extracted_euler(e) == euler {
            4 * euler.max(0) as usize
        } else {
            0
        }
    };
    // How the search ranks an extraction whose quad count is `err` off the target: first
    // whether the count is out of its band, then whether it does not follow the lines, then
    // its defects; lower is better.
    let rank = |e: &Extracted, err: f64| -> Rank {
        (
            !in_band(err),
            !follows_lines(e, line_length, lines_closest),
            defects(e),
        )
    };
    // Whether a rank is one that no other layout can beat.
    let unbeatable = |r: &Rank, fewest: usize| !r.0 && !r.1 && r.2 <= fewest;
    // The best extraction for `splits` quad splits, starting at lattice `scale`, with the
    // spacing that fitted the quad count best (it predicts the other split counts'), the
    // relative error of its quad count, the spacing and stations of the extraction (the
    // stations may have moved the spacing) and its `rank`. Among the count fit's probes the
    // best is the one the search would choose (by `rank`, then the count); a probe in the
    // band that follows the lines without defects ends the fit. With `fix`, line stations replace it
    // where they rank better. Where `abandoned` says the search no longer needs the result,
    // the next solve is not started and the result is `None`.
    let best_for = |splits: u32,
                    scale: f32,
                    fix: bool,
                    abandoned: &(dyn Fn() -> bool + Sync)|
     -> Option<(Extracted, f32, f64, Spacing, Rank)> {
        let factor = 4f64.powi(splits as i32 - 1);
        let mut scale = scale;
        // (`rank` and the count error), the probe's spacing and extraction
        let mut best: Option<((Rank, f64), f32, Extracted)> = None;
        let mut fitted: Option<(f64, f32)> = None;
        // The previous probe's quad count: a probe that repeats it ends the fit (the lattice
        // no longer changes with the spacing there; the sample at four splits probed three
        // spacings for the same 72 quads).
        let mut previous: Option<f64> = None;
        for _ in 0..4 {
            if abandoned() {
                return None;
            }
            let (e, quads) = extract_unless(scale, false, explore, abandoned)?;
            let quads = quads * factor;
            if quads == 0.0 {
                return None;
            }
            let Some(target) = target else {
                best = Some(((rank(&e, 0.0), 0.0), scale, e));
                fitted = Some((0.0, scale));
                break;
            };
            let ratio = quads / target;
            let err = (ratio - 1.0).abs();
            if fitted.is_none_or(|(b, _)| err < b) {
                fitted = Some((err, scale));
            }
            let key = (rank(&e, err), err);
            let done = unbeatable(&key.0, 0);
            if best.as_ref().is_none_or(|(b, _, _)| key < *b) {
                best = Some((key, scale, e));
            }
            if done || err < 0.07 || previous == Some(quads) {
                break;
            }
            previous = Some(quads);
            scale *= ratio.sqrt() as f32;
        }
        let ((mut r, mut err), scale, mut e) = best?;
        let fitted = fitted?.1;
        let (mut used, mut stations) = (scale, false);
        // With structure lines: also try fixed lattice stations along the lines, at this
        // spacing and at the nearby spacing that divides the lines into whole steps (when
        // that is another spacing); keep the extraction that ranks best (not needed where no
        // layout can beat it). The two solves are independent: in parallel natively.
        if fix && !lines.is_empty() && !unbeatable(&r, least(&e)) {
            if abandoned() {
                return None;
            }
            let fitted = stations::fit_scale(&m.positions, cons, lines, scale);
            let spacings = if (fitted / scale - 1.0).abs() <= 0.005 {
                vec![scale]
            } else {
                vec![scale, fitted]
            };
            let tries = par::map_each(spacings.len(), |k| {
                extract_unless(spacings[k], true, explore, abandoned)
            });
            for (s, found) in spacings.into_iter().zip(tries) {
                let (f, quads) = found?;
                let quads = quads * factor;
                let f_err = target.map_or(0.0, |t| (quads / t - 1.0).abs());
                let f_rank = rank(&f, f_err);
                if quads > 0.0 && f_rank < r {
                    e = f;
                    r = f_rank;
                    err = f_err;
                    stations = true;
                    used = s;
                }
            }
        }
        cleanup::merge_triangle_pairs(&mut e.faces, e.positions.len());
        let key = rank(&e, err);
        Some((e, fitted, err, (used, stations), key))
    };
    // Extraction at twice the edge length and one split, or (automatic) also at 2^k times
    // and k splits, which roughly halves the defects the rigid lattice leaves on curved parts
    // each time (a sphere becomes a subdivided cube-like layout with its 8 valence-3
    // vertices): among the extractions whose quad count is within 12% of the target, the
    // one with the fewest defects wins, the finer on a tie.
    let choices: Vec<u32> = match options.subdivisions {
        Some(k) => vec![k],
        // k > 2 splits only while the coarsest lattice still has some MIN_CELLS cells, and
        // not where adaptive density grades the quad size: cells of a coarser lattice span
        // several quad sizes, and their splits folded (flipped quads on a 100K-triangle torus
        // and rounded box).
        None => {
            let t = target.unwrap_or(0.0);
            (1..=MAX_SPLITS)
                .filter(|&k| k <= 2 || (!graded && t / 4f64.powi(k as i32) >= MIN_CELLS))
                .collect()
        }
    };
    // (`rank`, splits, extraction, its spacing and stations)
    let mut chosen: Option<(Rank, u32, Extracted, Spacing)> = None;
    let mut fewest = 0;
    let mut chosen_err = 0.0;
    // The spacing that hit the face count for one split predicts the others; given it, the
    // other choices do not depend on each other: they are explored as many at a time as
    // there are threads ([`par::threads`], one in wasm) and taken in order, so that the same
    // one wins on any number of threads (a batch is explored only when a layout no other
    // can beat has not been found yet).
    let mut unit = scale;
    // The first probe's spacing of `splits` splits.
    let first_spacing = |unit: f32, splits: u32| (unit * 2f32.powi(splits as i32 - 1)).min(cap);
    // Whether the first probe of `splits` splits is in the store of extractions already.
    let probed = |unit: f32, splits: u32| {
        let s = first_spacing(unit, splits);
        stored(&(s.to_bits(), false, effective(explore, s)))
    };
    let mut rest = &choices[..];
    'search: while !rest.is_empty() {
        if chosen.as_ref().is_some_and(|c| unbeatable(&c.0, fewest)) {
            break;
        }
        // One layout per thread; a layout whose first probe is in the store (solved beside
        // the one-split layout, below) takes no thread of its own.
        let width = if rest[0] == 1 {
            1
        } else {
            let mut threads = par::threads();
            rest.iter()
                .take_while(|&&k| {
                    let take = threads > 0;
                    if take && !probed(unit, k) {
                        threads -= 1;
                    }
                    take
                })
                .count()
        };
        let (batch, later) = rest.split_at(width.clamp(1, rest.len()));
        rest = later;
        let spacings: Vec<f32> = batch.iter().map(|&k| first_spacing(unit, k)).collect();
        // A spacing at the size limit ends the search once a layout is chosen: not explored.
        let explored = if chosen.is_some() {
            spacings
                .iter()
                .position(|&s| s <= scale * 1.01)
                .unwrap_or(batch.len())
        } else {
            batch.len()
        };
        // Whether the batch's first result ends the search, as the loop below would find:
        // the later ones are then abandoned (natively they run beside it, and a batch waits
        // for its slowest; the sample at 5,000 quads took 30% longer on two threads than on
        // one). The same layout wins either way.
        let before = chosen.as_ref().map(|c| (c.0, fewest));
        let ends = |first: &Option<(Extracted, f32, f64, Spacing, Rank)>| {
            let after = match first {
                Some((e, _, _, _, key)) => match before {
                    Some((k, f)) if *key >= k => Some((k, f)),
                    _ => Some((*key, least(e))),
                },
                None => before,
            };
            after.is_some_and(|(k, f)| unbeatable(&k, f))
                || (after.is_some() && spacings.get(1).is_some_and(|&s| s <= scale * 1.01))
        };
        let ended = std::sync::atomic::AtomicBool::new(false);
        let abandoned = || ended.load(std::sync::atomic::Ordering::Relaxed);
        let run = || {
            par::map_each(explored, |b| {
                if b == 0 {
                    let first = best_for(batch[b], spacings[b], batch[b] != 1, &|| false);
                    if ends(&first) {
                        ended.store(true, std::sync::atomic::Ordering::Relaxed);
                    }
                    first
                } else {
                    best_for(batch[b], spacings[b], batch[b] != 1, &abandoned)
                }
            })
        };
        // Beside the one-split layout, natively, the next layout's first probe at the
        // spacing that the one-split layout predicts where its first probe fits the count
        // (the search's spacings then stay as they are): the next batch then finds it in
        // the store and takes one more layout (the l-bracket at 5,000 quads: its four-split
        // layout ran alone after the two- and three-split ones). The same layouts are
        // solved and taken in the same order, so the result is the same.
        let next = rest
            .first()
            .map(|&k| first_spacing(unit, k))
            .filter(|&s| batch == [1] && s > scale * 1.01);
        let mut found = match next {
            Some(s) => par::alongside(run, || {
                extract_with(s, false, explore);
            }),
            None => run(),
        }
        .into_iter();
        for (&splits, &s) in batch.iter().zip(&spacings) {
            if chosen.as_ref().is_some_and(|c| unbeatable(&c.0, fewest))
                || (chosen.is_some() && s <= scale * 1.01)
            {
                break 'search;
            }
            let Some(next) = found.next() else {
                break 'search;
            };
            if let Some((e, fitted, err, used, key)) = next {
                if splits == 1 {
                    unit = fitted;
                }
                if chosen.as_ref().is_none_or(|c| key < c.0) {
                    fewest = least(&e);
                    chosen_err = err;
                    chosen = Some((key, splits, e, used));
                }
            }
        }
    }
    // The one-split layout's line stations, solved only where that layout is still the
    // chosen one: its solves are the search's dearest (no level is much finer than its
    // lattice, so they run every sweep), and a coarser layout that ranks better than it
    // without them is taken without them (the sample, the l-bracket and the capped cylinder
    // at 5,000 quads: 85-105 ms less each, the same outputs; at 3,000 quads the open
    // cylinder's layout moved from 2,820 to 3,200 quads, I 0 both). Its count fit's probes
    // come from the store of extractions.
    if chosen
        .as_ref()
        .is_some_and(|c| c.1 == 1 && !unbeatable(&c.0, fewest))
    {
        if let Some((e, _, err, used, key)) = best_for(1, scale.min(cap), true, &|| false) {
            fewest = least(&e);
            chosen_err = err;
            chosen = Some((key, 1, e, used));
        }
    }
    // The chosen layout's spacing refined for its defects: the local position solve leaves
    // position singularities where the distances between the field's cones (or line
    // corners) are not whole cells of the lattice, which the count fit alone does not
    // look at; spacings a few percent either side keep the quad count in the band and can
    // close the lattice (a sphere at 6,000 quads: 13 defects at the fitted spacing, the
    // cube-like layout with only its 8 cones 4% off it). Taken in order of distance from
    // the fitted spacing, as many at a time as there are threads, until one has as few
    // defects as no layout can beat; the first with the fewest defects wins (the same on
    // any number of threads); not past the size limit,
    // where the layout is already as coarse as the curvature allows, and only where a look
    // at a spacing is cheap (the lattice much coarser than the finest levels, whose sweeps
    // exploring skips: six full solves of a 100K-triangle torus at one split took 3 s).
    if let (Some(c), Some(t)) = (chosen.as_mut(), target) {
        let (splits, (fitted, stations)) = (c.1, c.3);
        let cheap = effective(explore, fitted) == position::Sweeps::Explore;
        if !c.0 .0 && !c.0 .1 && c.0 .2 > fewest && fitted <= cap && cheap {
            let factor = 4f64.powi(splits as i32 - 1);
            for batch in NUDGES.chunks(par::threads().max(1)) {
                if c.0 .2 <= fewest {
                    break;
                }
                let tries = par::map_each(batch.len(), |k| {
                    let s = fitted * (1.0 + batch[k]);
                    (s, extract_with(s, stations, explore))
                });
                for (s, found) in tries {
                    if c.0 .2 <= fewest {
                        break;
                    }
                    let Some((mut f, quads)) = found else {
                        continue;
                    };
                    let err = (quads * factor / t - 1.0).abs();
                    cleanup::merge_triangle_pairs(&mut f.faces, f.positions.len());
                    let r = rank(&f, err);
                    if r < c.0 {
                        c.0 = r;
                        c.2 = f;
                        c.3 = (s, stations);
                        chosen_err = err;
                    }
                }
            }
        }
    }
    let (rank_chosen, splits, e, (spacing, stations)) = chosen?;
    // The chosen layout solved with all sweeps (the same extraction where exploring has
    // none fewer), unless that moves its quad count further off the target than 7% and
    // than the explored one, or leaves more defects than the explored one (the search chose
    // the layout for its defects); not where no layout can beat the explored one. That
    // solve cost 10-25% of the remesh stage, and where the layout was already unbeatable
    // it left every quad count, irregular vertex count and Chamfer distance of the 14
    // comparison meshes at 5,000 and 10,000 quads as it was; where it was not, it could
    // close the lattice (the unguided noisy sphere of the `singularities` example at 1,500
    // quads: I 12 with it, 16 without).
    let e = if effective(explore, spacing) == position::Sweeps::Explore
        && !unbeatable(&rank_chosen, fewest)
    {
        match extract_with(spacing, stations, position::Sweeps::Full) {
            Some((mut full, quads)) => {
                let err = target.map_or(0.0, |t| {
                    (quads * 4f64.powi(splits as i32 - 1) / t - 1.0).abs()
                });
                cleanup::merge_triangle_pairs(&mut full.faces, full.positions.len());
                if quads > 0.0 && err <= chosen_err.max(0.07) && defects(&full) <= defects(&e) {
                    full
                } else {
                    e
                }
            }
            None => e,
        }
    } else {
        e
    };
    // Holes of the piece smaller than a lattice cell, which the lattice closed ([`holes`]).
    let mut e = e;
    if boundary.contains(&true) {
        holes::reopen(&mut e, m, topo, spacing);
    }
    let input_normals = piece.mesh.vertex_normals();
    let targets = project::Targets {
        mesh: &piece.mesh,
        normals: &input_normals,
        surface: closest,
        lines: lines_closest,
    };
    // Each split's new vertices go onto the surface before the next split: the next
    // midpoints then start near it (and nearest-point queries stay cheap).
    let mut quads = subdivide::subdivide(&e, lines_closest);
    for _ in 1..splits {
        project::project_all(&mut quads.positions, &quads.kinds, &targets);
        let next = Extracted {
            positions: quads.positions,
            normals: Vec::new(),
            kinds: quads.kinds,
            faces: quads.faces.iter().map(|f| f.to_vec()).collect(),
        };
        quads = subdivide::subdivide(&next, lines_closest);
    }
    project::relax(
        &mut quads.positions,
        &quads.kinds,
        &quads.faces,
        &targets,
        options.relax_iterations,
    );
    let faces: Vec<Vec<u32>> = quads.faces.iter().map(|f| f.to_vec()).collect();
    PolyMesh::new(quads.positions, &faces).ok()
}

#[cfg(test)]
mod tests;
