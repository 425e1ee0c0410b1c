//! Velocity Verlet (the seed's Verlet written with explicit velocities):
//!
//! ```text
//! x(t+h) = x(t) + h v(t) + h^2/2 a(t)
//! v(t+h) = v(t) + h/2 (a(t) + a(t+h))
//! ```
//!
//! Second order, symplectic, stable for `w h < 2`. With velocity-dependent forces (dampers,
//! obstacle damping, friction) `a(t+h)` is evaluated with the predicted velocity
//! `v(t) + h a(t)`; without them the force at the end of a step is reused at the start of the
//! next, so a step costs one force evaluation.

use nalgebra::Vector3;

use super::{Integrator, Step, StepStats, update_each, update_particles, zeros};
use crate::error::Result;

/// Velocity Verlet; scratch: the forces at both ends of the step and the predicted velocity.
#[derive(Debug, Clone)]
pub struct VelocityVerlet {
    f0: Vec<Vector3<f64>>,
    f1: Vec<Vector3<f64>>,
    v_pred: Vec<Vector3<f64>>,
    /// `f0` holds the force at the current state (valid only for velocity-independent forces).
    cached: bool,
}

impl VelocityVerlet {
    /// Scratch for `n` particles.
    pub fn new(n: usize) -> Self {
        Self { f0: zeros(n), f1: zeros(n), v_pred: zeros(n), cached: false }
    }
}

impl Integrator for VelocityVerlet {
    fn name(&self) -> &'static str {
        "velocity_verlet"
    }

    fn step(&mut self, s: &mut Step<'_>) -> Result<StepStats> {
        let (cur, h) = (s.cur, s.h);
        let w = s.model.inv_masses();
        let velocity_forces = s.model.has_velocity_forces();
        if !self.cached {
            s.eval_current(&mut self.f0);
        }
        let f0 = &self.f0;
        update_particles(&mut s.next.x, &mut self.v_pred, |i, x, vp| {
            let a = f0[i] * w[i];
            *x = cur.x[i] + cur.v[i] * h + a * (0.5 * h * h);
            *vp = cur.v[i] + a * h;
        });
        s.forces.eval(s.model, &s.next.x, &self.v_pred, &mut self.f1);
        let (f0, f1) = (&self.f0, &self.f1);
        update_each(&mut s.next.v, |i, v| *v = cur.v[i] + (f0[i] + f1[i]) * (0.5 * h * w[i]));
        s.advance_time();
        std::mem::swap(&mut self.f0, &mut self.f1);
        self.cached = !velocity_forces;
        Ok(StepStats::default())
    }

    fn reset(&mut self) {
        self.cached = false;
    }
}
