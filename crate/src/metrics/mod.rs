//! Quality metrics and corruption checks of a quad mesh against its input, with the
//! conventions of DESIGN.md ("Metrics", after TopGen Table 1): V, F, quad fraction,
//! I (irregular vertices), CD (Chamfer distance x 1e-5, unit bounding-box diagonal), SJ
//! (scaled Jacobian), Hausdorff distance, and the corruption checks, computed, not eyeballed.

pub mod closest;

use std::collections::HashMap;

use glam::{DVec3, Vec3};
use serde::Serialize;

pub use closest::{Closest, Hit};

use crate::mesh::union_find::{find, union};
use crate::mesh::{PolyMesh, Topology, TriMesh};
use crate::remesh::par;
use crate::rng::Rng;

/// Dihedral angle (radians) from which an input edge counts as sharp for corner detection.
const SHARP: f32 = std::f32::consts::PI / 6.0;

/// Surface samples per mesh for the Chamfer and Hausdorff distances.
const SAMPLES: usize = 20_000;

/// The corruption checks of DESIGN.md: any non-zero count (or a change in the number of
/// boundary loops) is a broken output.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct Corruption {
    /// Edges used by more than two faces.
    pub non_manifold_edges: usize,
    /// Edges used twice in the same direction (inconsistent orientation).
    pub inconsistent_edges: usize,
    /// Vertices whose faces do not form a single fan.
    pub non_manifold_vertices: usize,
    /// Faces with a repeated vertex or (almost) zero area.
    pub degenerate_faces: usize,
    /// Faces whose normal points against the input surface normal (of the input component
    /// the face came from).
    pub flipped_faces: usize,
    /// Boundary loops of the input's manifold pieces ([`tri_boundary_loops`]).
    pub input_boundary_loops: usize,
    /// Boundary loops of the output (holes not in the input when larger).
    pub output_boundary_loops: usize,
    /// Input components (connected by edges) without any output vertex on them.
    pub lost_components: usize,
}

impl Corruption {
    /// Whether any check failed.
    pub fn is_corrupted(&self) -> bool {
        self.non_manifold_edges > 0
            || self.inconsistent_edges > 0
            || self.non_manifold_vertices > 0
            || self.degenerate_faces > 0
            || self.flipped_faces > 0
            || self.input_boundary_loops != self.output_boundary_loops
            || self.lost_components > 0
    }
}

/// The paper's metrics (TopGen Table 1) plus the corruption checks.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct QualityReport {
    /// Output vertices.
    pub vertices: usize,
    /// Output faces.
    pub faces: usize,
    /// Fraction of faces that are quads.
    pub quad_fraction: f64,
    /// Irregular vertices: interior valence != 4 plus boundary valence != 3 (input corners excluded).
    pub irregular: usize,
    /// Chamfer distance x 1e5 (unit bounding-box diagonal, mean of both directions of
    /// mean squared nearest distances).
    pub chamfer_e5: f64,
    /// Hausdorff distance over the samples, unit bounding-box diagonal.
    pub hausdorff: f64,
    /// Mean scaled Jacobian over quads.
    pub sj_mean: f64,
    /// 1 - mean scaled Jacobian (the paper's lower-is-better column).
    pub sj_one_minus_mean: f64,
    /// Fraction of quads with scaled Jacobian below 0.3.
    pub sj_below_0_3: f64,
    /// Fraction of quads with scaled Jacobian below 0.
    pub sj_below_0: f64,
    /// Output connected components (faces joined by vertices).
    pub output_components: usize,
    /// The corruption checks.
    pub corruption: Corruption,
    /// Whether any corruption check failed.
    pub corrupted: bool,
}

/// All metrics of `output` against `input` (both measured in the input's unit-diagonal frame).
pub fn report(input: &TriMesh, output: &PolyMesh) -> QualityReport {
    let (inp, center, scale) = input.normalized();
    let out = PolyMesh::new(
        output
            .positions
            .iter()
            .map(|p| (*p - center) * scale)
            .collect(),
        &output.faces().map(|f| f.to_vec()).collect::<Vec<_>>(),
    )
    .unwrap_or_default();
    let closest = Closest::new(&inp);
    // The corruption checks beside the distances, the scaled Jacobians and the counts
    // (independent of each other).
    let (corruption, (chamfer, hausdorff, sj, irregular, components)) = par::join(
        || corruption(&inp, &out, &closest),
        || {
            let out_tri = TriMesh {
                positions: out.positions.clone(),
                triangles: out.triangulate(),
            };
            let (chamfer, hausdorff) = distances(&inp, &closest, &out_tri);
            let sj = scaled_jacobian(&out, &inp, &closest);
            let irregular = irregular_vertices(&inp, &out);
            (chamfer, hausdorff, sj, irregular, poly_components(&out))
        },
    );
    let (sj_mean, sj03, sj0) = sj;
    let faces = out.face_count();
    QualityReport {
        vertices: out.vertex_count(),
        faces,
        quad_fraction: if faces > 0 {
            out.quad_count() as f64 / faces as f64
        } else {
            0.0
        },
        irregular,
        chamfer_e5: chamfer * 1e5,
        hausdorff,
        sj_mean,
        sj_one_minus_mean: 1.0 - sj_mean,
        sj_below_0_3: sj03,
        sj_below_0: sj0,
        output_components: components,
        corrupted: corruption.is_corrupted(),
        corruption,
    }
}

