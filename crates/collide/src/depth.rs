//! Consistent penetration depth (Heidelberger, Teschner, Keiser, Müller, Gross 2004,
//! "Consistent Penetration Depth Estimation for Deformable Collision Response").
//!
//! For every ordered pair of bodies (P penetrating Q) found by the spatial hash:
//! 1. the penetrating points of P: P's vertices inside a tet of Q ([`crate::hash`]);
//! 2. the intersecting edges of P: tet-mesh edges of P from a penetrating point to a point
//!    not penetrating Q. Each edge is intersected exactly with Q's boundary surface (the faces
//!    of Q's tets that belong to one tet only, oriented away from their tet), found through a
//!    uniform grid over those faces; where the edge crosses it several times, the crossing
//!    nearest the penetrating end is taken. Faces that contain an end of the edge are
//!    ignored (they matter only with self-collisions). The normal `n_i` at the crossing
//!    `x_i` interpolates Q's area-weighted vertex normals barycentrically, normalised;
//! 3. border points (penetrating points with at least one intersecting edge):
//!    `d(p) = sum_i w_i (x_i - p).n_i / sum_i w_i` and `r(p) = normalise(sum_i w_i n_i)`,
//!    `w_i = 1 / |x_i - p|^2`; a crossing that coincides with `p` gives `d = 0`, `r = n_i`;
//! 4. breadth-first propagation through P's tet-mesh edges, level by level: level 0 is the
//!    border points; level `k + 1` is the unvisited penetrating neighbours of level `k`, in
//!    index order, each computed from its neighbours in levels `<= k` (never from its own
//!    level, so the order within a level does not matter):
//!    `d(p) = sum w ((p_i - p).r_i + d(p_i)) / sum w`, `r(p) = normalise(sum w r_i)`,
//!    `w = 1 / |p_i - p|^2`.
//!
//! Depths are clamped to `>= 0` (a point inside by the tolerance of the inside test, or a
//! propagated estimate, can come out slightly negative). Points that no path reaches from a
//! border point (a body wholly inside another) get no depth and are listed in
//! [`Contacts::unresolved`].

use std::collections::HashMap;

use nalgebra::Vector3;

use rayon::prelude::*;

use crate::hash::{PointHit, SpatialHash};
use crate::{Bodies, Config, Error, Result};

/// Penetrating points with their depth and direction, one row per (vertex, body it
/// penetrates), sorted by `(particle, body)`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Contacts {
    /// The penetrating vertex.
    pub particles: Vec<u32>,
    /// The body it penetrates.
    pub bodies: Vec<u32>,
    /// Penetration depth \[m\], `>= 0`.
    pub depths: Vec<f64>,
    /// Unit direction that pushes the point out of the body.
    pub directions: Vec<Vector3<f64>>,
    /// The tet of the penetrated body that contains the point.
    pub tets: Vec<u32>,
    /// The point's barycentric coordinates in that tet.
    pub weights: Vec<[f64; 4]>,
    /// `(vertex, body)` of penetrating points with no path to a border point (no depth).
    pub unresolved: Vec<(u32, u32)>,
}

impl Contacts {
    /// Number of rows (resolved contacts).
    pub fn len(&self) -> usize {
        self.particles.len()
    }
    /// Whether there are no resolved contacts.
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }
}

/// A boundary face of a tet mesh and the fourth vertex of its tet (which says which way is
/// out).
#[derive(Debug, Clone, Copy)]
struct Face {
    v: [u32; 3],
    opposite: u32,
}

/// What a step never changes: edges and boundary faces of all bodies.
#[derive(Debug, Clone)]
struct Topology {
    vertex_count: usize,
    tet_count: usize,
    /// Neighbours of vertex `v` along tet edges: `adj[offsets[v]..offsets[v + 1]]`, ascending.
    offsets: Vec<u32>,
    adj: Vec<u32>,
    /// The distinct body indices of the tets, ascending (body indices need not be dense).
    body_ids: Vec<u32>,
    /// Boundary faces, grouped by body: the `b`-th body's are
    /// `faces[face_start[b]..face_start[b + 1]]`.
    faces: Vec<Face>,
    face_start: Vec<u32>,
    /// Boundary vertices of each body (ascending).
    boundary_vertices: Vec<Vec<u32>>,
}

