//! Stage 2 of the consistent penetration depth (seed part 13, collision response;
//! Heidelberger et al. 2004): where an edge of P leaving Q crosses Q's surface.
//!
//! - [`Surface`]: body Q's boundary at the current positions: its faces oriented outward
//!   (counter-clockwise seen from outside), the unit area-weighted vertex normals, and a
//!   uniform grid over the faces' bounding boxes.
//! - `Surface::crossing`: the exact crossing of a segment with the surface nearest the
//!   segment's start, with the normal there interpolated barycentrically from the vertex
//!   normals; faces that contain an end of the segment are ignored.
//! - `FacePlane`: one triangle prepared for segment tests (its plane and the dual basis of
//!   its edges), accepting crossings within `SEGMENT_TOL` of its edges and of the segment's
//!   ends.

use nalgebra::Vector3;

use crate::penetration::topology::Topology;

/// Body Q's boundary at the current positions: outward faces, unit vertex normals and a
/// uniform grid over the faces.
#[derive(Debug, Clone, Default)]
pub(super) struct Surface {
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
    /// Body `body`'s surface at positions `x`; writes the unit area-weighted normals of its
    /// boundary vertices into `normals` (and no other entry).
    pub(super) fn build(
        topo: &Topology,
        body: u32,
        x: &[Vector3<f64>],
        normals: &mut [Vector3<f64>],
    ) -> Self {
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
    pub(super) fn crossing(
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

/// The query that last tested each face of a surface, and the current query's number.
#[derive(Debug, Clone, Default)]
pub(super) struct Marks {
    marks: Vec<u32>,
    query: u32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::penetration::topology::Topology;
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