/// Half-edge usage of a polygon mesh: for each undirected edge, how often it is used in
/// each direction.
fn edge_uses(m: &PolyMesh) -> HashMap<[u32; 2], [u32; 2]> {
    let mut uses: HashMap<[u32; 2], [u32; 2]> = HashMap::new();
    for f in m.faces() {
        for i in 0..f.len() {
            let (a, b) = (f[i], f[(i + 1) % f.len()]);
            let e = uses.entry([a.min(b), a.max(b)]).or_insert([0, 0]);
            e[usize::from(a > b)] += 1;
        }
    }
    uses
}

/// Connected components of the graph given by `edges` over `n` nodes (union-find); only
/// nodes touched by an edge count.
fn edge_graph_components(n: usize, edges: impl Iterator<Item = [u32; 2]>) -> usize {
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let mut used = vec![false; n];
    for [a, b] in edges {
        used[a as usize] = true;
        used[b as usize] = true;
        union(&mut parent, a, b);
    }
    (0..n)
        .filter(|&v| used[v] && find(&mut parent, v as u32) == v as u32)
        .count()
}

/// Boundary loops of the manifold surface that a triangle mesh stands for, as the
/// remesher's pieces have them (`remesh::pieces`): faces with a repeated vertex and repeats
/// of an earlier face are left out, faces are joined only across edges with exactly two
/// faces, every vertex counts once per fan of joined faces around it, and an edge side is
/// boundary where no other face has the same two fans. Where the mesh is manifold these are
/// the components of its boundary edges; where it is not, no manifold output can keep two
/// loops touching at a vertex, or a non-manifold edge whose faces do not pair up, as one
/// loop (pyvista's airplane: 9 components of boundary edges, one of them a path that runs
/// into its non-manifold edge from both ends, but 10 loops).
pub fn tri_boundary_loops(mesh: &TriMesh, topo: &Topology) -> usize {
    let nf = mesh.triangles.len();
    let keep = crate::remesh::pieces::kept_faces(mesh);
    let faces_of = |e: usize| {
        topo.edge_faces(e)
            .iter()
            .copied()
            .filter(|&f| keep[f as usize])
    };
    // One slot per face corner (3 f + k); the corners of a vertex in one fan are joined.
    let corner = |f: u32, v: u32| -> u32 {
        let k = mesh.triangles[f as usize].iter().position(|&x| x == v);
        3 * f + k.unwrap_or(0) as u32
    };
    let mut fan: Vec<u32> = (0..3 * nf as u32).collect();
    for e in 0..topo.edge_count() {
        let mut faces = faces_of(e);
        if let (Some(f), Some(g), None) = (faces.next(), faces.next(), faces.next()) {
            for v in topo.edges[e] {
                union(&mut fan, corner(f, v), corner(g, v));
            }
        }
    }
    let root: Vec<u32> = (0..3 * nf as u32).map(|c| find(&mut fan, c)).collect();
    let mut sides: Vec<[u32; 2]> = Vec::new();
    for e in 0..topo.edge_count() {
        let [a, b] = topo.edges[e];
        let ends = |f: u32| [root[corner(f, a) as usize], root[corner(f, b) as usize]];
        for f in faces_of(e) {
            if faces_of(e).filter(|&g| ends(g) == ends(f)).count() == 1 {
                sides.push(ends(f));
            }
        }
    }
    edge_graph_components(3 * nf, sides.into_iter())
}

/// Boundary loops of a polygon mesh (components of the edges used by one face).
pub fn poly_boundary_loops(m: &PolyMesh) -> usize {
    let uses = edge_uses(m);
    let mut b: Vec<[u32; 2]> = uses
        .iter()
        .filter(|(_, u)| u[0] + u[1] == 1)
        .map(|(e, _)| *e)
        .collect();
    b.sort_unstable();
    edge_graph_components(m.vertex_count(), b.into_iter())
}

