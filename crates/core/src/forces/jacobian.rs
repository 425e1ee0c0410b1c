//! Jacobians of the forces (seed parts 7 and 8): `K = df/dx` and `D = df/dv`, as 3x3 blocks.
//!
//! A spring (with damper) exerts `f_i = F(d, dv)` on `i` and `-F` on `j`, with `d = x_j - x_i`
//! and `dv = v_j - v_i`. With `B = dF/dd` and `C = dF/d(dv)` its four blocks are
//! `K_ij = K_ji = B`, `K_ii = K_jj = -B` and likewise `D` with `C`. For the elastic part
//! (the seed's formula, corrected):
//!
//! `B = k (r r^T + (1 - l0/L) (I - r r^T))`, i.e. `K_ii = k (-I + (l0/L) (I - r r^T))`,
//!
//! with `k` the effective stiffness (`ks`, or `ks / l0` under the strain law), and
//! `C = kd r r^T`. The damper's force also turns with the spring, which adds
//! `kd ((d dv^T + (dv . d) I) / L^2 - 2 (dv . d) d d^T / L^4)` to `B`: part of the true
//! derivative ([`Jacobian::Exact`]), left out of the implicit system ([`Jacobian::System`]),
//! which is the symmetric negative semi-definite part that keeps `M - h D - h^2 K` SPD.
//! There the compressed spring's transverse eigenvalue `k (1 - l0/L) < 0` is clamped at zero
//! when asked. Obstacle penalties contribute diagonal blocks in the same two flavours.

use nalgebra::{Matrix3, Vector3};

use super::obstacle::FRICTION_EPS;
use super::spring::{SpringEnds, SpringParams};
use crate::model::{Model, Obstacle, Shape};

/// Which derivative to take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Jacobian {
    /// The true derivative of the forces (what finite differences measure).
    Exact,
    /// The symmetric, negative semi-definite part used by implicit Euler; `clamp` sets
    /// negative transverse eigenvalues of compressed springs to zero.
    System {
        /// Clamp `k (1 - l0/L)` at zero per spring.
        clamp: bool,
    },
}

/// `(B, C)` of a spring: `dF/dd` and `dF/d(dv)` of the force `F` on its first end.
/// Zero for coincident ends (where the force is defined as zero).
#[inline]
pub fn spring_blocks(e: &SpringEnds, p: &SpringParams, mode: Jacobian) -> (Matrix3<f64>, Matrix3<f64>) {
    let SpringParams { rest, k, kd } = *p;
    let d = e.xj - e.xi;
    let l2 = d.norm_squared();
    if l2 == 0.0 {
        return (Matrix3::zeros(), Matrix3::zeros());
    }
    let l = l2.sqrt();
    let r = d / l;
    let rr = r * r.transpose();
    let mut transverse = k * (1.0 - rest / l);
    if let Jacobian::System { clamp: true } = mode {
        transverse = transverse.max(0.0);
    }
    let mut b = rr * k + (Matrix3::identity() - rr) * transverse;
    let c = rr * kd;
    if mode == Jacobian::Exact && kd != 0.0 {
        let dv = e.vj - e.vi;
        let dvd = dv.dot(&d);
        b += ((d * dv.transpose() + Matrix3::identity() * dvd) / l2
            - (d * d.transpose()) * (2.0 * dvd / (l2 * l2)))
            * kd;
    }
    (b, c)
}

