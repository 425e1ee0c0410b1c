//! The generalised winding number (Jacobson et al. 2013): the signed solid angle a surface
//! subtends at a point, over 4 pi. It is 1 inside a closed outward surface and 0 outside, and
//! it degrades gracefully on scans with holes (about 1/2 near a hole, close to 1 deeper in),
//! which parity-of-crossings tests do not.
//!
//! Far triangles are summed as one dipole per cluster of a bounding volume hierarchy (the
//! first- and second-order terms of Barill et al. 2018's fast winding numbers): a cluster with area vector
//! `A = sum (b - a) x (c - a) / 2` and centre `c` seen from `p` subtends about
//! `A . (c - p) / |c - p|^3`, plus the second-order term of the triangles' spread about `c`; clusters closer than [`FAR`] times their radius are opened, and
//! leaves are summed exactly. Nearby triangles are thus always exact; the far field is off by up
//! to a few percent (about 5% at the centre of an icosphere, where every cluster errs the same
//! way), far below what moves a point across the `1/2` threshold.
//!
//! ```
//! use hooke_core::mesh::{shapes, winding::WindingNumber};
//! use nalgebra::Vector3;
//! let w = WindingNumber::new(&shapes::sphere(1.0, 3).unwrap());
//! assert!((w.at(&Vector3::new(0.2, 0.1, 0.0)) - 1.0).abs() < 0.06);
//! assert!(w.at(&Vector3::new(3.0, 0.0, 0.0)).abs() < 0.06);
//! ```

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use crate::mesh::TriMesh;
use crate::mesh::closest::closest_on_triangle;

/// A cluster is summed as a dipole when the point is farther than `FAR` times its radius.
pub const FAR: f64 = 2.5;
const LEAF: usize = 8;

#[derive(Debug, Clone)]
struct Node {
    centre: Vector3<f64>,
    area: Vector3<f64>,
    /// Second moment `sum (x_t - centre) a_t^T` of the triangles' area vectors `a_t` at centroids `x_t`.
    moment: Matrix3<f64>,
    radius: f64,
    /// Leaf: triangle range; inner: `start` is the left child, `end` the right child.
    start: u32,
    end: u32,
    leaf: bool,
}

/// A surface prepared for fast winding-number queries.
#[derive(Debug, Clone)]
pub struct WindingNumber {
    tris: Vec<[Vector3<f64>; 3]>,
    nodes: Vec<Node>,
}

/// Exact solid angle of the triangle `(a, b, c)` seen from the origin (van Oosterom and
/// Strackee 1983), positive when the triangle's right-hand normal points away from the origin.
#[inline]
pub fn solid_angle(a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>) -> f64 {
    let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
    let det = a.dot(&b.cross(c));
    let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    2.0 * det.atan2(den)
}

impl WindingNumber {
    /// Builds the hierarchy over the surface's triangles.
    pub fn new(surface: &TriMesh) -> Self {
        let mut tris: Vec<[Vector3<f64>; 3]> =
            surface.triangles.iter().map(|t| t.map(|k| surface.vertices[k as usize])).collect();
        let mut nodes = Vec::with_capacity(2 * tris.len() / LEAF + 1);
        if !tris.is_empty() {
            let n = tris.len();
            build(&mut tris, 0, n, &mut nodes);
        }
        Self { tris, nodes }
    }

    /// The winding number at `p`.
    pub fn at(&self, p: &Vector3<f64>) -> f64 {
        if self.nodes.is_empty() {
            return 0.0;
        }
        let mut sum = 0.0;
        let mut stack = [0u32; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            let d = node.centre - p;
            let dist2 = d.norm_squared();
            if dist2 > FAR * FAR * node.radius * node.radius {
                let r3 = dist2 * dist2.sqrt();
                let second = node.moment.trace() / r3 - 3.0 * d.dot(&(node.moment * d)) / (r3 * dist2);
                sum += node.area.dot(&d) / r3 + second;
            } else if node.leaf {
                for t in &self.tris[node.start as usize..node.end as usize] {
                    sum += solid_angle(&(t[0] - p), &(t[1] - p), &(t[2] - p));
                }
            } else {
                stack[top] = node.start;
                stack[top + 1] = node.end;
                top += 2;
            }
        }
        sum / (4.0 * std::f64::consts::PI)
    }

    /// The winding number at every point (in parallel; the same bits on any thread count).
    pub fn at_all(&self, points: &[Vector3<f64>]) -> Vec<f64> {
        points.par_iter().with_min_len(256).map(|p| self.at(p)).collect()
    }