/// Connected components of a polygon mesh (faces sharing a vertex).
pub fn poly_components(m: &PolyMesh) -> usize {
    edge_graph_components(m.vertex_count(), m.edges().into_iter())
}

/// Newell normal (twice the vector area) of a polygon.
pub fn polygon_area_vector(positions: &[Vec3], face: &[u32]) -> DVec3 {
    let mut n = DVec3::ZERO;
    for i in 0..face.len() {
        let a = positions[face[i] as usize].as_dvec3();
        let b = positions[face[(i + 1) % face.len()] as usize].as_dvec3();
        n += a.cross(b);
    }
    n
}

/// The topological checks only (no input needed): non-manifold edges and vertices,
/// inconsistent orientation and faces with repeated vertices.
pub fn topology_corruption(m: &PolyMesh) -> Corruption {
    let uses = edge_uses(m);
    let mut c = Corruption::default();
    for u in uses.values() {
        if u[0] + u[1] > 2 {
            c.non_manifold_edges += 1;
        } else if u[0] > 1 || u[1] > 1 {
            c.inconsistent_edges += 1;
        }
    }
    // Vertex fans: corners at a vertex are joined when they share an edge of that vertex.
    let nv = m.vertex_count();
    let mut corners: Vec<(u32, u32, u32)> = Vec::new();
    for f in m.faces() {
        let k = f.len();
        if (0..k).any(|i| f[(i + 1)..].contains(&f[i])) {
            c.degenerate_faces += 1;
        }
        for i in 0..k {
            corners.push((f[i], f[(i + k - 1) % k], f[(i + 1) % k]));
        }
    }
    corners.sort_unstable();
    let mut start = 0;
    while start < corners.len() {
        let v = corners[start].0;
        let mut end = start;
        while end < corners.len() && corners[end].0 == v {
            end += 1;
        }
        let fan = &corners[start..end];
        let mut parent: Vec<usize> = (0..fan.len()).collect();
        fn find(p: &mut [usize], mut x: usize) -> usize {
            while p[x] != x {
                p[x] = p[p[x]];
                x = p[x];
            }
            x
        }
        let mut by_neighbour: HashMap<u32, usize> = HashMap::new();
        for (i, &(_, a, b)) in fan.iter().enumerate() {
            for n in [a, b] {
                match by_neighbour.get(&n) {
                    Some(&j) => {
                        let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
                        parent[ri] = rj;
                    }
                    None => {
                        by_neighbour.insert(n, i);
                    }
                }
            }
        }
        let groups = (0..fan.len())
            .filter(|&i| find(&mut parent, i) == i)
            .count();
        if groups > 1 && (v as usize) < nv {
            c.non_manifold_vertices += 1;
        }
        start = end;
    }
    c.output_boundary_loops = poly_boundary_loops(m);
    c
}

/// All corruption checks of `output` against `input` (`closest` built on `input`).
pub fn corruption(input: &TriMesh, output: &PolyMesh, closest: &Closest) -> Corruption {
    corruption_in(input, &Topology::new(input), output, closest)
}

/// [`corruption`] with the input's topology `topo` given (the remesher judges every try of
/// a piece against it).
pub fn corruption_in(
    input: &TriMesh,
    topo: &Topology,
    output: &PolyMesh,
    closest: &Closest,
) -> Corruption {
    let mut c = topology_corruption(output);
    c.input_boundary_loops = tri_boundary_loops(input, topo);
    let hits = nearest_points(output, closest);
    let verdicts = face_verdicts(input, topo, output, closest, &hits);
    c.degenerate_faces += verdicts
        .iter()
        .filter(|v| **v == Verdict::Degenerate)
        .count();
    c.flipped_faces += verdicts.iter().filter(|v| **v == Verdict::Flipped).count();
    let diag = diagonal(input);
    let mut hit = vec![false; topo.component_count];
    for h in hits.iter().flatten() {
        if (h.distance_squared as f64) < (1e-2 * diag).powi(2) {
            hit[topo.face_component[h.face as usize] as usize] = true;
        }
    }
    c.lost_components = hit.iter().filter(|h| !**h).count();
    c
}

/// The faces of `output` whose normal points against the surface of `input` (topology
/// `topo`, `closest` built on it) that they came from, as [`corruption`] counts them. The
/// remesher judges each piece's result against the whole input with it: where pieces of one
/// component meet at a pinched vertex, a face of one piece can lie nearest to the other's
/// triangles.
pub fn flipped_faces(
    input: &TriMesh,
    topo: &Topology,
    output: &PolyMesh,
    closest: &Closest,
) -> usize {
    flipped_face_mask(input, topo, output, closest)
        .iter()
        .filter(|f| **f)
        .count()
}

