//! The two first-order Euler schemes of seed part 4, which differ only in which velocity
//! moves the position:
//!
//! - explicit (forward) Euler, from the Taylor series:
//!   `x(t+h) = x(t) + h v(t)`, `v(t+h) = v(t) + h f(x(t), v(t)) / m`. Never stable on an
//!   undamped spring: each step multiplies the oscillator's energy by exactly `1 + (w h)^2`;
//!   damping only delays the explosion. Kept because it is the textbook baseline.
//! - symplectic (semi-implicit) Euler: the velocity first, then the position with the new
//!   velocity, `v(t+h) = v(t) + h f(x(t), v(t)) / m`, `x(t+h) = x(t) + h v(t+h)`. Symplectic:
//!   on an undamped spring the energy oscillates but does not drift, for `w h < 2`
//!   (`w = sqrt(k/m)`); above that it explodes.
//!
//! Both take one force evaluation, fused with the update ([`FirstOrderEuler`]).

use nalgebra::Vector3;

use super::{Integrator, Step, StepStats, zeros};
use crate::error::Result;

/// A first-order Euler scheme; `SYMPLECTIC` picks the velocity that moves the position (the
/// new one, or the one at the start of the step). Scratch: one force buffer.
#[derive(Debug, Clone)]
pub struct FirstOrderEuler<const SYMPLECTIC: bool> {
    f: Vec<Vector3<f64>>,
    finite: bool,
}

/// Explicit Euler: the position moves with the velocity at the start of the step.
pub type ExplicitEuler = FirstOrderEuler<false>;

/// Symplectic Euler: the position moves with the updated velocity.
pub type SymplecticEuler = FirstOrderEuler<true>;

impl<const SYMPLECTIC: bool> FirstOrderEuler<SYMPLECTIC> {
    /// Scratch for `n` particles.
    pub fn new(n: usize) -> Self {
        Self { f: zeros(n), finite: false }
    }
}

impl<const SYMPLECTIC: bool> Integrator for FirstOrderEuler<SYMPLECTIC> {
    fn name(&self) -> &'static str {
        if SYMPLECTIC { "symplectic_euler" } else { "euler" }
    }

    fn step(&mut self, s: &mut Step<'_>) -> Result<StepStats> {
        let (model, cur, h) = (s.model, s.cur, s.h);
        let w = model.inv_masses();
        let next = &mut *s.next;
        // each particle's update needs only its own force: fused into the force loop
        self.finite = s.forces.eval_and_update(
            model,
            (&cur.x, &cur.v),
            &mut self.f,
            (&mut next.x, &mut next.v),
            |i, f, x, v| {
                let vn = cur.v[i] + f * (h * w[i]);
                let moves_x = if SYMPLECTIC { vn } else { cur.v[i] };
                *v = vn;
                *x = cur.x[i] + moves_x * h;
            },
        );
        s.advance_time();
        Ok(StepStats::default())
    }

    fn checked_finite(&self) -> bool {
        self.finite
    }
}