/// `(K, D)` diagonal blocks of an obstacle's penalty (and friction) force on a particle.
pub fn obstacle_blocks(
    o: &Obstacle,
    x: Vector3<f64>,
    v: Vector3<f64>,
    mode: Jacobian,
) -> (Matrix3<f64>, Matrix3<f64>) {
    let zero = (Matrix3::zeros(), Matrix3::zeros());
    // depth d, outward normal n, and dn/dx
    let (d, n, dn) = match &o.shape {
        Shape::Plane(p) => {
            let d = -(x - p.point).dot(&p.normal);
            if d <= 0.0 {
                return zero;
            }
            (d, p.normal, Matrix3::zeros())
        }
        Shape::Sphere(s) => {
            let rel = x - s.center;
            let rho = rel.norm();
            if rho >= s.radius {
                return zero;
            }
            if rho == 0.0 {
                return zero; // the force's direction is a convention there: no derivative
            }
            let n = rel / rho;
            (s.radius - rho, n, (Matrix3::identity() - n * n.transpose()) / rho)
        }
    };
    let vn = v.dot(&n);
    let fn_ = o.stiffness * d - o.damping * vn;
    if fn_ <= 0.0 {
        return zero; // clamped: the obstacle does not pull
    }
    let exact = mode == Jacobian::Exact;
    let nn = n * n.transpose();
    // normal force n fn_: d/dx = dn fn_ + n (dfn/dx), d/dv = n (dfn/dv)
    let dfn_dx = -n.transpose() * o.stiffness - (dn.transpose() * v).transpose() * o.damping;
    let dfn_dv = -n.transpose() * o.damping;
    let mut kx = if exact { dn * fn_ + n * dfn_dx } else { -nn * o.stiffness };
    let mut dv = n * dfn_dv;
    if o.friction > 0.0 {
        // f_t = -mu fn_ vt / s, vt = v - n vn, s = sqrt(|vt|^2 + eps^2)
        let vt = v - n * vn;
        let s = (vt.norm_squared() + FRICTION_EPS * FRICTION_EPS).sqrt();
        let mu = o.friction;
        let shape = Matrix3::identity() - vt * vt.transpose() / (s * s); // d(vt/s)/dvt times s
        let dvt_dv = Matrix3::identity() - nn;
        // d f_t/dv = -mu / s (vt dfn/dv + fn_ shape dvt/dv)
        dv += if exact {
            shape * dvt_dv * (-mu * fn_ / s) - vt * dfn_dv * (mu / s)
        } else {
            // the law's secant: friction as a viscous force with the coefficient of the step's
            // start, -(mu f_n / s) (I - n n^T), which implicit Euler can only bring to rest. The
            // tangent (the symmetric part of `shape`) is nearly zero along a fast slide, so a
            // step applied the full Coulomb force for all of it and overshot: a 0.12 g vertex
            // of a soft torus landing on a floor of k = 1e5 took 4.8 kJ from a 11 J drop
            dvt_dv * (-mu * fn_ / s)
        };
        if exact {
            let dvt_dx = -(dn * vn + n * (dn.transpose() * v).transpose());
            kx += (vt * dfn_dx + shape * dvt_dx * fn_) * (-mu / s);
        }
    }
    (kx, dv)
}

/// A sparse matrix as `(row, column, value)` triplets; duplicates are to be summed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Triplets {
    /// Row indices.
    pub rows: Vec<usize>,
    /// Column indices.
    pub cols: Vec<usize>,
    /// Values.
    pub values: Vec<f64>,
}

impl Triplets {
    /// Adds the nine entries of block `(i, j)`.
    pub fn add_block(&mut self, i: usize, j: usize, m: &Matrix3<f64>) {
        for c in 0..3 {
            for r in 0..3 {
                self.rows.push(3 * i + r);
                self.cols.push(3 * j + c);
                self.values.push(m[(r, c)]);
            }
        }
    }
}

