//! Position Verlet with constraint projection (seed parts 5 and 6).
//!
//! `x(t+h) = 2 x(t) - x(t-h) + h^2 f(t) / m`, started with
//! `x(h) = x(0) + h v(0) + h^2/2 f(x(0), v(0)) / m`; after each step the constraints are
//! projected ([`crate::constraints::project`]).
//!
//! **Velocity.** Verlet carries no velocity; hooke stores the backward difference
//! `v(t) = (x(t) - x(t-h)) / h` (first-order accurate at `t`, second-order at `t - h/2`) in the
//! state. It is what dampers and friction see and what `sim.velocities` reads back, and it
//! makes the update `x(t+h) = x(t) + h v(t) + h^2 f(t) / m`, the same recurrence as above,
//! with the projection's corrections folded into the velocity. After the state is set from
//! outside, the next step is again the Taylor start, with the given velocity.
//!
//! Second order, one force evaluation, stable for `w h < 2`. Distance constraints are
//! projected by SHAKE by default
//! ([`Projection::Shake`](crate::constraints::Projection::Shake)), which keeps the
//! constrained motion second order; the seed's literal rule
//! ([`Projection::Seed`](crate::constraints::Projection::Seed)) is an artificial first-order
//! drag.

use nalgebra::Vector3;

use super::{Integrator, Step, StepStats, update_each, zeros};
use crate::constraints::{self, VerletOptions};
use crate::error::Result;

/// Position Verlet; scratch: one force buffer.
#[derive(Debug, Clone)]
pub struct Verlet {
    f: Vec<Vector3<f64>>,
    options: VerletOptions,
    /// Whether `cur.v` is the backward difference of an earlier Verlet step.
    started: bool,
}

impl Verlet {
    /// Scratch for `n` particles.
    pub fn new(n: usize, options: VerletOptions) -> Self {
        Self { f: zeros(n), options, started: false }
    }
}

impl Integrator for Verlet {
    fn name(&self) -> &'static str {
        "verlet"
    }

    fn step(&mut self, s: &mut Step<'_>) -> Result<StepStats> {
        let (model, cur, h) = (s.model, s.cur, s.h);
        let w = model.inv_masses();
        s.eval_current(&mut self.f);
        // Taylor start: h^2/2; afterwards the full h^2 of the recurrence.
        let c = if self.started { h * h } else { 0.5 * h * h };
        let f = &self.f;
        let next = &mut *s.next;
        update_each(&mut next.x, |i, x| *x = cur.x[i] + cur.v[i] * h + f[i] * (c * w[i]));
        let (iterations, error) = constraints::project(model, &mut next.x, &cur.x, &self.options);
        let (inv_h, xn) = (1.0 / h, &next.x);
        update_each(&mut next.v, |i, v| *v = (xn[i] - cur.x[i]) * inv_h);
        s.advance_time();
        self.started = true;
        Ok(StepStats { iterations, constraint_error: error, ..Default::default() })
    }

    fn reset(&mut self) {
        self.started = false;
    }
}
