//! Explicit (forward) Euler, seed part 4: from the Taylor series,
//!
//! `x(t+h) = x(t) + h v(t)`, `v(t+h) = v(t) + h f(x(t), v(t)) / m`.
//!
//! First order, one force evaluation. Never stable on an undamped spring: each step
//! multiplies the oscillator's energy by exactly `1 + (w h)^2`; damping only delays the
//! explosion. Kept because it is the textbook baseline.

use nalgebra::Vector3;

use super::{Integrator, StepStats, zeros};
use crate::error::Result;
use crate::forces::ForceField;
use crate::model::Model;
use crate::state::State;

/// Explicit Euler; scratch: one force buffer.
#[derive(Debug, Clone)]
pub struct ExplicitEuler {
    f: Vec<Vector3<f64>>,
    finite: bool,
}

impl ExplicitEuler {
    /// Scratch for `n` particles.
    pub fn new(n: usize) -> Self {
        Self { f: zeros(n), finite: false }
    }
}

impl Integrator for ExplicitEuler {
    fn name(&self) -> &'static str {
        "euler"
    }

    fn step(
        &mut self,
        model: &Model,
        forces: &mut ForceField,
        cur: &State,
        next: &mut State,
        h: f64,
    ) -> Result<StepStats> {
        let w = model.inv_masses();
        // each particle's update needs only its own force: fused into the force loop
        self.finite = forces.eval_and_update(
            model,
            &cur.x,
            &cur.v,
            &mut self.f,
            &mut next.x,
            &mut next.v,
            |i, f, x, v| {
                *x = cur.x[i] + cur.v[i] * h;
                *v = cur.v[i] + f * (h * w[i]);
            },
        );
        next.t = cur.t + h;
        Ok(StepStats::default())
    }

    fn checked_finite(&self) -> bool {
        self.finite
    }
}