/// Per face of `output` (in its order), whether it is one of [`flipped_faces`].
pub fn flipped_face_mask(
    input: &TriMesh,
    topo: &Topology,
    output: &PolyMesh,
    closest: &Closest,
) -> Vec<bool> {
    let hits = nearest_points(output, closest);
    face_verdicts(input, topo, output, closest, &hits)
        .iter()
        .map(|v| *v == Verdict::Flipped)
        .collect()
}

/// The bounding-box diagonal of `input` (1 without triangles), at least 1e-12.
fn diagonal(input: &TriMesh) -> f64 {
    input.aabb().map(|b| b.diagonal()).unwrap_or(1.0).max(1e-12) as f64
}

/// Per vertex of `output`, its nearest point on the input that `closest` is built on.
fn nearest_points(output: &PolyMesh, closest: &Closest) -> Vec<Option<Hit>> {
    par::map(output.positions.len(), |v| {
        closest.query(output.positions[v])
    })
}

/// What [`face_verdicts`] says of one output face.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Verdict {
    Fine,
    /// A repeated vertex or (almost) zero area.
    Degenerate,
    /// Its normal points against the input surface it came from.
    Flipped,
}

/// Per face of `output`, whether it is fine, degenerate or flipped against `input` (topology
/// `topo`, `closest` built on it; `hits`: each output vertex's nearest input point). A face
/// is judged against the input component it came from ([`SourceComponents::of_face`]):
/// where two components intersect, the nearest input triangle to a face can belong to the
/// other one, whose normal there says nothing about the face's orientation. Independent
/// queries, in parallel.
fn face_verdicts(
    input: &TriMesh,
    topo: &Topology,
    output: &PolyMesh,
    closest: &Closest,
    hits: &[Option<Hit>],
) -> Vec<Verdict> {
    let diag = diagonal(input);
    let min_area = 1e-12 * diag * diag;
    let vertex_normals = input.vertex_normals();
    let face_component = &topo.face_component;
    let labels: Vec<Option<u32>> = hits
        .iter()
        .map(|h| h.as_ref().map(|h| face_component[h.face as usize]))
        .collect();
    let sources = SourceComponents::new(output, &labels);
    let on = |c: u32| move |t: u32| face_component[t as usize] == c;
    let distance_to = |p: Vec3, c: u32| {
        closest
            .query_where(p, on(c))
            .map_or(f32::INFINITY, |h| h.distance_squared.sqrt())
    };
    let faces: Vec<&[u32]> = output.faces().collect();
    par::map(faces.len(), |k| {
        let f = faces[k];
        let n = polygon_area_vector(&output.positions, f);
        if n.length() * 0.5 < min_area {
            return Verdict::Degenerate;
        }
        let centre = f
            .iter()
            .map(|&v| output.positions[v as usize])
            .sum::<Vec3>()
            / f.len() as f32;
        let hit = match sources.of_face(f, &output.positions, hits, &labels, &distance_to) {
            Some(c) => closest.query_where(centre, on(c)),
            None => closest.query(centre),
        };
        match hit {
            Some(h) if faces_away(n, input, &vertex_normals, &h) => Verdict::Flipped,
            _ => Verdict::Fine,
        }
    })
}

/// How many times nearer to another input component than to its output component's own
/// the vertices of a face must lie for the face to count as coming from that other one.
const ELSEWHERE: f32 = 4.0;

/// Which input component each part of an output came from: each connected component of the
/// output (faces joined by edges) takes the input component that most of its vertices lie
/// nearest to. A remesher that keeps the input's components apart (ours: piece by piece)
/// is judged exactly, even where a vertex sits nearer another component that crosses its
/// own (a small part's output a little off its surface, inside a bigger part).
struct SourceComponents {
    /// The output component of each output vertex.
    part: Vec<u32>,
    /// The input component of each output component (`None` without input).
    source: Vec<Option<u32>>,
}

impl SourceComponents {
    /// From the output and the input component nearest to each of its vertices.
    fn new(output: &PolyMesh, labels: &[Option<u32>]) -> SourceComponents {
        let nv = output.vertex_count();
        let mut parent: Vec<u32> = (0..nv as u32).collect();
        for [a, b] in output.edges() {
            union(&mut parent, a, b);
        }
        let part: Vec<u32> = (0..nv as u32).map(|v| find(&mut parent, v)).collect();
        let mut votes: Vec<(u32, u32)> = labels
            .iter()
            .enumerate()
            .filter_map(|(v, l)| l.map(|l| (part[v], l)))
            .collect();
        votes.sort_unstable();
        // Per output component the label with the most votes, the lowest on a tie.
        let mut best: Vec<Option<(usize, u32)>> = vec![None; nv];
        for run in votes.chunk_by(|a, b| a == b) {
            let (p, l) = run[0];
            let slot = &mut best[p as usize];
            if slot.is_none_or(|(k, _)| run.len() > k) {
                *slot = Some((run.len(), l));
            }
        }
        SourceComponents {
            part,
            source: best.into_iter().map(|s| s.map(|(_, l)| l)).collect(),
        }
    }

