//! Classical fourth-order Runge-Kutta on `x' = v`, `v' = f(x, v) / m` (seed part 5):
//!
//! ```text
//! k1 = (v,        a(x, v))
//! k2 = (v + h/2 k1v, a(x + h/2 k1x, v + h/2 k1v))
//! k3 = (v + h/2 k2v, a(x + h/2 k2x, v + h/2 k2v))
//! k4 = (v + h k3v,   a(x + h k3x,   v + h k3v))
//! (x, v) += h/6 (k1 + 2 k2 + 2 k3 + k4)
//! ```
//!
//! Fourth order, four force evaluations; on an undamped spring stable for
//! `w h < 2 sqrt(2)`, with a tiny energy loss per step.

use nalgebra::Vector3;

use super::{Integrator, Step, StepStats, update_particles, zeros};
use crate::error::Result;
use crate::state::State;

/// RK4; scratch: a force buffer, a stage state and the two weighted sums.
#[derive(Debug, Clone)]
pub struct Rk4 {
    f: Vec<Vector3<f64>>,
    stage: State,
    /// `k1x + 2 k2x + 2 k3x + k4x` (the stage velocities)
    sum_v: Vec<Vector3<f64>>,
    /// `k1v + 2 k2v + 2 k3v + k4v` times the mass (the stage forces)
    sum_f: Vec<Vector3<f64>>,
}

impl Rk4 {
    /// Scratch for `n` particles.
    pub fn new(n: usize) -> Self {
        Self { f: zeros(n), stage: State::new(zeros(n), zeros(n)), sum_v: zeros(n), sum_f: zeros(n) }
    }
}

impl Integrator for Rk4 {
    fn name(&self) -> &'static str {
        "rk4"
    }

    fn step(&mut self, s: &mut Step<'_>) -> Result<StepStats> {
        let (cur, h) = (s.cur, s.h);
        let w = s.model.inv_masses();
        // k1
        s.eval_current(&mut self.f);
        {
            let f = &self.f;
            update_particles(&mut self.sum_v, &mut self.sum_f, |i, sv, sf| {
                *sv = cur.v[i];
                *sf = f[i];
            });
            update_particles(&mut self.stage.x, &mut self.stage.v, |i, x, v| {
                *x = cur.x[i] + cur.v[i] * (0.5 * h);
                *v = cur.v[i] + f[i] * (0.5 * h * w[i]);
            });
        }
        // k2 and k3: the stage velocity is the k of x; the stage force that of v
        for c in [0.5, 1.0] {
            s.eval(&self.stage.x, &self.stage.v, &mut self.f);
            let (f, sv) = (&self.f, &self.stage.v);
            update_particles(&mut self.sum_v, &mut self.sum_f, |i, a, b| {
                *a += sv[i] * 2.0;
                *b += f[i] * 2.0;
            });
            // the next stage: x + c h k_x, v + c h k_v (reads this stage's v before replacing it)
            update_particles(&mut self.stage.x, &mut self.stage.v, |i, x, v| {
                *x = cur.x[i] + *v * (c * h);
                *v = cur.v[i] + f[i] * (c * h * w[i]);
            });
        }
        // k4
        s.eval(&self.stage.x, &self.stage.v, &mut self.f);
        let (f, v4, sum_v, sum_f) = (&self.f, &self.stage.v, &self.sum_v, &self.sum_f);
        let h6 = h / 6.0;
        update_particles(&mut s.next.x, &mut s.next.v, |i, x, v| {
            *x = cur.x[i] + (sum_v[i] + v4[i]) * h6;
            *v = cur.v[i] + (sum_f[i] + f[i]) * (h6 * w[i]);
        });
        s.advance_time();
        Ok(StepStats::default())
    }
}
