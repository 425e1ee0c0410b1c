//! The interface every scheme implements: [`Integrator`], the context one step works on
//! ([`Step`]: model, forces, current and next state, `h`) and what a step reports
//! ([`StepStats`]). No formula of the seed lives here; the schemes' files transcribe them.

use nalgebra::Vector3;

use crate::error::Result;
use crate::forces::ForceField;
use crate::model::Model;
use crate::state::State;

/// What a step reports besides the new state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepStats {
    /// Solver or constraint iterations used by the step (0 for plain explicit schemes).
    pub iterations: u32,
    /// Final relative residual of an iterative solver (0 when there is none).
    pub residual: f64,
    /// Largest remaining constraint violation after projection [m] (0 without constraints).
    pub constraint_error: f64,
    /// Number of particles penetrating an obstacle at the end of the step, plus the contacts
    /// external forces (collisions) found at its start.
    pub contacts: u32,
    /// Wall time spent in collision detection during the step [s].
    pub collision_seconds: f64,
    /// Whether a linear solve of the step ended above its tolerance (implicit Euler).
    pub unconverged: bool,
}

/// What one step works on: the model, its force loop, the state it starts from, the state it
/// writes and the time step `h` [s]. Integrators and their helpers take this one context
/// instead of the five arguments one by one.
#[derive(Debug)]
pub struct Step<'a> {
    /// The model being stepped (masses, springs, obstacles, constraints).
    pub model: &'a Model,
    /// The force loop of `model`, with its external forces.
    pub forces: &'a mut ForceField,
    /// The state at the start of the step.
    pub cur: &'a State,
    /// The state at its end, which the step writes (every particle, and `t`).
    pub next: &'a mut State,
    /// The time step [s].
    pub h: f64,
}

impl Step<'_> {
    /// Writes the total force at `(x, v)` into `f` (the model's force loop).
    #[inline]
    pub fn eval(&mut self, x: &[Vector3<f64>], v: &[Vector3<f64>], f: &mut [Vector3<f64>]) {
        self.forces.eval(self.model, x, v, f);
    }

    /// Writes the total force at the start of the step into `f`.
    #[inline]
    pub fn eval_current(&mut self, f: &mut [Vector3<f64>]) {
        self.forces.eval(self.model, &self.cur.x, &self.cur.v, f);
    }

    /// Sets `next.t` to the time at the end of the step.
    #[inline]
    pub fn advance_time(&mut self) {
        self.next.t = self.cur.t + self.h;
    }
}

/// One time-stepping scheme. `step` must write every particle of `next` (and `next.t`).
pub trait Integrator: Send + Sync + std::fmt::Debug {
    /// The name accepted by [`IntegratorConfig::from_name`](super::IntegratorConfig::from_name).
    fn name(&self) -> &'static str;
    /// Writes the state `s.h` seconds after `s.cur` into `s.next`.
    fn step(&mut self, s: &mut Step<'_>) -> Result<StepStats>;
    /// Forgets anything derived from earlier steps (the state was set from outside).
    fn reset(&mut self) {}
    /// The model's spring stiffnesses or dampings, gravity or the external forces changed (its
    /// particles, pins and springs' ends did not): refresh whatever was derived from them.
    /// The default forgets the earlier steps ([`Integrator::reset`]).
    fn parameters_changed(&mut self, model: &Model) -> Result<()> {
        let _ = model;
        self.reset();
        Ok(())
    }
    /// Whether the last `step` already checked that `next` is all finite (fused into its
    /// update loop), so the simulation need not scan it again.
    fn checked_finite(&self) -> bool {
        false
    }
}
