//! Damped springs (seed part 3): the per-element kernel, two particles in, force out.
//!
//! With `d = x_j - x_i`, `L = |d|`, `r = d / L`, the force on `i` is
//! `f = k (L - l0) r + kd ((v_j - v_i) . r) r` and the force on `j` is `-f`
//! (so internal forces conserve momentum). `k` here is the *effective* stiffness:
//! `ks` under the linear law, `ks / l0` under the strain law
//! ([`crate::SpringLaw::effective_stiffness`]). The energy is `k (L - l0)^2 / 2`.
//!
//! The kernels take the ends as a [`SpringEnds`] and the material as a [`SpringParams`].

use nalgebra::Vector3;

use crate::model::{Anchor, Model};

/// Where a spring's two ends are and how fast they move: the kernels' input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringEnds {
    /// Position of end `i` [m].
    pub xi: Vector3<f64>,
    /// Position of end `j` [m].
    pub xj: Vector3<f64>,
    /// Velocity of end `i` [m/s].
    pub vi: Vector3<f64>,
    /// Velocity of end `j` [m/s].
    pub vj: Vector3<f64>,
}

impl SpringEnds {
    /// The ends `i` and `j` of positions `x` and velocities `v`.
    #[inline(always)]
    pub fn of(x: &[Vector3<f64>], v: &[Vector3<f64>], i: usize, j: usize) -> Self {
        Self { xi: x[i], xj: x[j], vi: v[i], vj: v[j] }
    }

    /// A particle at `x` moving at `v`, tied to the fixed point `target` (an anchor).
    #[inline(always)]
    pub fn to_point(x: Vector3<f64>, v: Vector3<f64>, target: Vector3<f64>) -> Self {
        Self { xi: x, xj: target, vi: v, vj: Vector3::zeros() }
    }
}

/// A spring's material as the kernels see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringParams {
    /// Rest length `l0` [m].
    pub rest: f64,
    /// Effective stiffness `k` [N/m] (`ks`, or `ks / l0` under the strain law).
    pub k: f64,
    /// Damping `kd` [N s/m].
    pub kd: f64,
}

impl SpringParams {
    /// Spring `s` of `model`, its stiffness made effective by the model's spring law.
    #[inline(always)]
    pub fn of(model: &Model, s: usize) -> Self {
        let sp = model.springs();
        let rest = sp.rest_length[s];
        Self { rest, k: model.spring_law().effective_stiffness(sp.stiffness[s], rest), kd: sp.damping[s] }
    }

    /// An anchor's spring: rest length 0, its stiffness and damping.
    #[inline(always)]
    pub fn anchor(a: &Anchor) -> Self {
        Self { rest: 0.0, k: a.stiffness, kd: a.damping }
    }
}

/// Force on particle `i` of a spring (with damper) from `i` to `j`; `j` feels the negative.
///
/// `p.k` is the effective stiffness [N/m], `p.kd` the damping [N s/m], `p.rest` the rest
/// length [m]. Coincident end points have no defined direction: the force is then zero (never
/// NaN).
///
/// ```
/// use hooke_core::forces::spring::{SpringEnds, SpringParams, spring_force};
/// use nalgebra::Vector3;
/// let ends = SpringEnds::to_point(Vector3::zeros(), Vector3::zeros(), Vector3::new(2.0, 0.0, 0.0));
/// let f = spring_force(&ends, &SpringParams { rest: 1.0, k: 10.0, kd: 0.0 });
/// assert_eq!(f, Vector3::new(10.0, 0.0, 0.0)); // stretched by 1 m: pulls i towards j
/// ```
#[inline(always)]
pub fn spring_force(e: &SpringEnds, p: &SpringParams) -> Vector3<f64> {
    let d = e.xj - e.xi;
    let l2 = d.x * d.x + d.y * d.y + d.z * d.z;
    if l2 == 0.0 {
        return Vector3::zeros();
    }
    let inv_l = 1.0 / l2.sqrt();
    let l = l2 * inv_l;
    // f = [k (L - l0) + kd (dv . d) / L] d / L
    let dv = e.vj - e.vi;
    let dvd = dv.x * d.x + dv.y * d.y + dv.z * d.z;
    let s = (p.k * (l - p.rest) + p.kd * dvd * inv_l) * inv_l;
    d * s
}

/// Potential energy `k (L - l0)^2 / 2` of a spring [J], with effective stiffness `k`.
#[inline]
pub fn spring_energy(xi: Vector3<f64>, xj: Vector3<f64>, rest: f64, k: f64) -> f64 {
    let e = (xj - xi).norm() - rest;
    0.5 * k * e * e
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SpringLaw;
    use crate::testing::{Lcg, fd_gradient};

    fn ends(xi: Vector3<f64>, xj: Vector3<f64>, vi: Vector3<f64>, vj: Vector3<f64>) -> SpringEnds {
        SpringEnds { xi, xj, vi, vj }
    }

    #[test]
    fn force_is_minus_the_energy_gradient_for_both_laws() {
        let mut rng = Lcg::new(7);
        for law in [SpringLaw::Linear, SpringLaw::Strain] {
            for case in 0..200 {
                let xi = rng.vec3(1.0);
                let xj = rng.vec3(1.0);
                let len = (xj - xi).norm();
                // stretched, compressed and near rest
                let rest = len * [0.5, 1.0 - 1e-3, 1.7][case % 3];
                let ks = rng.uniform(1.0, 100.0);
                let k = law.effective_stiffness(ks, rest);
                let f = spring_force(
                    &ends(xi, xj, Vector3::zeros(), Vector3::zeros()),
                    &SpringParams { rest, k, kd: 0.0 },
                );
                let g = fd_gradient(|x| spring_energy(x, xj, rest, k), xi, 1e-6);
                assert!(
                    (f + g).norm() <= 1e-6 * (1.0 + f.norm()),
                    "{law:?} case {case}: f {f} vs -grad {}",
                    -g
                );
                // j feels the opposite force: the gradient with respect to x_j is +f
                let gj = fd_gradient(|x| spring_energy(xi, x, rest, k), xj, 1e-6);
                assert!((gj - f).norm() <= 1e-6 * (1.0 + f.norm()));
            }
        }
    }

    #[test]
    fn damper_acts_along_the_spring_on_relative_velocity() {
        let xi = Vector3::zeros();
        let xj = Vector3::new(0.0, 3.0, 4.0); // r = (0, 0.6, 0.8)
        let vj = Vector3::new(7.0, 1.0, 2.0); // (v_j - v_i) . r = 0.6 + 1.6 = 2.2
        let f =
            spring_force(&ends(xi, xj, Vector3::zeros(), vj), &SpringParams { rest: 5.0, k: 0.0, kd: 2.0 });
        let expect = Vector3::new(0.0, 0.6, 0.8) * (2.0 * 2.2);
        assert!((f - expect).norm() < 1e-14, "{f}");
        // a velocity perpendicular to the spring is not damped
        let vj = Vector3::new(1.0, 0.0, 0.0);
        let f =
            spring_force(&ends(xi, xj, Vector3::zeros(), vj), &SpringParams { rest: 5.0, k: 0.0, kd: 2.0 });
        assert_eq!(f, Vector3::zeros());
    }

    #[test]
    fn coincident_ends_give_zero_not_nan() {
        let x = Vector3::new(1.0, 2.0, 3.0);
        let vj = Vector3::new(1.0, 0.0, 0.0);
        let f =
            spring_force(&ends(x, x, Vector3::zeros(), vj), &SpringParams { rest: 1.0, k: 10.0, kd: 1.0 });
        assert_eq!(f, Vector3::zeros());
    }
}
