//! Symplectic (semi-implicit) Euler: the velocity first, then the position with the new velocity,
//!
//! `v(t+h) = v(t) + h f(x(t), v(t)) / m`, `x(t+h) = x(t) + h v(t+h)`.
//!
//! First order, one force evaluation, symplectic: on an undamped spring the energy oscillates
//! but does not drift, for `w h < 2` (`w = sqrt(k/m)`); above that it explodes.

use nalgebra::Vector3;

use super::{Integrator, StepStats, zeros};
use crate::error::Result;
use crate::forces::ForceField;
use crate::model::Model;
use crate::state::State;

/// Symplectic Euler; scratch: one force buffer.
#[derive(Debug, Clone)]
pub struct SymplecticEuler {
    f: Vec<Vector3<f64>>,
    finite: bool,
}

impl SymplecticEuler {
    /// Scratch for `n` particles.
    pub fn new(n: usize) -> Self {
        Self { f: zeros(n), finite: false }
    }
}

impl Integrator for SymplecticEuler {
    fn name(&self) -> &'static str {
        "symplectic_euler"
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
                let vn = cur.v[i] + f * (h * w[i]);
                *v = vn;
                *x = cur.x[i] + vn * h;
            },
        );
        next.t = cur.t + h;
        Ok(StepStats::default())
    }

    fn checked_finite(&self) -> bool {
        self.finite
    }
}