impl Topology {
    fn new(tets: &[[u32; 4]], tet_body: &[u32], vertex_count: usize) -> Self {
        let mut edges: Vec<(u32, u32)> = Vec::with_capacity(12 * tets.len());
        for t in tets {
            for a in 0..4 {
                for b in 0..4 {
                    if a != b {
                        edges.push((t[a], t[b]));
                    }
                }
            }
        }
        edges.sort_unstable();
        edges.dedup();
        let mut offsets = vec![0u32; vertex_count + 1];
        for &(a, _) in &edges {
            offsets[a as usize + 1] += 1;
        }
        for v in 0..vertex_count {
            offsets[v + 1] += offsets[v];
        }
        let adj = edges.iter().map(|&(_, b)| b).collect();
        let mut body_ids = tet_body.to_vec();
        body_ids.sort_unstable();
        body_ids.dedup();
        let bodies = body_ids.len();
        let dense = |b: u32| body_ids.binary_search(&b).expect("a tet's body is listed");
        let mut faces = Vec::new();
        let mut face_start = vec![0u32; bodies + 1];
        for (t, k) in crate::hash::boundary_faces(tets, tet_body) {
            let tet = tets[t as usize];
            let k = k as usize;
            faces.push(Face { v: [tet[(k + 1) % 4], tet[(k + 2) % 4], tet[(k + 3) % 4]], opposite: tet[k] });
            face_start[dense(tet_body[t as usize]) + 1] += 1;
        }
        for b in 0..bodies {
            face_start[b + 1] += face_start[b];
        }
        let boundary_vertices = (0..bodies)
            .map(|b| {
                let mut v: Vec<u32> = faces[face_start[b] as usize..face_start[b + 1] as usize]
                    .iter()
                    .flat_map(|f| f.v)
                    .collect();
                v.sort_unstable();
                v.dedup();
                v
            })
            .collect();
        Self {
            vertex_count,
            tet_count: tets.len(),
            offsets,
            adj,
            body_ids,
            faces,
            face_start,
            boundary_vertices,
        }
    }

    fn neighbours(&self, v: u32) -> &[u32] {
        &self.adj[self.offsets[v as usize] as usize..self.offsets[v as usize + 1] as usize]
    }
}

/// Body Q's boundary at the current positions: outward faces, unit vertex normals and a
/// uniform grid over the faces.
#[derive(Debug, Clone, Default)]
struct Surface {
    /// Outward (counter-clockwise seen from outside) faces.
    faces: Vec<[u32; 3]>,
    /// Each face's plane and dual basis, for the segment test.
    planes: Vec<FacePlane>,
    /// Each face's bounding box, grown by `1e-6 h`: a cheap first rejection.
    boxes: Vec<[Vector3<f64>; 2]>,
    origin: Vector3<f64>,
    h: f64,
    dims: [usize; 3],
    /// Faces of cell `c`: `items[start[c]..start[c + 1]]`.
    start: Vec<u32>,
    items: Vec<u32>,
}

/// Tolerance of the segment-triangle test, in barycentric and edge-parameter units.
const SEGMENT_TOL: f64 = 1e-9;