    /// The input component that `face` came from: its output component's, unless all its
    /// vertices lie nearest to one other component and [`ELSEWHERE`] times nearer to it
    /// than to their own component's surface (an output that joins intersecting parts into
    /// one surface, as some remeshers make). `hits` and `labels`: each output vertex's
    /// nearest input point and its component; `distance_to(p, c)`: the distance from `p`
    /// to input component `c`.
    fn of_face(
        &self,
        face: &[u32],
        positions: &[Vec3],
        hits: &[Option<Hit>],
        labels: &[Option<u32>],
        distance_to: &dyn Fn(Vec3, u32) -> f32,
    ) -> Option<u32> {
        let own = self.source[self.part[face[0] as usize] as usize]?;
        let vote = labels[face[0] as usize]?;
        if vote == own || face.iter().any(|&v| labels[v as usize] != Some(vote)) {
            return Some(own);
        }
        let near: f32 = face
            .iter()
            .filter_map(|&v| hits[v as usize].map(|h| h.distance_squared.sqrt()))
            .sum();
        let far: f32 = face
            .iter()
            .map(|&v| distance_to(positions[v as usize], own))
            .sum();
        Some(if ELSEWHERE * near < far { vote } else { own })
    }
}

/// Whether a face with area vector `n` faces away from the input surface at its nearest
/// point `hit`: against both the smoothed normal there ([`surface_normal`]) and the normal
/// of the hit triangle. The smoothed normal alone misjudges faces beside sharp creases
/// between triangles of very different sizes (decimated CAD: a vertex normal there can
/// point more than 90° away from a small facet it belongs to); the facet alone misjudges
/// faces spanning several noisy triangles. A face really folded over disagrees with both.
fn faces_away(n: glam::DVec3, input: &TriMesh, vertex_normals: &[Vec3], hit: &Hit) -> bool {
    n.dot(surface_normal(input, vertex_normals, hit).as_dvec3()) < 0.0
        && n.dot(input.face_normal(hit.face as usize).as_dvec3()) < 0.0
}

/// The input surface normal at a nearest point: the vertex normals interpolated with the
/// barycentric coordinates of the point (the face normal where they cancel out), so that a
/// quad spanning several noisy triangles is judged against the surface, not one facet.
pub fn surface_normal(input: &TriMesh, vertex_normals: &[Vec3], hit: &Hit) -> Vec3 {
    let f = hit.face as usize;
    let [a, b, c] = input.corners(f);
    let t = input.triangles[f];
    let w = barycentric(hit.point, a, b, c);
    let n = vertex_normals[t[0] as usize] * w[0]
        + vertex_normals[t[1] as usize] * w[1]
        + vertex_normals[t[2] as usize] * w[2];
    if n.length_squared() > 1e-12 {
        n.normalize()
    } else {
        input.face_normal(f)
    }
}

/// Barycentric coordinates of `p` (assumed in the plane) in triangle (a, b, c); the
/// centroid's for a degenerate triangle.
pub fn barycentric(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> [f32; 3] {
    let (v0, v1, v2) = (b - a, c - a, p - a);
    let (d00, d01, d11) = (v0.dot(v0), v0.dot(v1), v1.dot(v1));
    let (d20, d21) = (v2.dot(v0), v2.dot(v1));
    let den = d00 * d11 - d01 * d01;
    if den.abs() < 1e-30 {
        return [1.0 / 3.0; 3];
    }
    let v = (d11 * d20 - d01 * d21) / den;
    let w = (d00 * d21 - d01 * d20) / den;
    [1.0 - v - w, v, w]
}

/// `n` points uniformly distributed over the area of `mesh` (deterministic for `seed`).
pub fn sample_surface(mesh: &TriMesh, n: usize, seed: u64) -> Vec<Vec3> {
    let mut cdf = Vec::with_capacity(mesh.triangle_count());
    let mut acc = 0.0f64;
    for f in 0..mesh.triangle_count() {
        acc += mesh.face_area(f);
        cdf.push(acc);
    }
    if acc <= 0.0 {
        return mesh.positions.clone();
    }
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            let t = rng.next_f64() * acc;
            let f = cdf.partition_point(|&c| c < t).min(cdf.len() - 1);
            let [a, b, c] = mesh.corners(f);
            let (mut u, mut v) = (rng.next_f32(), rng.next_f32());
            if u + v > 1.0 {
                u = 1.0 - u;
                v = 1.0 - v;
            }
            a + (b - a) * u + (c - a) * v
        })
        .collect()
}

