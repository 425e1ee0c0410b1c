//! The midpoint method, the seed's second-order Runge-Kutta (part 5), as the slide writes it:
//!
//! ```text
//! a1 = v_t,               a2 = f(x_t, v_t) / m
//! b1 = v_t + h/2 a2,      b2 = f(x_t + h/2 a1, v_t + h/2 a2) / m
//! x_{t+1} = x_t + h b1,   v_{t+1} = v_t + h b2
//! ```
//!
//! Second order, two force evaluations. On an undamped oscillator its amplification is
//! `sqrt(1 + (w h)^4 / 4) > 1`: far better than Euler, still slowly unstable.

use nalgebra::Vector3;

use super::{Integrator, Step, StepStats, update_particles, zeros};
use crate::error::Result;
use crate::state::State;

/// Midpoint / RK2; scratch: one force buffer and the half-step state.
#[derive(Debug, Clone)]
pub struct Midpoint {
    f: Vec<Vector3<f64>>,
    half: State,
}

impl Midpoint {
    /// Scratch for `n` particles.
    pub fn new(n: usize) -> Self {
        Self { f: zeros(n), half: State::new(zeros(n), zeros(n)) }
    }
}

impl Integrator for Midpoint {
    fn name(&self) -> &'static str {
        "midpoint"
    }

    fn step(&mut self, s: &mut Step<'_>) -> Result<StepStats> {
        let (cur, h) = (s.cur, s.h);
        let w = s.model.inv_masses();
        s.eval_current(&mut self.f);
        let f = &self.f;
        // half step: x_t + h/2 a1, v_t + h/2 a2 (= b1)
        update_particles(&mut self.half.x, &mut self.half.v, |i, x, v| {
            *x = cur.x[i] + cur.v[i] * (0.5 * h);
            *v = cur.v[i] + f[i] * (0.5 * h * w[i]);
        });
        s.eval(&self.half.x, &self.half.v, &mut self.f);
        let (f, b1) = (&self.f, &self.half.v);
        update_particles(&mut s.next.x, &mut s.next.v, |i, x, v| {
            *x = cur.x[i] + b1[i] * h;
            *v = cur.v[i] + f[i] * (h * w[i]);
        });
        s.advance_time();
        Ok(StepStats::default())
    }
}