impl Surface {
    fn build(topo: &Topology, body: u32, x: &[Vector3<f64>], normals: &mut [Vector3<f64>]) -> Self {
        let Ok(b) = topo.body_ids.binary_search(&body) else { return Self::default() };
        let range = topo.face_start[b] as usize..topo.face_start[b + 1] as usize;
        let faces: Vec<[u32; 3]> = topo.faces[range]
            .iter()
            .map(|f| {
                let [a, bb, c] = f.v.map(|v| x[v as usize]);
                if (bb - a).cross(&(c - a)).dot(&(x[f.opposite as usize] - a)) > 0.0 {
                    [f.v[0], f.v[2], f.v[1]]
                } else {
                    f.v
                }
            })
            .collect();
        let bv = &topo.boundary_vertices[b];
        for &v in bv {
            normals[v as usize] = Vector3::zeros();
        }
        let mut edge_sum = 0.0;
        for f in &faces {
            let [a, bb, c] = f.map(|v| x[v as usize]);
            let n = (bb - a).cross(&(c - a)); // |n| = twice the area: area weighting
            for &v in f {
                normals[v as usize] += n;
            }
            edge_sum += (bb - a).norm() + (c - bb).norm() + (a - c).norm();
        }
        for &v in bv {
            let n = normals[v as usize];
            let len = n.norm();
            normals[v as usize] = if len > 0.0 { n / len } else { Vector3::zeros() };
        }
        if faces.is_empty() {
            return Self::default();
        }
        let mut lo = x[bv[0] as usize];
        let mut hi = lo;
        for &v in bv {
            lo = lo.inf(&x[v as usize]);
            hi = hi.sup(&x[v as usize]);
        }
        let mut h = (edge_sum / (3 * faces.len()) as f64).max(1e-300);
        let extent = hi - lo;
        let cells = |h: f64| extent.map(|e| (e / h).floor() as usize + 1);
        let limit = (4 * faces.len() + 64) as f64;
        let d = cells(h);
        let count = d.x as f64 * d.y as f64 * d.z as f64;
        if count > limit {
            h *= (count / limit).cbrt() * 1.01;
        }
        let d = cells(h);
        let dims = [d.x, d.y, d.z];
        let ncell = dims[0] * dims[1] * dims[2];
        let planes = faces.iter().map(|f| FacePlane::new(f.map(|v| x[v as usize]))).collect();
        let pad = 1e-6 * h;
        let fboxes = faces
            .iter()
            .map(|f| {
                let [a, bb, c] = f.map(|v| x[v as usize]);
                [a.inf(&bb).inf(&c).add_scalar(-pad), a.sup(&bb).sup(&c).add_scalar(pad)]
            })
            .collect();
        let mut s = Self {
            faces,
            planes,
            boxes: fboxes,
            origin: lo,
            h,
            dims,
            start: vec![0; ncell + 1],
            items: Vec::new(),
        };
        let boxes: Vec<([usize; 3], [usize; 3])> = s
            .faces
            .iter()
            .map(|f| {
                let [a, bb, c] = f.map(|v| x[v as usize]);
                (s.cell(&a.inf(&bb).inf(&c)), s.cell(&a.sup(&bb).sup(&c)))
            })
            .collect();
        for (l, u) in &boxes {
            for_cells(dims, *l, *u, |c| s.start[c + 1] += 1);
        }
        for c in 0..ncell {
            s.start[c + 1] += s.start[c];
        }
        let mut fill = s.start.clone();
        s.items = vec![0; s.start[ncell] as usize];
        for (f, (l, u)) in boxes.iter().enumerate() {
            for_cells(dims, *l, *u, |c| {
                s.items[fill[c] as usize] = f as u32;
                fill[c] += 1;
            });
        }
        s
    }

    /// The grid cell of a point, clamped to the grid.
    fn cell(&self, p: &Vector3<f64>) -> [usize; 3] {
        let r = (p - self.origin) / self.h;
        // truncation is the floor for r >= 0; negative r clamps to cell 0 either way
        [0, 1, 2].map(|k| (r[k].max(0.0) as usize).min(self.dims[k] - 1))
    }

