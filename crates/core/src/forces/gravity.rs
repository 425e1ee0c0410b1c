//! Uniform gravity: force `m g` on every free particle, energy `-m g . x`.

use nalgebra::Vector3;

/// Gravity's force on a particle of mass `m` [N].
#[inline(always)]
pub fn gravity_force(m: f64, g: Vector3<f64>) -> Vector3<f64> {
    g * m
}

/// Gravity's potential energy of a particle [J] (zero at the origin).
#[inline]
pub fn gravity_energy(m: f64, g: Vector3<f64>, x: Vector3<f64>) -> f64 {
    -m * g.dot(&x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::fd_gradient;

    #[test]
    fn force_is_minus_the_energy_gradient() {
        let g = Vector3::new(0.3, -9.81, 1.0);
        let x = Vector3::new(0.2, 1.5, -0.7);
        let grad = fd_gradient(|x| gravity_energy(2.5, g, x), x, 1e-5);
        assert!((gravity_force(2.5, g) + grad).norm() < 1e-8);
    }
}