    /// The closest point of the surface to `p` and its distance (`p` itself and infinity for
    /// a surface without triangles): the same hierarchy searched branch and bound, a cluster
    /// skipped when its bounding sphere is farther than the best triangle so far.
    ///
    /// ```
    /// use hooke_core::mesh::{shapes, winding::WindingNumber};
    /// use nalgebra::Vector3;
    /// let cube = WindingNumber::new(&shapes::cuboid([2.0, 2.0, 2.0]).unwrap());
    /// let (c, d) = cube.closest(&Vector3::new(3.0, 0.5, -0.25));
    /// assert!((c - Vector3::new(1.0, 0.5, -0.25)).norm() < 1e-12 && (d - 2.0).abs() < 1e-12);
    /// ```
    pub fn closest(&self, p: &Vector3<f64>) -> (Vector3<f64>, f64) {
        let (mut best, mut best2) = (*p, f64::INFINITY);
        if self.nodes.is_empty() {
            return (best, best2);
        }
        // the smallest squared distance from p to a node's bounding sphere
        let bound = |n: u32| {
            let node = &self.nodes[n as usize];
            ((node.centre - p).norm() - node.radius).max(0.0).powi(2)
        };
        let mut stack = vec![0u32];
        while let Some(n) = stack.pop() {
            if bound(n) >= best2 {
                continue;
            }
            let node = &self.nodes[n as usize];
            if node.leaf {
                for t in &self.tris[node.start as usize..node.end as usize] {
                    let c = closest_on_triangle(p, t);
                    let d2 = (c - p).norm_squared();
                    if d2 < best2 {
                        (best, best2) = (c, d2);
                    }
                }
            } else if bound(node.start) < bound(node.end) {
                stack.extend([node.end, node.start]); // the nearer child is searched first
            } else {
                stack.extend([node.start, node.end]);
            }
        }
        (best, best2.sqrt())
    }
}

/// Builds the subtree over `tris[start..end]`, returns its node index.
fn build(tris: &mut [[Vector3<f64>; 3]], start: usize, end: usize, nodes: &mut Vec<Node>) -> u32 {
    let slice = &tris[start..end];
    let mut area = Vector3::zeros();
    let mut weighted = Vector3::zeros();
    let mut total = 0.0;
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for t in slice {
        let a = (t[1] - t[0]).cross(&(t[2] - t[0])) / 2.0;
        let c = (t[0] + t[1] + t[2]) / 3.0;
        area += a;
        weighted += a.norm() * c;
        total += a.norm();
        lo = lo.inf(&c);
        hi = hi.sup(&c);
    }
    let centre = if total > 0.0 { weighted / total } else { (lo + hi) / 2.0 };
    let moment = slice.iter().fold(Matrix3::zeros(), |m, t| {
        let a = (t[1] - t[0]).cross(&(t[2] - t[0])) / 2.0;
        m + ((t[0] + t[1] + t[2]) / 3.0 - centre) * a.transpose()
    });
    let radius = slice.iter().flat_map(|t| t.iter()).map(|v| (v - centre).norm()).fold(0.0, f64::max);
    let index = nodes.len() as u32;
    nodes.push(Node { centre, area, moment, radius, start: start as u32, end: end as u32, leaf: true });
    if end - start > LEAF {
        let axis = (hi - lo).imax();
        let mid = (start + end) / 2;
        let key = |t: &[Vector3<f64>; 3]| t[0][axis] + t[1][axis] + t[2][axis];
        tris[start..end].select_nth_unstable_by(mid - start, |a, b| key(a).total_cmp(&key(b)));
        let left = build(tris, start, mid, nodes);
        let right = build(tris, mid, end, nodes);
        let node = &mut nodes[index as usize];
        node.leaf = false;
        node.start = left;
        node.end = right;
    }
    index
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    fn brute(surface: &TriMesh, p: &Vector3<f64>) -> f64 {
        surface
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|k| surface.vertices[k as usize] - p);
                solid_angle(&a, &b, &c)
            })
            .sum::<f64>()
            / (4.0 * std::f64::consts::PI)
    }

    #[test]
    fn hierarchy_matches_the_exact_sum_inside_outside_and_near_the_surface() {
        let s = shapes::torus(1.0, 0.3, 64, 32).unwrap();
        let w = WindingNumber::new(&s);
        let mut worst: f64 = 0.0;
        for k in 0..400 {
            let t = k as f64 * 0.7813;
            let p = Vector3::new(1.6 * t.sin(), 0.5 * (1.3 * t).cos(), 1.6 * (0.9 * t).cos());
            let (fast, exact) = (w.at(&p), brute(&s, &p));
            worst = worst.max((fast - exact).abs());
            assert!((fast >= 0.5) == (exact >= 0.5), "classification differs at {p:?}: {fast} vs {exact}");
        }
        assert!(worst < 2e-2, "worst dipole error {worst}");
        eprintln!("worst dipole error {worst}");
        // in the tube and in the hole
        assert!(
            (w.at(&Vector3::new(1.0, 0.0, 0.0)) - 1.0).abs() < 2e-2,
            "{}",
            w.at(&Vector3::new(1.0, 0.0, 0.0))
        );
        assert!(w.at(&Vector3::zeros()).abs() < 2e-2);
    }

    #[test]
    fn a_surface_with_a_hole_still_classifies_its_interior() {
        let mut s = shapes::sphere(1.0, 3).unwrap();
        // remove the triangles near the north pole: a hole of about 15 degrees
        s.triangles.retain(|t| t.iter().all(|&k| s.vertices[k as usize].y < 0.97));
        assert!(s.boundary_edge_count() > 0);
        let w = WindingNumber::new(&s);
        assert!(w.at(&Vector3::new(0.0, 0.0, 0.0)) > 0.9);
        assert!(w.at(&Vector3::new(0.0, -0.8, 0.0)) > 0.9);
        assert!(w.at(&Vector3::new(0.0, 2.0, 0.0)).abs() < 0.1);
    }
}