    /// The crossing of segment `p -> q` (the edge `(vp, vq)`) with the surface nearest `p`:
    /// `(t, point, unit normal)`.
    fn crossing(
        &self,
        x: &[Vector3<f64>],
        normals: &[Vector3<f64>],
        scratch: &mut Marks,
        (vp, vq): (u32, u32),
    ) -> Option<(f64, Vector3<f64>, Vector3<f64>)> {
        if self.faces.is_empty() {
            return None;
        }
        scratch.query = scratch.query.wrapping_add(1);
        if scratch.query == 0 {
            scratch.marks.fill(0);
            scratch.query = 1;
        }
        if scratch.marks.len() < self.faces.len() {
            scratch.marks.resize(self.faces.len(), 0);
        }
        let query = scratch.query;
        let (p, q) = (x[vp as usize], x[vq as usize]);
        let (slo, shi) = (p.inf(&q), p.sup(&q));
        let (lo, hi) = (self.cell(&slo), self.cell(&shi));
        let mut best: Option<(f64, u32, f64, f64)> = None;
        for k in lo[2]..=hi[2] {
            for j in lo[1]..=hi[1] {
                for i in lo[0]..=hi[0] {
                    let c = i + self.dims[0] * (j + self.dims[1] * k);
                    for &f in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
                        let fb = &self.boxes[f as usize];
                        if (fb[0].x > shi.x)
                            | (fb[0].y > shi.y)
                            | (fb[0].z > shi.z)
                            | (fb[1].x < slo.x)
                            | (fb[1].y < slo.y)
                            | (fb[1].z < slo.z)
                        {
                            continue;
                        }
                        // a face spans several cells: test it once per query
                        let mark = &mut scratch.marks[f as usize];
                        if *mark == query {
                            continue;
                        }
                        *mark = query;
                        let plane = &self.planes[f as usize];
                        let Some((t, u, v)) = plane.crossing(&p, &q) else { continue };
                        let tri = self.faces[f as usize];
                        if tri.contains(&vp) || tri.contains(&vq) {
                            continue;
                        }
                        let better = match best {
                            None => true,
                            Some((bt, bf, _, _)) => t < bt || (t == bt && f < bf),
                        };
                        if better {
                            best = Some((t, f, u, v));
                        }
                    }
                }
            }
        }
        let (t, f, u, v) = best?;
        let tri = self.faces[f as usize];
        let (u, v) = (u.clamp(0.0, 1.0), v.clamp(0.0, 1.0));
        let w0 = (1.0 - u - v).max(0.0);
        let n = normals[tri[0] as usize] * w0 + normals[tri[1] as usize] * u + normals[tri[2] as usize] * v;
        let n = n.try_normalize(0.0).unwrap_or_else(|| {
            let [a, b, c] = tri.map(|v| x[v as usize]);
            (b - a).cross(&(c - a)).normalize()
        });
        Some((t, p + (q - p) * t.clamp(0.0, 1.0), n))
    }
}

/// Calls `f` on the index of every cell of the grid box `lo..=hi` (x fastest).
fn for_cells(dims: [usize; 3], lo: [usize; 3], hi: [usize; 3], mut f: impl FnMut(usize)) {
    for k in lo[2]..=hi[2] {
        for j in lo[1]..=hi[1] {
            for i in lo[0]..=hi[0] {
                f(i + dims[0] * (j + dims[1] * k));
            }
        }
    }
}

/// A triangle `(a, b, c)` prepared for segment tests: its plane `n . x = n . a` (`n = (b - a)
/// x (c - a)`) and the dual basis `g1, g2` of its edges (`(x - a) . g1 = u`, `(x - a) . g2 =
/// v` for `x = a + u (b - a) + v (c - a)` in the plane).
#[derive(Debug, Clone, Copy)]
struct FacePlane {
    a: Vector3<f64>,
    n: Vector3<f64>,
    g1: Vector3<f64>,
    g2: Vector3<f64>,
}

impl FacePlane {
    fn new([a, b, c]: [Vector3<f64>; 3]) -> Self {
        let (e1, e2) = (b - a, c - a);
        let n = e1.cross(&e2);
        let n2 = n.norm_squared();
        Self { a, n, g1: e2.cross(&n) / n2, g2: n.cross(&e1) / n2 }
    }

