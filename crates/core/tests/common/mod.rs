//! Helpers shared by the integration tests: a small deterministic random generator, the
//! one-spring oscillator and the list of integrators.
#![allow(dead_code, reason = "each test binary uses a different subset of these helpers")]

use hooke_core::{IntegratorConfig, Model, ModelBuilder, Simulation, VerletOptions};
use nalgebra::Vector3;

/// A 64-bit linear congruential generator (Knuth's MMIX constants); deterministic.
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

/// Parameters of the one-spring oscillator: particle 0 pinned at the origin, particle 1 (the
/// free end) at `(l0 + a, 0, 0)` at rest, no gravity. Its displacement `x - l0` obeys
/// `m x'' = -k x - kd x'` exactly as long as the free end stays on the positive x axis.
#[derive(Debug, Clone, Copy)]
pub struct Oscillator {
    pub m: f64,
    pub k: f64,
    pub kd: f64,
    pub l0: f64,
    pub a: f64,
}

impl Oscillator {
    /// Undamped, `w = 10 rad/s`, amplitude a tenth of the rest length.
    pub fn undamped() -> Self {
        Self { m: 1.0, k: 100.0, kd: 0.0, l0: 1.0, a: 0.1 }
    }

    pub fn omega(&self) -> f64 {
        (self.k / self.m).sqrt()
    }

    pub fn model(&self) -> Model {
        let mut b = ModelBuilder::new();
        b.set_gravity([0.0; 3]).unwrap();
        let pivot = b.add_particle([0.0; 3], self.m, [0.0; 3]).unwrap();
        let end = b.add_particle([self.l0 + self.a, 0.0, 0.0], self.m, [0.0; 3]).unwrap();
        b.add_spring(pivot, end, self.k, self.kd, Some(self.l0)).unwrap();
        b.fix(pivot).unwrap();
        b.build().unwrap()
    }

    /// A simulation with time step `z / w` (`z = w dt`).
    pub fn sim(&self, config: IntegratorConfig, z: f64) -> Simulation {
        Simulation::new(self.model(), config, z / self.omega()).unwrap()
    }

    /// Displacement of the free end from the rest length [m].
    pub fn displacement(&self, sim: &Simulation) -> f64 {
        sim.state().x[1].x - self.l0
    }
}

pub fn verlet() -> IntegratorConfig {
    IntegratorConfig::Verlet(VerletOptions::default())
}

/// Every integrator, in the order of their declared orders `[1, 1, 2, 4, 2, 2]`.
pub fn all_integrators() -> [IntegratorConfig; 6] {
    [
        IntegratorConfig::Euler,
        IntegratorConfig::SymplecticEuler,
        IntegratorConfig::Midpoint,
        IntegratorConfig::Rk4,
        verlet(),
        IntegratorConfig::VelocityVerlet,
    ]
}