/// (Chamfer distance, Hausdorff distance) between two triangle meshes from dense samples.
fn distances(a: &TriMesh, closest_a: &Closest, b: &TriMesh) -> (f64, f64) {
    if b.triangles.is_empty() || a.triangles.is_empty() {
        return (f64::INFINITY, f64::INFINITY);
    }
    let closest_b = Closest::new(b);
    let one_way = |from: &TriMesh, to: &Closest, seed: u64| -> (f64, f64) {
        let pts = sample_surface(from, SAMPLES, seed);
        // The nearest-point queries in parallel, the sums in order: the same on any number
        // of threads.
        let squared = par::map(pts.len(), |i| {
            to.query(pts[i]).map_or(0.0, |h| h.distance_squared as f64)
        });
        let mut sum = 0.0f64;
        let mut max = 0.0f64;
        for d in squared {
            sum += d;
            max = max.max(d);
        }
        (sum / pts.len().max(1) as f64, max.sqrt())
    };
    let (ab, hab) = one_way(a, &closest_b, 1);
    let (ba, hba) = one_way(b, closest_a, 2);
    (0.5 * (ab + ba), hab.max(hba))
}

/// Scaled Jacobian of one quad against the normal `n`: the minimum over its corners of
/// (e1 x e2) . n / (|e1| |e2|).
pub fn quad_scaled_jacobian(p: [Vec3; 4], n: Vec3) -> f64 {
    (0..4)
        .map(|i| {
            let c = p[i].as_dvec3();
            let e1 = p[(i + 1) % 4].as_dvec3() - c;
            let e2 = p[(i + 3) % 4].as_dvec3() - c;
            let l = e1.length() * e2.length();
            if l <= 0.0 {
                -1.0
            } else {
                e1.cross(e2).dot(n.as_dvec3()) / l
            }
        })
        .fold(f64::INFINITY, f64::min)
}

/// (mean, fraction < 0.3, fraction < 0) of the scaled Jacobian over the quads of `m`, with
/// the input normal at the nearest point of each quad's centre.
fn scaled_jacobian(m: &PolyMesh, input: &TriMesh, closest: &Closest) -> (f64, f64, f64) {
    let (mut sum, mut below03, mut below0, mut count) = (0.0, 0usize, 0usize, 0usize);
    for f in m.faces().filter(|f| f.len() == 4) {
        let p = [0, 1, 2, 3].map(|i| m.positions[f[i] as usize]);
        let centre = (p[0] + p[1] + p[2] + p[3]) * 0.25;
        let n = match closest.query(centre) {
            Some(h) => input.face_normal(h.face as usize),
            None => polygon_area_vector(&m.positions, f)
                .normalize_or_zero()
                .as_vec3(),
        };
        let sj = quad_scaled_jacobian(p, n);
        sum += sj;
        below03 += usize::from(sj < 0.3);
        below0 += usize::from(sj < 0.0);
        count += 1;
    }
    if count == 0 {
        return (0.0, 0.0, 0.0);
    }
    let c = count as f64;
    (sum / c, below03 as f64 / c, below0 as f64 / c)
}

/// Input corners: vertices with a number of sharp edges (dihedral >= 30 degrees, boundary
/// or non-manifold) other than 0 and 2, and boundary vertices where the boundary turns by
/// more than 30 degrees.
pub fn input_corners(mesh: &TriMesh, topo: &Topology) -> Vec<bool> {
    let dihedral = topo.dihedral_angles(mesh);
    (0..mesh.vertex_count())
        .map(|v| {
            let sharp: Vec<u32> = topo
                .vertex_edges(v)
                .iter()
                .copied()
                .filter(|&e| dihedral[e as usize] >= SHARP)
                .collect();
            if sharp.len() != 2 && !sharp.is_empty() {
                return true;
            }
            if sharp.len() == 2 {
                let other = |e: u32| {
                    let [a, b] = topo.edges[e as usize];
                    mesh.positions[if a as usize == v { b } else { a } as usize]
                };
                let p = mesh.positions[v];
                let d1 = (p - other(sharp[0])).normalize_or_zero();
                let d2 = (other(sharp[1]) - p).normalize_or_zero();
                return d1.dot(d2) < SHARP.cos();
            }
            false
        })
        .collect()
}