    /// Where segment `p -> q` crosses the triangle, accepting crossings within
    /// [`SEGMENT_TOL`] of its edges and of the segment's ends: `(t, u, v)` with the point
    /// `p + t (q - p) = a + u (b - a) + v (c - a)`. `None` for a segment in or parallel to
    /// the plane, and for a degenerate triangle.
    #[inline]
    fn crossing(&self, p: &Vector3<f64>, q: &Vector3<f64>) -> Option<(f64, f64, f64)> {
        let sp = self.n.dot(&(p - self.a));
        let sq = self.n.dot(&(q - self.a));
        let denom = sp - sq;
        // both ends clearly on one side (t outside [-tol, 1 + tol]), or parallel
        if (sp * sq > 0.0 && sp.abs().min(sq.abs()) > SEGMENT_TOL * denom.abs()) || denom == 0.0 {
            return None;
        }
        let t = sp / denom;
        if !((-SEGMENT_TOL..=1.0 + SEGMENT_TOL).contains(&t)) {
            return None;
        }
        let r = p + (q - p) * t - self.a;
        let (u, v) = (r.dot(&self.g1), r.dot(&self.g2));
        // written so that NaN (a degenerate triangle) rejects
        if u >= -SEGMENT_TOL && v >= -SEGMENT_TOL && u + v <= 1.0 + SEGMENT_TOL {
            Some((t, u, v))
        } else {
            None
        }
    }
}

/// Crossing of segment `p -> q` with triangle `tri`: see `FacePlane::crossing`.
#[cfg(test)]
fn segment_triangle(p: Vector3<f64>, q: Vector3<f64>, tri: [Vector3<f64>; 3]) -> Option<(f64, f64, f64)> {
    FacePlane::new(tri).crossing(&p, &q)
}

/// Per-vertex scratch of one (P, Q) pair.
#[derive(Debug, Clone, Copy, Default)]
struct Slot {
    /// The pair this slot was last written for.
    stamp: u32,
    /// Index of the point in the pair's lists.
    local: u32,
}

/// Per-task scratch of the parallel loop over pairs.
#[derive(Debug, Clone, Default)]
struct Scratch {
    slots: Vec<Slot>,
    stamp: u32,
    marks: Marks,
}

/// The query that last tested each face of a surface, and the current query's number.
#[derive(Debug, Clone, Default)]
struct Marks {
    marks: Vec<u32>,
    query: u32,
}

/// The penetration depth stage, reusable across frames: the bodies' edges and boundary
/// faces (built once) and scratch arrays.
#[derive(Debug, Clone)]
pub struct Penetration {
    topo: Topology,
    normals: Vec<Vector3<f64>>,
}

/// Level of a point not yet reached by the breadth-first propagation.
const UNVISITED: u32 = u32::MAX;

impl Penetration {
    /// Builds the edges and boundary faces of the bodies' tet meshes (validated as in
    /// [`Bodies::validate`]).
    pub fn try_new(tets: &[[u32; 4]], tet_body: &[u32], vertex_body: &[u32]) -> Result<Self> {
        crate::validate_topology(tets, tet_body, vertex_body)?;
        let n = vertex_body.len();
        Ok(Self { topo: Topology::new(tets, tet_body, n), normals: vec![Vector3::zeros(); n] })
    }

