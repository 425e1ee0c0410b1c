//! Damped springs (seed part 3): the per-element kernel, two particles in, force out.
//!
//! With `d = x_j - x_i`, `L = |d|`, `r = d / L`, the force on `i` is
//! `f = k (L - l0) r + kd ((v_j - v_i) . r) r` and the force on `j` is `-f`
//! (so internal forces conserve momentum). `k` here is the *effective* stiffness:
//! `ks` under the linear law, `ks / l0` under the strain law
//! ([`crate::SpringLaw::effective_stiffness`]). The energy is `k (L - l0)^2 / 2`.

use nalgebra::Vector3;

/// Force on particle `i` of a spring (with damper) from `i` to `j`; `j` feels the negative.
///
/// `k` is the effective stiffness [N/m], `kd` the damping [N s/m], `rest` the rest length [m].
/// Coincident end points have no defined direction: the force is then zero (never NaN).
///
/// ```
/// use hooke_core::forces::spring::spring_force;
/// use nalgebra::Vector3;
/// let f = spring_force(Vector3::zeros(), Vector3::new(2.0, 0.0, 0.0), Vector3::zeros(), Vector3::zeros(), 1.0, 10.0, 0.0);
/// assert_eq!(f, Vector3::new(10.0, 0.0, 0.0)); // stretched by 1 m: pulls i towards j
/// ```
#[inline(always)]
pub fn spring_force(
    xi: Vector3<f64>,
    xj: Vector3<f64>,
    vi: Vector3<f64>,
    vj: Vector3<f64>,
    rest: f64,
    k: f64,
    kd: f64,
) -> Vector3<f64> {
    let d = xj - xi;
    let l2 = d.x * d.x + d.y * d.y + d.z * d.z;
    if l2 == 0.0 {
        return Vector3::zeros();
    }
    let inv_l = 1.0 / l2.sqrt();
    let l = l2 * inv_l;
    // f = [k (L - l0) + kd (dv . d) / L] d / L
    let dv = vj - vi;
    let dvd = dv.x * d.x + dv.y * d.y + dv.z * d.z;
    let s = (k * (l - rest) + kd * dvd * inv_l) * inv_l;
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
                let f = spring_force(xi, xj, Vector3::zeros(), Vector3::zeros(), rest, k, 0.0);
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
        let f = spring_force(xi, xj, Vector3::zeros(), vj, 5.0, 0.0, 2.0);
        let expect = Vector3::new(0.0, 0.6, 0.8) * (2.0 * 2.2);
        assert!((f - expect).norm() < 1e-14, "{f}");
        // a velocity perpendicular to the spring is not damped
        let f = spring_force(xi, xj, Vector3::zeros(), Vector3::new(1.0, 0.0, 0.0), 5.0, 0.0, 2.0);
        assert_eq!(f, Vector3::zeros());
    }

    #[test]
    fn coincident_ends_give_zero_not_nan() {
        let x = Vector3::new(1.0, 2.0, 3.0);
        let f = spring_force(x, x, Vector3::zeros(), Vector3::new(1.0, 0.0, 0.0), 1.0, 10.0, 1.0);
        assert_eq!(f, Vector3::zeros());
    }
}
