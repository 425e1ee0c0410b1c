//! Helpers shared by the unit tests: a tiny deterministic random generator, random networks
//! and finite differences.

use nalgebra::Vector3;

use crate::model::{Model, ModelBuilder};
use crate::state::State;

/// A 64-bit linear congruential generator (Knuth's constants): deterministic, dependency-free.
pub struct Lcg(u64);

impl Lcg {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407))
    }
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
    pub fn index(&mut self, n: usize) -> usize {
        ((self.next_f64() * n as f64) as usize).min(n - 1)
    }
    pub fn vec3(&mut self, scale: f64) -> Vector3<f64> {
        Vector3::new(self.uniform(-scale, scale), self.uniform(-scale, scale), self.uniform(-scale, scale))
    }
}

/// `n` particles in a unit box with `springs` random springs between nearby indices (and
/// some far ones), random rest lengths around the current length. With `extras`: gravity,
/// obstacles, anchors and some pinned particles; without: a free, force-free-at-infinity network.
pub fn random_network(n: usize, springs: usize, seed: u64, extras: bool) -> (Model, State) {
    let mut rng = Lcg::new(seed);
    let mut b = ModelBuilder::new();
    if !extras {
        b.set_gravity([0.0; 3]).unwrap();
    }
    for _ in 0..n {
        let x = rng.vec3(1.0);
        b.add_particle([x.x, x.y, x.z], rng.uniform(0.5, 2.0), [0.0; 3]).unwrap();
    }
    for s in 0..springs {
        let i = rng.index(n);
        let j = if s % 7 == 0 { rng.index(n) } else { (i + 1 + rng.index(8)) % n };
        if i == j {
            continue;
        }
        let len = (b.position(j).unwrap() - b.position(i).unwrap()).norm();
        b.add_spring(
            i,
            j,
            rng.uniform(10.0, 100.0),
            rng.uniform(0.0, 1.0),
            Some(len * rng.uniform(0.7, 1.3)),
        )
        .unwrap();
    }
    if extras {
        b.add_plane([0.0, -0.5, 0.0], [0.1, 1.0, 0.0], 1e3, 5.0, 0.3).unwrap();
        b.add_sphere([0.2, 0.3, 0.0], 0.4, 5e2, 2.0, 0.0).unwrap();
        for i in (0..n).step_by(13) {
            b.add_anchor(i, None, 20.0, 0.5).unwrap();
        }
        for i in (0..n).step_by(29) {
            b.fix(i).unwrap();
        }
    }
    let model = b.build().unwrap();
    let mut state = model.initial_state();
    for (i, v) in state.v.iter_mut().enumerate() {
        if !model.fixed()[i] {
            *v = rng.vec3(0.5);
        }
    }
    (model, state)
}

/// Central finite-difference gradient of a scalar function of a point.
pub fn fd_gradient(f: impl Fn(Vector3<f64>) -> f64, x: Vector3<f64>, h: f64) -> Vector3<f64> {
    let mut g = Vector3::zeros();
    for d in 0..3 {
        let mut a = x;
        let mut b = x;
        a[d] += h;
        b[d] -= h;
        g[d] = (f(a) - f(b)) / (2.0 * h);
    }
    g
}
