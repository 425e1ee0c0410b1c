//! Preconditioned conjugate gradients over any [`BlockOp`] ([`pcg`], its work vectors and how
//! it ends) and the block-Jacobi preconditioner ([`BlockJacobi`]).

use nalgebra::{Matrix3, Vector3};

use super::operator::{BlockOp, dot};

/// A preconditioner of [`pcg`]: `z = B r`, `B` symmetric positive definite.
pub(crate) trait BlockPrecond {
    fn apply(&mut self, op: &dyn BlockOp, r: &[Vector3<f64>], z: &mut [Vector3<f64>]);
}

/// Work vectors of [`pcg`].
#[derive(Debug, Clone, Default)]
pub(crate) struct CgWork {
    r: Vec<Vector3<f64>>,
    z: Vec<Vector3<f64>>,
    p: Vec<Vector3<f64>>,
    q: Vec<Vector3<f64>>,
}

/// How conjugate gradients ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum CgEnd {
    /// Converged, or stopped at the iteration cap: (iterations, relative residual).
    Done(u32, f64),
    /// `p^T A p <= 0` (or not finite) at this iteration and relative residual; `x` holds the
    /// last good iterate.
    Breakdown(u32, f64),
}

/// Preconditioned conjugate gradients on `op x = b` from the initial guess in `x`, until
/// `|b - A x| <= tolerance |b|` (recursive residual) or `max_iterations`.
pub(crate) fn pcg(
    op: &dyn BlockOp,
    pre: &mut dyn BlockPrecond,
    b: &[Vector3<f64>],
    x: &mut [Vector3<f64>],
    tolerance: f64,
    max_iterations: u32,
    w: &mut CgWork,
) -> CgEnd {
    let n = b.len();
    for v in [&mut w.r, &mut w.z, &mut w.p, &mut w.q] {
        v.resize(n, Vector3::zeros());
    }
    let b_norm = dot(b, b).sqrt();
    if b_norm == 0.0 {
        x.fill(Vector3::zeros());
        return CgEnd::Done(0, 0.0);
    }
    op.apply(x, &mut w.q);
    for ((r, b), q) in w.r.iter_mut().zip(b).zip(&w.q) {
        *r = b - q;
    }
    let mut res = dot(&w.r, &w.r).sqrt() / b_norm;
    if res <= tolerance {
        return CgEnd::Done(0, res);
    }
    pre.apply(op, &w.r, &mut w.z);
    w.p.copy_from_slice(&w.z);
    let mut rz = dot(&w.r, &w.z);
    for it in 1..=max_iterations {
        op.apply(&w.p, &mut w.q);
        let pq = dot(&w.p, &w.q);
        if !(pq > 0.0 && pq.is_finite() && rz.is_finite()) {
            return CgEnd::Breakdown(it, res);
        }
        let alpha = rz / pq;
        for ((x, r), (p, q)) in x.iter_mut().zip(w.r.iter_mut()).zip(w.p.iter().zip(&w.q)) {
            *x += p * alpha;
            *r -= q * alpha;
        }
        res = dot(&w.r, &w.r).sqrt() / b_norm;
        if res <= tolerance {
            return CgEnd::Done(it, res);
        }
        pre.apply(op, &w.r, &mut w.z);
        let rz_new = dot(&w.r, &w.z);
        let beta = rz_new / rz;
        rz = rz_new;
        for (p, z) in w.p.iter_mut().zip(&w.z) {
            *p = z + *p * beta;
        }
    }
    CgEnd::Done(max_iterations, res)
}

/// Block-Jacobi (or Jacobi, or none): a fixed block per row.
#[derive(Debug, Clone, Default)]
pub(crate) struct BlockJacobi {
    pub inverse: Vec<Matrix3<f64>>,
}

impl BlockPrecond for BlockJacobi {
    fn apply(&mut self, _op: &dyn BlockOp, r: &[Vector3<f64>], z: &mut [Vector3<f64>]) {
        for ((z, r), inv) in z.iter_mut().zip(r).zip(&self.inverse) {
            *z = inv * r;
        }
    }
}