/// Irregular vertices of `out` (DESIGN.md): interior valence != 4, boundary valence != 3,
/// not counting boundary vertices within 1e-3 (unit diagonal) of an input corner.
fn irregular_vertices(input: &TriMesh, out: &PolyMesh) -> usize {
    let topo = Topology::new(input);
    let corners = input_corners(input, &topo);
    let cell = 1e-3f32;
    let key = |p: Vec3| (p / cell).floor().as_ivec3();
    let mut grid: HashMap<glam::IVec3, Vec<Vec3>> = HashMap::new();
    for (v, _) in corners.iter().enumerate().filter(|(_, c)| **c) {
        let p = input.positions[v];
        grid.entry(key(p)).or_default().push(p);
    }
    let near_corner = |p: Vec3| {
        let k = key(p);
        (-1..=1).any(|x| {
            (-1..=1).any(|y| {
                (-1..=1).any(|z| {
                    grid.get(&(k + glam::IVec3::new(x, y, z)))
                        .is_some_and(|l| l.iter().any(|q| q.distance(p) < cell))
                })
            })
        })
    };
    out.valences()
        .iter()
        .enumerate()
        .filter(|&(v, &(valence, boundary))| {
            valence > 0
                && if boundary {
                    valence != 3 && !near_corner(out.positions[v])
                } else {
                    valence != 4
                }
        })
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    fn quads_of_cube(n: usize) -> PolyMesh {
        shapes::cube_quads(n).unwrap()
    }

    #[test]
    fn cube_quads_are_clean_and_exact() {
        let input = shapes::cube(4);
        let out = quads_of_cube(4);
        let r = report(&input, &out);
        assert_eq!(r.faces, 96);
        assert_eq!(r.quad_fraction, 1.0);
        assert_eq!(r.irregular, 8);
        assert!(!r.corrupted, "{:?}", r.corruption);
        assert!(r.chamfer_e5 < 1e-3, "{}", r.chamfer_e5);
        assert!((r.sj_mean - 1.0).abs() < 1e-5);
        assert_eq!(r.output_components, 1);
    }

    #[test]
    fn detects_flips_holes_and_lost_components() {
        let input = shapes::merge(&shapes::cube(2), &shapes::cube(2), Vec3::new(5.0, 0.0, 0.0));
        let cube = quads_of_cube(2);
        let mut faces: Vec<Vec<u32>> = cube.faces().map(|f| f.to_vec()).collect();
        faces[0].reverse();
        faces.pop();
        let out = PolyMesh::new(cube.positions.clone(), &faces).unwrap();
        let r = report(&input, &out);
        assert!(r.corrupted);
        assert_eq!(r.corruption.lost_components, 1);
        assert_eq!(r.corruption.inconsistent_edges, 4);
        assert!(r.corruption.flipped_faces >= 1);
        assert!(r.corruption.output_boundary_loops >= 1);
    }

    /// Two unit spheres whose centres are 1.8 apart cross at 128 degrees; the output is a
    /// coarser tessellation of each, so face centres lie inside their own sphere, and next
    /// to the crossing some are nearer the other sphere's surface.
    fn crossing_spheres() -> (TriMesh, PolyMesh) {
        let offset = Vec3::new(1.8, 0.0, 0.0);
        let input = shapes::merge(&shapes::sphere(4), &shapes::sphere(4), offset);
        let coarse = shapes::merge(&shapes::sphere(2), &shapes::sphere(2), offset);
        let faces: Vec<Vec<u32>> = coarse.triangles.iter().map(|t| t.to_vec()).collect();
        (input, PolyMesh::new(coarse.positions, &faces).unwrap())
    }

    /// The faces of `out` that the plain nearest input triangle calls flipped.
    fn flipped_by_nearest_triangle(input: &TriMesh, out: &PolyMesh) -> Vec<usize> {
        let closest = Closest::new(input);
        let normals = input.vertex_normals();
        out.faces()
            .enumerate()
            .filter(|(_, f)| {
                let n = polygon_area_vector(&out.positions, f);
                let centre = f.iter().map(|&v| out.positions[v as usize]).sum::<Vec3>() / 3.0;
                let h = closest.query(centre).unwrap();
                faces_away(n, input, &normals, &h)
            })
            .map(|(k, _)| k)
            .collect()
    }

    #[test]
    fn intersecting_components_are_not_flipped() {
        let (input, out) = crossing_spheres();
        assert_eq!(Topology::new(&input).component_count, 2);
        // The case this test is about: the nearest triangle alone misjudges some faces.
        assert!(!flipped_by_nearest_triangle(&input, &out).is_empty());
        let c = corruption(&input, &out, &Closest::new(&input));
        assert!(!c.is_corrupted(), "{c:?}");
        let topo = Topology::new(&input);
        assert_eq!(flipped_faces(&input, &topo, &out, &Closest::new(&input)), 0);
    }

    #[test]
    fn a_flipped_face_beside_another_component_is_found() {
        let (input, out) = crossing_spheres();
        // One of the faces whose nearest input triangle is on the other sphere, turned over.
        let k = flipped_by_nearest_triangle(&input, &out)[0];
        let mut faces: Vec<Vec<u32>> = out.faces().map(|f| f.to_vec()).collect();
        faces[k].reverse();
        let out = PolyMesh::new(out.positions.clone(), &faces).unwrap();
        let c = corruption(&input, &out, &Closest::new(&input));
        assert_eq!(c.flipped_faces, 1, "{c:?}");
        assert_eq!(c.inconsistent_edges, 3);
        // The remesher's check of a piece against the whole input counts the same face.
        let topo = Topology::new(&input);
        assert_eq!(flipped_faces(&input, &topo, &out, &Closest::new(&input)), 1);
    }

    /// An output that joins two input components into one surface (a sliver triangle from
    /// one sphere to the other): the faces on the second sphere still come from it.
    #[test]
    fn faces_of_an_output_joining_two_components_keep_their_own() {
        let offset = Vec3::new(3.0, 0.0, 0.0);
        let input = shapes::merge(&shapes::sphere(3), &shapes::sphere(3), offset);
        let coarse = shapes::merge(&shapes::sphere(1), &shapes::sphere(1), offset);
        let half = coarse.triangles.len() / 2;
        let mut faces: Vec<Vec<u32>> = coarse.triangles.iter().map(|t| t.to_vec()).collect();
        let [a, b, _] = coarse.triangles[0];
        let c = coarse.triangles[half][0];
        faces.push(vec![a, b, c]);
        let out = PolyMesh::new(coarse.positions, &faces).unwrap();
        let topo = Topology::new(&input);
        let closest = Closest::new(&input);
        let hits: Vec<Option<Hit>> = out.positions.iter().map(|p| closest.query(*p)).collect();
        let labels: Vec<Option<u32>> = hits
            .iter()
            .map(|h| h.map(|h| topo.face_component[h.face as usize]))
            .collect();
        let sources = SourceComponents::new(&out, &labels);
        assert_eq!(poly_components(&out), 1);
        let distance_to = |p: Vec3, c: u32| {
            closest
                .query_where(p, |t| topo.face_component[t as usize] == c)
                .map_or(f32::INFINITY, |h| h.distance_squared.sqrt())
        };
        for (k, f) in out.faces().enumerate().take(2 * half) {
            let expected = u32::from(k >= half);
            let got = sources.of_face(f, &out.positions, &hits, &labels, &distance_to);
            assert_eq!(got, Some(expected), "face {k}");
        }
    }

    #[test]
    fn boundary_loops_are_those_of_the_manifold_pieces() {
        let loops = |m: &TriMesh| tri_boundary_loops(m, &Topology::new(m));
        assert_eq!(loops(&shapes::cube(3)), 0);
        assert_eq!(loops(&shapes::plane(3)), 1);
        assert_eq!(loops(&shapes::cylinder(12, 2, 1.0, false)), 2);
        // A fin on a cube edge: the cube stays closed (its two faces at the edge share
        // their fans), the fin is a loop of its own.
        assert_eq!(loops(&shapes::cube_with_fin(4)), 1);
        // Two triangles touching at one vertex: one component of boundary edges, but two
        // loops on any manifold surface made of them.
        let bowtie = TriMesh {
            positions: vec![
                Vec3::ZERO,
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(-1.0, 0.0, 0.0),
                Vec3::new(-1.0, -1.0, 0.0),
            ],
            triangles: vec![[0, 1, 2], [0, 3, 4]],
        };
        assert_eq!(loops(&bowtie), 2);
        // Three triangles on one edge and nothing else: none of them is joined to another,
        // so each is a piece with its own loop (all boundary edges form one component).
        let fin = TriMesh {
            positions: vec![
                Vec3::ZERO,
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.5, 1.0, 0.0),
                Vec3::new(0.5, -1.0, 0.0),
                Vec3::new(0.5, 0.0, 1.0),
            ],
            triangles: vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]],
        };
        assert_eq!(loops(&fin), 3);
    }

    #[test]
    fn empty_meshes_do_not_panic() {
        let r = report(&shapes::cube(2), &PolyMesh::default());
        assert!(r.corrupted);
        assert_eq!(r.corruption.lost_components, 1);
        let r = report(&TriMesh::default(), &PolyMesh::default());
        assert_eq!(r.faces, 0);
        assert!(serde_json::to_string(&r).is_ok());
    }
}
