//! The multigrid's per-step numerics: the Galerkin coarse matrices, the largest eigenvalue
//! of `D^-1 A` (power iterations) and the Chebyshev smoother.

use super::*;

/// `coarse = P^T A P`, through `ap = A P`; each output block summed by one task in a fixed
/// order.
pub(super) fn galerkin(op: &dyn BlockOp, p: &Prolong, ap: &mut Rect, coarse: &mut Bsr) {
    let mut rows: Vec<&mut [Matrix3<f64>]> = Vec::with_capacity(ap.start.len() - 1);
    let mut rest: &mut [Matrix3<f64>] = &mut ap.val;
    for i in 0..ap.start.len() - 1 {
        let (head, tail) = rest.split_at_mut((ap.start[i + 1] - ap.start[i]) as usize);
        rows.push(head);
        rest = tail;
    }
    let (ap_start, ap_col) = (&ap.start, &ap.col);
    rows.into_par_iter().enumerate().with_min_len(ROWS).for_each(|(i, vals)| {
        let cols = &ap_col[ap_start[i] as usize..ap_start[i + 1] as usize];
        vals.fill(Matrix3::zeros());
        op.row_blocks(i, &mut |j, block| {
            for (c, w) in p.row(j) {
                let k = cols.binary_search(c).expect("A P pattern");
                vals[k] += block * w;
            }
        });
    });
    let ap = &*ap;
    let mut rows: Vec<&mut [Matrix3<f64>]> = Vec::with_capacity(coarse.diag.len());
    let mut rest: &mut [Matrix3<f64>] = &mut coarse.val;
    for i in 0..coarse.diag.len() {
        let (head, tail) = rest.split_at_mut((coarse.start[i + 1] - coarse.start[i]) as usize);
        rows.push(head);
        rest = tail;
    }
    let (c_start, c_col) = (&coarse.start, &coarse.col);
    rows.into_par_iter().enumerate().with_min_len(8).for_each(|(c, vals)| {
        let cols = &c_col[c_start[c] as usize..c_start[c + 1] as usize];
        vals.fill(Matrix3::zeros());
        for &(i, e) in p.col(c) {
            let (i, w) = (i as usize, &p.row[e as usize].1);
            for (k, &d) in (ap.start[i] as usize..ap.start[i + 1] as usize).zip(ap.row_cols(i)) {
                let slot = cols.binary_search(&d).expect("P^T A P pattern");
                vals[slot] += w.tr_mul(&ap.val[k]);
            }
        }
    });
}

/// The largest eigenvalue of `D^-1 A` by power iteration from a fixed start (the Rayleigh
/// quotient `x^T A x / x^T D x` of the last iterate).
pub(super) fn largest_eigenvalue(op: &dyn BlockOp, dinv: &[Matrix3<f64>], w: &mut Work) -> f64 {
    for (i, x) in w.d.iter_mut().enumerate() {
        let s = 1.0 + ((i * 7919) % 17) as f64 / 17.0;
        *x = Vector3::new(s, -0.6 * s, 0.3 + s * s);
    }
    let mut lambda = 1.0;
    for _ in 0..POWER_ITERATIONS {
        op.apply(&w.d, &mut w.t);
        let xax = dot(&w.d, &w.t);
        let xdx: f64 = w.d.iter().enumerate().map(|(i, x)| x.dot(&(op.diag_block(i) * x))).sum();
        if xdx > 0.0 && xax.is_finite() {
            lambda = xax / xdx;
        }
        for ((x, t), di) in w.d.iter_mut().zip(&w.t).zip(dinv) {
            *x = di * t;
        }
        let norm = dot(&w.d, &w.d).sqrt();
        if !(norm > 0.0 && norm.is_finite()) {
            break;
        }
        for x in &mut w.d {
            *x /= norm;
        }
    }
    lambda
}

/// Chebyshev smoothing of `A x = b` (`w.b`, `w.x`; from zero when `zero`), preconditioned by
/// the inverse diagonal blocks, on `[lmax / RATIO, lmax]`.
pub(super) fn chebyshev(op: &dyn BlockOp, dinv: &[Matrix3<f64>], lmax: f64, w: &mut Work, zero: bool) {
    let lmin = lmax / RATIO;
    let (theta, delta) = ((lmax + lmin) / 2.0, (lmax - lmin) / 2.0);
    let sigma = theta / delta;
    let mut rho = 1.0 / sigma;
    if !zero {
        op.apply(&w.x, &mut w.t);
    }
    // r = b - A x (b from zero), d = D^-1 r / theta, x += d
    let first = 1.0 / theta;
    (&mut w.r, &mut w.d, &mut w.x, &w.b, &w.t, dinv).into_par_iter().with_min_len(VECTOR_ROWS).for_each(
        |(r, d, x, b, t, di)| {
            *r = if zero { *b } else { b - t };
            *d = di * *r * first;
            *x = if zero { *d } else { *x + *d };
        },
    );
    for _ in 1..DEGREE {
        op.apply(&w.d, &mut w.t);
        let rho_new = 1.0 / (2.0 * sigma - rho);
        let (a, b) = (rho_new * rho, 2.0 * rho_new / delta);
        (&mut w.r, &mut w.d, &mut w.x, &w.t, dinv).into_par_iter().with_min_len(VECTOR_ROWS).for_each(
            |(r, d, x, t, di)| {
                *r -= t;
                *d = *d * a + di * *r * b;
                *x += *d;
            },
        );
        rho = rho_new;
    }
}
