//! Closest points on a triangle surface: a bounding-box hierarchy over the triangles searched
//! branch and bound, with Ericson's exact point-triangle closest point (Real-Time Collision
//! Detection, 5.1.5).
//!
//! ```
//! use hooke_core::mesh::{closest::ClosestPoint, shapes};
//! use nalgebra::Vector3;
//! let cube = ClosestPoint::new(&shapes::cuboid([2.0, 2.0, 2.0]).unwrap());
//! let (c, d) = cube.closest(&Vector3::new(3.0, 0.5, -0.25));
//! assert!((c - Vector3::new(1.0, 0.5, -0.25)).norm() < 1e-12 && (d - 2.0).abs() < 1e-12);
//! ```

use nalgebra::Vector3;

use crate::mesh::TriMesh;

const LEAF: usize = 4;

#[derive(Debug, Clone)]
struct Node {
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    /// Leaf: triangle range; inner: the two children.
    start: u32,
    end: u32,
    leaf: bool,
}

/// A surface prepared for closest-point queries.
#[derive(Debug, Clone)]
pub struct ClosestPoint {
    tris: Vec<[Vector3<f64>; 3]>,
    nodes: Vec<Node>,
}

impl ClosestPoint {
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

    /// The closest point of the surface to `p` and its distance (`p` itself and infinity for a
    /// surface without triangles).
    pub fn closest(&self, p: &Vector3<f64>) -> (Vector3<f64>, f64) {
        let mut best = (*p, f64::INFINITY);
        if self.nodes.is_empty() {
            return best;
        }
        let mut best2 = f64::INFINITY;
        let mut stack = vec![0u32];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            if box_distance2(&node.lo, &node.hi, p) >= best2 {
                continue;
            }
            if node.leaf {
                for t in &self.tris[node.start as usize..node.end as usize] {
                    let c = closest_on_triangle(p, t);
                    let d2 = (c - p).norm_squared();
                    if d2 < best2 {
                        best2 = d2;
                        best.0 = c;
                    }
                }
            } else {
                // the nearer child last, so that it is searched first
                let (a, b) = (node.start, node.end);
                let da = box_distance2(&self.nodes[a as usize].lo, &self.nodes[a as usize].hi, p);
                let db = box_distance2(&self.nodes[b as usize].lo, &self.nodes[b as usize].hi, p);
                if da < db {
                    stack.extend([b, a]);
                } else {
                    stack.extend([a, b]);
                }
            }
        }
        best.1 = best2.sqrt();
        best
    }
}

fn box_distance2(lo: &Vector3<f64>, hi: &Vector3<f64>, p: &Vector3<f64>) -> f64 {
    (0..3).map(|a| (lo[a] - p[a]).max(p[a] - hi[a]).max(0.0).powi(2)).sum()
}

fn build(tris: &mut [[Vector3<f64>; 3]], start: usize, end: usize, nodes: &mut Vec<Node>) -> u32 {
    let (mut lo, mut hi) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
    for t in &tris[start..end] {
        for v in t {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
    }
    let id = nodes.len() as u32;
    nodes.push(Node { lo, hi, start: start as u32, end: end as u32, leaf: true });
    if end - start <= LEAF {
        return id;
    }
    let axis = (hi - lo).imax();
    let key = |t: &[Vector3<f64>; 3]| t[0][axis] + t[1][axis] + t[2][axis];
    let mid = (start + end) / 2;
    tris[start..end].select_nth_unstable_by(mid - start, |a, b| key(a).total_cmp(&key(b)));
    let left = build(tris, start, mid, nodes);
    let right = build(tris, mid, end, nodes);
    nodes[id as usize] = Node { lo, hi, start: left, end: right, leaf: false };
    id
}

/// The point of triangle `t` closest to `p`.
pub fn closest_on_triangle(p: &Vector3<f64>, t: &[Vector3<f64>; 3]) -> Vector3<f64> {
    let [a, b, c] = t;
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return *a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return *b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return *c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    #[test]
    fn closest_points_equal_brute_force() {
        let s = shapes::torus(1.0, 0.3, 24, 12).unwrap();
        let q = ClosestPoint::new(&s);
        let mut z = 7u64;
        let mut rnd = || {
            z = z.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (z >> 11) as f64 / (1u64 << 53) as f64 * 3.0 - 1.5
        };
        for _ in 0..300 {
            let p = Vector3::new(rnd(), rnd(), rnd());
            let (c, d) = q.closest(&p);
            let brute = s
                .triangles
                .iter()
                .map(|t| (closest_on_triangle(&p, &t.map(|k| s.vertices[k as usize])) - p).norm())
                .fold(f64::INFINITY, f64::min);
            assert!((d - brute).abs() < 1e-12, "{d} vs {brute}");
            assert!(((c - p).norm() - d).abs() < 1e-12);
        }
    }

    #[test]
    fn closest_on_triangle_is_the_minimiser() {
        // every region of the triangle: against a dense sampling of it
        let t = [Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.2, 0.0), Vector3::new(0.3, 1.0, 0.4)];
        for p in [
            Vector3::new(-1.0, -1.0, 0.5),
            Vector3::new(2.0, 0.0, 0.1),
            Vector3::new(0.2, 2.0, 1.0),
            Vector3::new(0.5, -1.0, 0.0),
            Vector3::new(0.9, 0.9, 0.0),
            Vector3::new(-0.5, 0.5, 0.3),
            Vector3::new(0.4, 0.4, 1.0),
        ] {
            let c = closest_on_triangle(&p, &t);
            let mut best = f64::INFINITY;
            for i in 0..=200 {
                for j in 0..=(200 - i) {
                    let (u, v) = (i as f64 / 200.0, j as f64 / 200.0);
                    let q = t[0] + (t[1] - t[0]) * u + (t[2] - t[0]) * v;
                    best = best.min((q - p).norm());
                }
            }
            assert!((c - p).norm() <= best + 1e-12 && (c - p).norm() > best - 1e-2, "{p}");
        }
    }
}
