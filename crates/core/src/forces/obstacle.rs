//! Penalty forces of static obstacles (the seed's `f_collision`): planes and spheres.
//!
//! A particle at depth `d > 0` inside the obstacle, with outward normal `n` at the closest
//! surface point and normal velocity `v_n = v . n`, feels `f_n = max(0, k d - c v_n)` along
//! `n` (a spring-damper that pushes but never pulls) and, with friction `mu > 0`, a
//! regularised Coulomb force `-mu f_n v_t / sqrt(|v_t|^2 + eps^2)` against the tangential
//! velocity `v_t` ([`FRICTION_EPS`]). The potential energy is `k d^2 / 2`.

use nalgebra::Vector3;

use crate::model::{Obstacle, Shape};

/// Velocity scale [m/s] below which friction fades out linearly (regularised Coulomb:
/// the force is continuous in `v_t`, so explicit integrators do not chatter).
pub const FRICTION_EPS: f64 = 1e-3;

/// Depth [m] of `x` inside the shape and the outward unit normal there, if `x` is inside.
#[inline]
pub fn penetration(shape: &Shape, x: Vector3<f64>) -> Option<(f64, Vector3<f64>)> {
    match shape {
        Shape::Plane(p) => {
            let d = -(x - p.point).dot(&p.normal);
            (d > 0.0).then_some((d, p.normal))
        }
        Shape::Sphere(s) => {
            let r = x - s.center;
            let dist2 = r.norm_squared();
            if dist2 >= s.radius * s.radius {
                return None;
            }
            let dist = dist2.sqrt();
            // at the exact centre any direction is as good: push up (+y)
            let n = if dist > 0.0 { r / dist } else { Vector3::y() };
            Some((s.radius - dist, n))
        }
    }
}

/// Penalty (and friction) force of an obstacle on a particle at `x` with velocity `v` [N].
#[inline]
pub fn obstacle_force(o: &Obstacle, x: Vector3<f64>, v: Vector3<f64>) -> Vector3<f64> {
    let Some((d, n)) = penetration(&o.shape, x) else {
        return Vector3::zeros();
    };
    let vn = v.dot(&n);
    let fn_ = (o.stiffness * d - o.damping * vn).max(0.0);
    let mut f = n * fn_;
    if o.friction > 0.0 && fn_ > 0.0 {
        let vt = v - n * vn;
        let s = (vt.norm_squared() + FRICTION_EPS * FRICTION_EPS).sqrt();
        f -= vt * (o.friction * fn_ / s);
    }
    f
}

/// Penalty energy `k d^2 / 2` of a particle at `x` [J].
#[inline]
pub fn obstacle_energy(o: &Obstacle, x: Vector3<f64>) -> f64 {
    penetration(&o.shape, x).map_or(0.0, |(d, _)| 0.5 * o.stiffness * d * d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Plane, Sphere};
    use crate::testing::{Lcg, fd_gradient};

    fn obstacles() -> Vec<Obstacle> {
        let n = Vector3::new(0.2, 1.0, -0.3).normalize();
        vec![
            Obstacle {
                shape: Shape::Plane(Plane { point: Vector3::new(0.1, -0.2, 0.0), normal: n }),
                stiffness: 1e3,
                damping: 0.0,
                friction: 0.0,
            },
            Obstacle {
                shape: Shape::Sphere(Sphere { center: Vector3::new(0.0, 0.1, 0.2), radius: 0.8 }),
                stiffness: 5e2,
                damping: 0.0,
                friction: 0.0,
            },
        ]
    }

    #[test]
    fn penalty_is_minus_the_energy_gradient() {
        let mut rng = Lcg::new(3);
        let mut inside = 0;
        for o in obstacles() {
            for _ in 0..300 {
                let x = rng.vec3(1.0);
                let f = obstacle_force(&o, x, Vector3::zeros());
                let g = fd_gradient(|x| obstacle_energy(&o, x), x, 1e-7);
                if penetration(&o.shape, x).is_some_and(|(d, _)| d > 1e-5) {
                    inside += 1;
                    assert!((f + g).norm() < 1e-5 * (1.0 + f.norm()), "{f} vs {}", -g);
                } else if penetration(&o.shape, x).is_none() {
                    assert_eq!(f, Vector3::zeros());
                }
            }
        }
        assert!(inside > 50, "too few samples inside: {inside}");
    }

    #[test]
    fn damping_never_pulls_and_friction_opposes_sliding() {
        let o = Obstacle {
            shape: Shape::Plane(Plane { point: Vector3::zeros(), normal: Vector3::y() }),
            stiffness: 100.0,
            damping: 50.0,
            friction: 0.5,
        };
        let x = Vector3::new(0.0, -0.01, 0.0); // 1 cm deep: k d = 1 N
        // moving out fast: the damper would pull, so the force is clamped to zero
        assert_eq!(obstacle_force(&o, x, Vector3::new(3.0, 1.0, 0.0)), Vector3::zeros());
        // moving in: 1 + 50 * 0.1 = 6 N out; sliding along +x at 2 m/s: about 3 N of friction along -x
        let f = obstacle_force(&o, x, Vector3::new(2.0, -0.1, 0.0));
        assert!((f.y - 6.0).abs() < 1e-12);
        assert!((f.x + 3.0).abs() < 1e-6 && f.x < 0.0, "{f}");
        assert_eq!(f.z, 0.0);
    }
}