    /// Depths and directions of the penetrating points `hits` (from [`SpatialHash::detect`]
    /// on the same bodies) at `bodies.positions`.
    pub fn compute(&mut self, bodies: &Bodies, hits: &[PointHit]) -> Result<Contacts> {
        let (nv, nt) = (self.topo.vertex_count, self.topo.tet_count);
        if bodies.positions.len() != nv {
            return Err(Error::ShapeMismatch {
                what: "positions",
                expected: nv,
                got: bodies.positions.len(),
            });
        }
        if bodies.tets.len() != nt {
            return Err(Error::ShapeMismatch { what: "tets", expected: nt, got: bodies.tets.len() });
        }
        if let Some(h) = hits.iter().find(|h| h.vertex as usize >= nv || h.tet as usize >= nt) {
            return Err(Error::IndexOutOfRange {
                what: "hit (vertex or tet)".into(),
                index: h.vertex as usize,
                len: nv,
            });
        }
        let x = bodies.positions;
        // (P, Q, vertex, hit)
        let mut rows: Vec<(u32, u32, u32, u32)> = hits
            .iter()
            .enumerate()
            .map(|(i, h)| {
                (bodies.vertex_body[h.vertex as usize], bodies.tet_body[h.tet as usize], h.vertex, i as u32)
            })
            .collect();
        rows.sort_unstable();
        // pairs (P, Q) as ranges of rows
        let mut pairs: Vec<std::ops::Range<usize>> = Vec::new();
        let mut i = 0;
        while i < rows.len() {
            let mut j = i + 1;
            while j < rows.len() && rows[j].0 == rows[i].0 && rows[j].1 == rows[i].1 {
                j += 1;
            }
            pairs.push(i..j);
            i = j;
        }
        // Q's surfaces first (each writes the normals of its own boundary vertices only)
        let mut qs: Vec<u32> = rows.iter().map(|r| r.1).collect();
        qs.sort_unstable();
        qs.dedup();
        let mut surfaces: HashMap<u32, Surface> = HashMap::with_capacity(qs.len());
        for &q in &qs {
            surfaces.insert(q, Surface::build(&self.topo, q, x, &mut self.normals));
        }
        // then the pairs in parallel, each from its own scratch, gathered in pair order
        let (topo, normals) = (&self.topo, &self.normals);
        let per_pair: Vec<Vec<Resolved>> = pairs
            .par_iter()
            .map_init(
                || Scratch { slots: vec![Slot::default(); nv], ..Default::default() },
                |scratch, r| {
                    let pts: Vec<u32> = rows[r.clone()].iter().map(|row| row.2).collect();
                    pair_depths(topo, scratch, &surfaces[&rows[r.start].1], normals, x, &pts)
                },
            )
            .collect();
        let mut out: Vec<(u32, u32, f64, Vector3<f64>, u32)> = Vec::with_capacity(rows.len());
        let mut unresolved = Vec::new();
        for (r, res) in pairs.iter().zip(per_pair) {
            for (row, res) in rows[r.clone()].iter().zip(res) {
                match res {
                    Some((d, dir)) => out.push((row.2, row.1, d, dir, row.3)),
                    None => unresolved.push((row.2, row.1)),
                }
            }
        }
        out.sort_unstable_by_key(|r| (r.0, r.1));
        unresolved.sort_unstable();
        let mut c = Contacts { unresolved, ..Default::default() };
        for (p, q, d, dir, h) in out {
            c.particles.push(p);
            c.bodies.push(q);
            c.depths.push(d);
            c.directions.push(dir);
            c.tets.push(hits[h as usize].tet);
            c.weights.push(hits[h as usize].weights);
        }
        Ok(c)
    }
}

/// A point's `(depth, direction)`, `None` where unresolved.
type Resolved = Option<(f64, Vector3<f64>)>;