/// The true `K = df/dx` and `D = df/dv` of all forces at `(x, v)`, over all `3 N` degrees of
/// freedom (pinned particles included: their rows are the forces they feel), unclamped.
pub fn jacobians(model: &Model, x: &[Vector3<f64>], v: &[Vector3<f64>]) -> (Triplets, Triplets) {
    let (mut k, mut d) = (Triplets::default(), Triplets::default());
    let sp = model.springs();
    for (s, &[i, j]) in sp.ends.iter().enumerate() {
        let (i, j) = (i as usize, j as usize);
        let (b, c) = spring_blocks(&SpringEnds::of(x, v, i, j), &SpringParams::of(model, s), Jacobian::Exact);
        for (t, m) in [(&mut k, b), (&mut d, c)] {
            t.add_block(i, i, &-m);
            t.add_block(i, j, &m);
            t.add_block(j, i, &m);
            t.add_block(j, j, &-m);
        }
    }
    for a in model.anchors() {
        let i = a.particle as usize;
        let ends = SpringEnds::to_point(x[i], v[i], a.target);
        let (b, c) = spring_blocks(&ends, &SpringParams::anchor(a), Jacobian::Exact);
        k.add_block(i, i, &-b);
        d.add_block(i, i, &-c);
    }
    for (i, (xi, vi)) in x.iter().zip(v).enumerate() {
        for o in model.obstacles() {
            let (kb, db) = obstacle_blocks(o, *xi, *vi, Jacobian::Exact);
            if kb != Matrix3::zeros() || db != Matrix3::zeros() {
                k.add_block(i, i, &kb);
                d.add_block(i, i, &db);
            }
        }
    }
    (k, d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forces::obstacle::obstacle_force;
    use crate::forces::spring::spring_force;
    use crate::model::{Plane, Sphere};
    use crate::testing::Lcg;

    /// Central differences of a vector function of a point: column `c` is df/dx_c.
    fn fd(f: impl Fn(Vector3<f64>) -> Vector3<f64>, x: Vector3<f64>, h: f64) -> Matrix3<f64> {
        let mut m = Matrix3::zeros();
        for c in 0..3 {
            let mut a = x;
            let mut b = x;
            a[c] += h;
            b[c] -= h;
            m.set_column(c, &((f(a) - f(b)) / (2.0 * h)));
        }
        m
    }

    #[test]
    fn spring_blocks_match_finite_differences_stretched_and_compressed() {
        let mut rng = Lcg::new(21);
        for case in 0..300 {
            let (xi, xj, vi, vj) = (rng.vec3(1.0), rng.vec3(1.0), rng.vec3(1.0), rng.vec3(1.0));
            let len = (xj - xi).norm();
            let rest = len * [0.6, 1.4, 1.0][case % 3];
            let (k, kd) = (rng.uniform(1.0, 50.0), rng.uniform(0.0, 2.0));
            let (b, c) =
                spring_blocks(&SpringEnds { xi, xj, vi, vj }, &SpringParams { rest, k, kd }, Jacobian::Exact);
            let fb = fd(
                |x| spring_force(&SpringEnds { xi, xj: x, vi, vj }, &SpringParams { rest, k, kd }),
                xj,
                1e-6,
            );
            let fc = fd(
                |v| spring_force(&SpringEnds { xi, xj, vi, vj: v }, &SpringParams { rest, k, kd }),
                vj,
                1e-6,
            );
            let scale = 1.0 + b.norm();
            assert!((b - fb).norm() < 1e-6 * scale, "case {case}: B\n{b}\nvs FD\n{fb}");
            assert!((c - fc).norm() < 1e-6 * (1.0 + c.norm()), "case {case}: C");
            // K_ii = -B: the derivative with respect to the first end
            let fi = fd(
                |x| spring_force(&SpringEnds { xi: x, xj, vi, vj }, &SpringParams { rest, k, kd }),
                xi,
                1e-6,
            );
            assert!((fi + b).norm() < 1e-6 * scale);
        }
    }

    #[test]
    fn the_slides_formula_would_fail_the_check() {
        // the slide's K_ii = k(-I + l0/L I + 2 l0/L^3 d d^T) against the corrected one
        let (xi, xj) = (Vector3::zeros(), Vector3::new(0.3, 0.9, -0.4));
        let (rest, k) = (0.7, 10.0);
        let d = xj - xi;
        let l: f64 = d.norm();
        let slide =
            (Matrix3::identity() * (-1.0 + rest / l) + d * d.transpose() * (2.0 * rest / l.powi(3))) * k;
        let fi = fd(
            |x| {
                spring_force(
                    &SpringEnds { xi: x, xj, vi: Vector3::zeros(), vj: Vector3::zeros() },
                    &SpringParams { rest, k, kd: 0.0 },
                )
            },
            xi,
            1e-6,
        );
        assert!((slide - fi).norm() > 1.0, "the slide's formula should be visibly wrong");
        let (b, _) = spring_blocks(
            &SpringEnds { xi, xj, vi: Vector3::zeros(), vj: Vector3::zeros() },
            &SpringParams { rest, k, kd: 0.0 },
            Jacobian::Exact,
        );
        assert!((-b - fi).norm() < 1e-6);
    }

    #[test]
    fn system_blocks_are_symmetric_and_clamped() {
        let (xi, xj) = (Vector3::zeros(), Vector3::new(0.5, 0.0, 0.0));
        let (vi, vj) = (Vector3::new(0.0, 1.0, 0.0), Vector3::new(0.3, -1.0, 2.0));
        // compressed to half its rest length: transverse k (1 - 2) = -k
        let (b, c) = spring_blocks(
            &SpringEnds { xi, xj, vi, vj },
            &SpringParams { rest: 1.0, k: 4.0, kd: 0.5 },
            Jacobian::System { clamp: true },
        );
        assert_eq!(b, b.transpose());
        let eig = b.symmetric_eigenvalues();
        assert!(eig.iter().all(|&e| e >= 0.0), "{eig}");
        let (b2, _) = spring_blocks(
            &SpringEnds { xi, xj, vi, vj },
            &SpringParams { rest: 1.0, k: 4.0, kd: 0.5 },
            Jacobian::System { clamp: false },
        );
        assert!(b2.symmetric_eigenvalues().iter().any(|&e| (e + 4.0).abs() < 1e-12));
        assert_eq!(c, c.transpose());
    }

    #[test]
    fn obstacle_blocks_match_finite_differences() {
        let mut rng = Lcg::new(5);
        let obstacles = [
            Obstacle {
                shape: Shape::Plane(Plane {
                    point: Vector3::zeros(),
                    normal: Vector3::new(0.1, 1.0, 0.2).normalize(),
                }),
                stiffness: 1e3,
                damping: 3.0,
                friction: 0.4,
            },
            Obstacle {
                shape: Shape::Sphere(Sphere { center: Vector3::new(0.0, -0.5, 0.0), radius: 0.8 }),
                stiffness: 5e2,
                damping: 2.0,
                friction: 0.3,
            },
        ];
        let mut checked = 0;
        for o in &obstacles {
            for _ in 0..400 {
                let x = rng.vec3(0.6) - Vector3::new(0.0, 0.3, 0.0);
                let v = rng.vec3(1.0);
                let f = obstacle_force(o, x, v);
                if f == Vector3::zeros() || f.norm() < 1e-3 {
                    continue; // outside, or at the clamp's kink
                }
                checked += 1;
                let (kx, dv) = obstacle_blocks(o, x, v, Jacobian::Exact);
                let fk = fd(|y| obstacle_force(o, y, v), x, 1e-7);
                let fdv = fd(|w| obstacle_force(o, x, w), v, 1e-7);
                assert!((kx - fk).norm() < 1e-4 * (1.0 + kx.norm()), "K\n{kx}\nvs\n{fk}");
                assert!((dv - fdv).norm() < 1e-4 * (1.0 + dv.norm()), "D\n{dv}\nvs\n{fdv}");
                let (ks, ds) = obstacle_blocks(o, x, v, Jacobian::System { clamp: true });
                assert_eq!(ks, ks.transpose());
                assert!((ds - ds.transpose()).norm() < 1e-12);
                assert!(ks.symmetric_eigenvalues().iter().all(|&e| e <= 1e-9));
                assert!(ds.symmetric_eigenvalues().iter().all(|&e| e <= 1e-9));
            }
        }
        assert!(checked > 100, "{checked}");
    }
}
