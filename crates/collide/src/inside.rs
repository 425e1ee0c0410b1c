//! A point in a tet (seed part 12, collision detection): the record of a vertex found inside
//! a tet ([`PointHit`]), the barycentric weights of a point in a tet, the inside test with
//! its tolerance, and the tets' bounding boxes that bound what the test can accept.

use nalgebra::{Matrix3, Vector3};

/// A vertex found inside a tet of another body (or of its own body, with self-collisions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointHit {
    /// The penetrating vertex.
    pub vertex: u32,
    /// The tet that contains it.
    pub tet: u32,
    /// Its barycentric coordinates in that tet (sum 1, each `>= -eps`).
    pub weights: [f64; 4],
}

/// What the inside test of one tet needs: its first vertex and the inverse of its edge
/// matrix `[b - a, c - a, d - a]`. `None` for a degenerate (flat) tet, which contains nothing.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TetFrame {
    a: Vector3<f64>,
    inv: Matrix3<f64>,
}

impl TetFrame {
    /// The frame of the tet with vertices `x`; `None` for a degenerate tet.
    #[inline]
    pub(crate) fn new(x: [Vector3<f64>; 4]) -> Option<Self> {
        let m = Matrix3::from_columns(&[x[1] - x[0], x[2] - x[0], x[3] - x[0]]);
        let det = m.determinant();
        if !(det.is_finite() && det != 0.0) {
            return None;
        }
        m.try_inverse().map(|inv| Self { a: x[0], inv })
    }
    /// Barycentric weights of `p` (sum 1 up to rounding).
    #[inline]
    pub(crate) fn weights(&self, p: &Vector3<f64>) -> [f64; 4] {
        let l = self.inv * (p - self.a);
        [1.0 - l.x - l.y - l.z, l.x, l.y, l.z]
    }
}

/// Whether all four weights are `>= -eps` (`min4(w) >= -eps` for finite weights, without
/// `f64::min`'s NaN handling and without branches).
#[inline]
pub(crate) fn inside(w: &[f64; 4], eps: f64) -> bool {
    (w[0] >= -eps) & (w[1] >= -eps) & (w[2] >= -eps) & (w[3] >= -eps)
}

/// The smallest of four weights.
#[inline]
pub(crate) fn min4(w: &[f64; 4]) -> f64 {
    w[0].min(w[1]).min(w[2]).min(w[3])
}

/// The bounding box of a tet, grown by `4 eps` times its extent so that every point the
/// barycentric test (`weights >= -eps`) accepts lies in it.
#[inline]
pub(crate) fn tet_aabb(x: &[Vector3<f64>; 4], eps: f64) -> [Vector3<f64>; 2] {
    let lo = x[0].inf(&x[1]).inf(&x[2].inf(&x[3]));
    let hi = x[0].sup(&x[1]).sup(&x[2].sup(&x[3]));
    let grow = (hi - lo) * (4.0 * eps);
    [lo - grow, hi + grow]
}

/// Whether `p` lies in box `b` (without short-circuits: one well-predicted branch instead of
/// six poorly predicted ones).
#[inline]
pub(crate) fn in_box(p: &Vector3<f64>, b: &[Vector3<f64>; 2]) -> bool {
    (p.x >= b[0].x) & (p.y >= b[0].y) & (p.z >= b[0].z) & (p.x <= b[1].x) & (p.y <= b[1].y) & (p.z <= b[1].z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenes::Lcg;

    #[test]
    fn barycentric_weights_reconstruct_the_point() {
        let mut rng = Lcg::new(3);
        for _ in 0..100 {
            let x = [rng.vec3(1.0), rng.vec3(1.0), rng.vec3(1.0), rng.vec3(1.0)];
            let f = TetFrame::new(x).unwrap();
            let p = rng.vec3(1.0);
            let w = f.weights(&p);
            let q: Vector3<f64> = (0..4).map(|i| x[i] * w[i]).sum();
            assert!((p - q).norm() < 1e-9, "{p} {q}");
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }
}