/// Stages 2-4 for one pair: `pts` (ascending) are P's points inside Q. Returns
/// `(depth, direction)` per point, `None` where unresolved.
fn pair_depths(
    topo: &Topology,
    scratch: &mut Scratch,
    surface: &Surface,
    normals: &[Vector3<f64>],
    x: &[Vector3<f64>],
    pts: &[u32],
) -> Vec<Resolved> {
    let Scratch { slots, stamp, marks } = scratch;
    *stamp = stamp.wrapping_add(1);
    if *stamp == 0 {
        slots.fill(Slot::default());
        *stamp = 1;
    }
    let s = *stamp;
    for (k, &v) in pts.iter().enumerate() {
        slots[v as usize] = Slot { stamp: s, local: k as u32 };
    }
    let slots = &*slots;
    let local = |slots: &[Slot], v: u32| {
        let sl = slots[v as usize];
        (sl.stamp == s).then_some(sl.local as usize)
    };
    let mut depth = vec![0.0; pts.len()];
    let mut dir = vec![Vector3::zeros(); pts.len()];
    let mut level = vec![UNVISITED; pts.len()];
    let mut frontier = Vec::new();
    // stages 2 and 3: border points
    for (k, &p) in pts.iter().enumerate() {
        let xp = x[p as usize];
        let (mut sw, mut swd, mut swn) = (0.0, 0.0, Vector3::zeros());
        let mut coincident: Option<Vector3<f64>> = None;
        let mut nearest: Option<(f64, Vector3<f64>)> = None;
        for &u in topo.neighbours(p) {
            if local(slots, u).is_some() {
                continue;
            }
            let Some((_, xi, ni)) = surface.crossing(x, normals, marks, (p, u)) else { continue };
            let r2 = (xi - xp).norm_squared();
            if r2 <= 1e-300 {
                coincident.get_or_insert(ni);
                continue;
            }
            if nearest.is_none_or(|(d, _)| r2 < d) {
                nearest = Some((r2, ni));
            }
            let w = 1.0 / r2;
            sw += w;
            swd += w * (xi - xp).dot(&ni);
            swn += ni * w;
        }
        if let Some(n) = coincident {
            (depth[k], dir[k], level[k]) = (0.0, n, 0);
        } else if let Some((_, n0)) = nearest {
            depth[k] = (swd / sw).max(0.0);
            dir[k] = swn.try_normalize(0.0).unwrap_or(n0);
            level[k] = 0;
        }
        if level[k] == 0 {
            frontier.push(k);
        }
    }
    // stage 4: breadth-first propagation, level by level
    let mut lvl = 0;
    while !frontier.is_empty() {
        let mut next: Vec<usize> = Vec::new();
        for &k in &frontier {
            for &u in topo.neighbours(pts[k]) {
                if let Some(m) = local(slots, u)
                    && level[m] == UNVISITED
                {
                    next.push(m);
                }
            }
        }
        next.sort_unstable();
        next.dedup();
        lvl += 1;
        for &m in &next {
            let xp = x[pts[m] as usize];
            let (mut sw, mut swd, mut swr) = (0.0, 0.0, Vector3::zeros());
            let mut nearest: Option<(f64, Vector3<f64>)> = None;
            for &u in topo.neighbours(pts[m]) {
                let Some(i) = local(slots, u) else { continue };
                if level[i] >= lvl {
                    continue; // unvisited or in this level
                }
                let xi = x[u as usize];
                let r2 = (xi - xp).norm_squared().max(1e-300);
                let w = 1.0 / r2;
                sw += w;
                swd += w * ((xi - xp).dot(&dir[i]) + depth[i]);
                swr += dir[i] * w;
                if nearest.is_none_or(|(d, _)| r2 < d) {
                    nearest = Some((r2, dir[i]));
                }
            }
            let (_, r0) = nearest.expect("a point of level k+1 has a neighbour in level k");
            depth[m] = (swd / sw).max(0.0);
            dir[m] = swr.try_normalize(0.0).unwrap_or(r0);
        }
        for &m in &next {
            level[m] = lvl;
        }
        frontier = next;
    }
    (0..pts.len()).map(|k| (level[k] != UNVISITED).then(|| (depth[k], dir[k]))).collect()
}

/// One-shot penetration depth: hash detection with `config`, then [`Penetration::compute`].
///
/// ```
/// use hooke_collide::{penetration, scenes::SceneBuilder, Config};
/// use nalgebra::Vector3;
/// let mut s = SceneBuilder::new();
/// s.add_cube_grid([4, 4, 4], Vector3::new(-1.0, -1.0, -1.0), 0.5); // Q = [-1, 1]^3
/// s.add_cube_grid([2, 2, 2], Vector3::new(-0.5, 0.9, -0.5), 0.5); // P, 0.1 deep below y = 1
/// let c = penetration(&s.bodies(), &Config::default()).unwrap();
/// // rows of P (body 1) in Q (body 0): P's bottom layer, 0.1 deep, pushed out along +y
/// let rows: Vec<usize> = (0..c.len()).filter(|&i| c.bodies[i] == 0).collect();
/// assert_eq!(rows.len(), 9);
/// for i in rows {
///     assert!((c.depths[i] - 0.1).abs() < 1e-9);
///     assert!((c.directions[i] - Vector3::y()).norm() < 1e-9);
/// }
/// ```
pub fn penetration(bodies: &Bodies, config: &Config) -> Result<Contacts> {
    bodies.validate()?;
    config.validate()?;
    let hits = SpatialHash::new().detect_unchecked(bodies, config);
    Penetration::try_new(bodies.tets, bodies.tet_body, bodies.vertex_body)?.compute(bodies, &hits)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenes::SceneBuilder;

    #[test]
    fn segment_triangle_agrees_with_a_direct_solve() {
        use crate::scenes::Lcg;
        let mut rng = Lcg::new(8);
        let mut found = 0;
        for _ in 0..2000 {
            let tri = [rng.vec3(1.0), rng.vec3(1.0), rng.vec3(1.0)];
            let (p, q) = (rng.vec3(1.0), rng.vec3(1.0));
            // solve p + t (q - p) = a + u e1 + v e2 directly
            let m = nalgebra::Matrix3::from_columns(&[p - q, tri[1] - tri[0], tri[2] - tri[0]]);
            let Some(sol) = m.try_inverse().map(|inv| inv * (p - tri[0])) else { continue };
            let (t, u, v) = (sol.x, sol.y, sol.z);
            let margin = [t, 1.0 - t, u, v, 1.0 - u - v].into_iter().fold(f64::INFINITY, f64::min);
            if margin.abs() < 1e-6 {
                continue;
            }
            let got = segment_triangle(p, q, tri);
            assert_eq!(got.is_some(), margin > 0.0);
            if let Some((gt, gu, gv)) = got {
                assert!((gt - t).abs() < 1e-9 && (gu - u).abs() < 1e-9 && (gv - v).abs() < 1e-9);
                found += 1;
            }
        }
        assert!(found > 50, "{found}");
    }

    #[test]
    fn segment_triangle_finds_the_crossing() {
        let tri = [Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0), Vector3::new(0.0, 1.0, 0.0)];
        let (t, u, v) =
            segment_triangle(Vector3::new(0.2, 0.3, -1.0), Vector3::new(0.2, 0.3, 3.0), tri).unwrap();
        assert!((t - 0.25).abs() < 1e-15 && (u - 0.2).abs() < 1e-15 && (v - 0.3).abs() < 1e-15);
        assert!(segment_triangle(Vector3::new(0.8, 0.8, -1.0), Vector3::new(0.8, 0.8, 1.0), tri).is_none());
        assert!(segment_triangle(Vector3::new(0.2, 0.2, 1.0), Vector3::new(0.2, 0.2, 2.0), tri).is_none());
    }

    #[test]
    fn boundary_faces_point_outward() {
        let mut s = SceneBuilder::new();
        s.add_cube_grid([2, 3, 1], Vector3::zeros(), 1.0);
        let topo = Topology::new(&s.tets, &s.tet_body, s.positions.len());
        let mut normals = vec![Vector3::zeros(); s.positions.len()];
        let surf = Surface::build(&topo, 0, &s.positions, &mut normals);
        assert_eq!(surf.faces.len(), 2 * 2 * (6 + 2 + 3));
        let centre = Vector3::new(1.0, 1.5, 0.5);
        let mut volume = 0.0;
        for f in &surf.faces {
            let [a, b, c] = f.map(|v| s.positions[v as usize]);
            volume += a.dot(&b.cross(&c)) / 6.0;
            let n = (b - a).cross(&(c - a));
            assert!(n.dot(&((a + b + c) / 3.0 - centre)) > 0.0);
        }
        assert!((volume - 6.0).abs() < 1e-12);
        for &v in &topo.boundary_vertices[0] {
            assert!((normals[v as usize].norm() - 1.0).abs() < 1e-12);
        }
    }
}
