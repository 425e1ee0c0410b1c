//! A running simulation: a model, its state, an integrator and the force loop, with the
//! divergence guard: a step whose new state is not finite, or whose kinetic energy is far more
//! than the energy at the start and gravity's work can supply ([`crate::divergence`]), is
//! refused with [`Error::Divergence`], and the last state that passed the check is kept.

use nalgebra::Vector3;

use crate::diagnostics;
use crate::divergence::{self, Budget};
use crate::error::{Error, Result};
use crate::forces::obstacle::penetration;
use crate::forces::{self, Energy, ForceField};
use crate::integrate::{Integrator, IntegratorConfig, Step, StepStats};
use crate::model::Model;
use crate::state::State;

mod edit;

pub use edit::SpringSelection;

/// Steps a [`Model`] forward in time.
///
/// ```
/// use hooke_core::{ModelBuilder, Simulation, IntegratorConfig};
/// let mut b = ModelBuilder::new();
/// b.add_particle([0.0, 1.0, 0.0], 1.0, [0.0; 3]).unwrap();
/// let mut sim = Simulation::new(b.build().unwrap(), IntegratorConfig::Rk4, 1e-3).unwrap();
/// sim.step_n(1000).unwrap();
/// // free fall: y = 1 - g t^2 / 2, exact for RK4
/// assert!((sim.state().x[0].y - (1.0 - 0.5 * 9.81)).abs() < 1e-9);
/// ```
#[derive(Debug)]
pub struct Simulation {
    model: Model,
    config: IntegratorConfig,
    integrator: Box<dyn Integrator>,
    forces: ForceField,
    state: State,
    next: State,
    dt: f64,
    steps: u64,
    last: StepStats,
    critical_dt: f64,
    /// Whether the external forces were refreshed (`begin_step`) at the current state.
    externals_fresh: bool,
    /// What the divergence guard compares new states with; `None` until the first step after
    /// the state was set (taken then, from the state the step starts from).
    budget: Option<Budget>,
    /// The pins as the model was built ([`Simulation::unpin_all`] restores them).
    built_fixed: Vec<bool>,
}

impl Simulation {
    /// A simulation of `model` from its initial state with time step `dt` [s].
    pub fn new(model: Model, config: IntegratorConfig, dt: f64) -> Result<Self> {
        check_dt(dt)?;
        check_config(&model, &config)?;
        let state = model.initial_state();
        let model_fixed = model.fixed().to_vec();
        Ok(Self {
            integrator: config.build(&model)?,
            forces: ForceField::new(&model),
            next: state.clone(),
            state,
            critical_dt: diagnostics::critical_dt(&model),
            model,
            config,
            dt,
            steps: 0,
            last: StepStats::default(),
            externals_fresh: false,
            budget: None,
            built_fixed: model_fixed,
        })
    }

    /// The model being simulated.
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// The integrator configuration.
    pub fn integrator(&self) -> &IntegratorConfig {
        &self.config
    }
    /// The current state.
    pub fn state(&self) -> &State {
        &self.state
    }
    /// Time step [s].
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Changes the time step [s].
    pub fn set_dt(&mut self, dt: f64) -> Result<()> {
        check_dt(dt)?;
        self.dt = dt;
        self.integrator.reset();
        self.externals_fresh = false; // the contacts that start within a step depend on it
        Ok(())
    }
    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// Statistics of the last step.
    pub fn last_step(&self) -> &StepStats {
        &self.last
    }
    /// Estimated largest stable `dt` of the explicit integrators ([`diagnostics::critical_dt`]).
    pub fn critical_dt(&self) -> f64 {
        self.critical_dt
    }
    /// Whether `dt` exceeds what this simulation's explicit integrator is stable for.
    pub fn dt_exceeds_critical(&self) -> bool {
        self.config.is_explicit() && self.dt > self.critical_dt * self.config.stability_factor()
    }

    /// Advances one step of `dt`. If the new state is not finite, or its kinetic energy breaks
    /// the budget of [`crate::divergence`], [`Error::Divergence`] names the step and the first
    /// bad (or the fastest) particle, and the state stays the one before the step (which
    /// passed the check).
    pub fn step(&mut self) -> Result<StepStats> {
        self.refresh_externals()?;
        let budget = match self.budget {
            Some(b) => b,
            None => {
                let e = self.energy()?;
                let b = Budget::new(&self.model, &self.state, &e);
                self.budget = Some(b);
                b
            }
        };
        let mut stats = self.integrator.step(&mut Step {
            model: &self.model,
            forces: &mut self.forces,
            cur: &self.state,
            next: &mut self.next,
            h: self.dt,
        })?;
        // an integrator that checked its output in its own loop saves a pass; otherwise (or if
        // that check failed) scan for the first bad particle
        let bad = if self.integrator.checked_finite() {
            None
        } else {
            self.next.first_non_finite(self.model.fixed())
        };
        let breach = match bad {
            Some((particle, quantity)) => Some((particle, quantity, format!("has a non-finite {quantity}"))),
            None => divergence::check(&self.model, &self.next, &budget)
                .map(|b| (b.particle, "kinetic energy", b.describe())),
        };
        if let Some((particle, quantity, detail)) = breach {
            self.integrator.reset();
            return Err(Error::Divergence {
                step: self.steps + 1,
                time: self.state.t,
                particle,
                quantity,
                detail,
                // the bound of this integrator, as the warning at construction gives it
                critical_dt: self.critical_dt * self.config.stability_factor(),
            });
        }
        std::mem::swap(&mut self.state, &mut self.next);
        self.externals_fresh = false;
        self.steps += 1;
        stats.contacts = self.count_contacts();
        for e in self.forces.externals() {
            let s = e.stats();
            stats.contacts += s.contacts;
            stats.collision_seconds += s.seconds;
        }
        self.last = stats;
        Ok(stats)
    }

    /// Refreshes the external forces (collision detection) at the current state, unless that
    /// was done already: a step does it at its start (reusing a refresh of the same state),
    /// and [`Self::forces`], [`Self::energy`], [`Self::jacobians`] and the contacts of the
    /// current state need it after the state changed (a step, `set_positions`,
    /// `set_velocities`).
    pub fn refresh_externals(&mut self) -> Result<()> {
        if !self.externals_fresh {
            let ahead = self.lookahead();
            self.forces.begin_step(&self.model, &self.state.x, &self.state.v, ahead)?;
            self.externals_fresh = true;
        }
        Ok(())
    }

    /// The step over which implicit Euler linearises the forces, for the external forces'
    /// contacts that start within it ([`crate::ExternalForce::begin_step_ahead`]); `None` for
    /// the explicit integrators, which evaluate the forces at every stage.
    fn lookahead(&self) -> Option<f64> {
        (!self.config.is_explicit()).then_some(self.dt)
    }

    /// Contacts of the current state: particles inside obstacles, and the external forces'
    /// contacts as of their last refresh (current after [`Self::refresh_externals`]).
    pub fn contact_count(&self) -> u32 {
        self.count_contacts() + self.forces.externals().iter().map(|e| e.stats().contacts).sum::<u32>()
    }

    /// Advances `n` steps (stopping at the first error).
    pub fn step_n(&mut self, n: u64) -> Result<StepStats> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(self.last)
    }

    fn count_contacts(&self) -> u32 {
        if self.model.obstacles().is_empty() {
            return 0;
        }
        let fixed = self.model.fixed();
        self.state
            .x
            .iter()
            .enumerate()
            .filter(|&(i, x)| {
                !fixed[i] && self.model.obstacles().iter().any(|o| penetration(&o.shape, *x).is_some())
            })
            .count() as u32
    }

    /// Replaces all positions [m] (fixed particles may be moved this way too). The divergence
    /// guard takes its baseline anew at the next step (the user did work on the system).
    pub fn set_positions(&mut self, x: &[Vector3<f64>]) -> Result<()> {
        check_rows(x, self.model.particle_count(), "positions")?;
        self.state.x.copy_from_slice(x);
        self.externals_fresh = false;
        self.budget = None;
        self.integrator.reset();
        Ok(())
    }

    /// Replaces all velocities [m/s]; fixed particles keep zero velocity. The divergence guard
    /// takes its baseline anew at the next step.
    pub fn set_velocities(&mut self, v: &[Vector3<f64>]) -> Result<()> {
        check_rows(v, self.model.particle_count(), "velocities")?;
        for (i, (dst, src)) in self.state.v.iter_mut().zip(v).enumerate() {
            *dst = if self.model.fixed()[i] { Vector3::zeros() } else { *src };
        }
        self.externals_fresh = false;
        self.budget = None;
        self.integrator.reset();
        Ok(())
    }

    /// The total force on every particle at the current state [N], external forces (contacts)
    /// refreshed at it first.
    pub fn forces(&mut self) -> Result<Vec<Vector3<f64>>> {
        self.refresh_externals()?;
        let mut f = vec![Vector3::zeros(); self.model.particle_count()];
        self.forces.eval(&self.model, &self.state.x, &self.state.v, &mut f);
        Ok(f)
    }

    /// The true `(K, D) = (df/dx, df/dv)` at the current state, as triplets over all `3 N`
    /// degrees of freedom (unclamped; see [`crate::forces::jacobian::jacobians`]), with the
    /// external forces' blocks (contacts, as found at the current state: refreshed first).
    pub fn jacobians(
        &mut self,
    ) -> Result<(crate::forces::jacobian::Triplets, crate::forces::jacobian::Triplets)> {
        if self.lookahead().is_some() {
            // the true derivatives: without the contacts that implicit Euler's system lets act
            // before they start (the next step refreshes with them again)
            self.forces.begin_step(&self.model, &self.state.x, &self.state.v, None)?;
            self.externals_fresh = false;
        } else {
            self.refresh_externals()?;
        }
        let (x, v) = (&self.state.x, &self.state.v);
        let (mut k, mut d) = crate::forces::jacobian::jacobians(&self.model, x, v);
        let n = x.len();
        let (mut kd, mut dd) = (vec![nalgebra::Matrix3::zeros(); n], vec![nalgebra::Matrix3::zeros(); n]);
        if self.forces.external_jacobian_diagonals(x, v, &mut kd, &mut dd) {
            for i in 0..n {
                k.add_block(i, i, &kd[i]);
                d.add_block(i, i, &dd[i]);
            }
            let listed = self.forces.external_coupling_blocks(x, v, &mut |i, j, kb, db| {
                k.add_block(i as usize, j as usize, kb);
                d.add_block(i as usize, j as usize, db);
            });
            if !listed {
                return Err(Error::Unsupported(
                    "an external force does not list its coupling Jacobian blocks".into(),
                ));
            }
        }
        Ok((k, d))
    }

    /// Energies of the current state [J] (external forces' energy counts as contact energy),
    /// external forces refreshed at it first.
    pub fn energy(&mut self) -> Result<Energy> {
        self.refresh_externals()?;
        let mut e = forces::energy(&self.model, &self.state);
        e.contact += self.forces.external_energy(&self.state.x);
        Ok(e)
    }

    /// The external forces, in the order they were added.
    pub fn externals(&self) -> &[Box<dyn crate::ExternalForce>] {
        self.forces.externals()
    }

    /// Adds a force from outside core (the contact forces of hooke-collide), refreshed at the
    /// start of every step and evaluated at every stage of the integrator. Its energy joins the
    /// divergence guard's baseline, taken anew at the next step.
    pub fn add_external_force(&mut self, force: Box<dyn crate::ExternalForce>) {
        self.forces.add_external(force);
        self.integrator.reset();
        self.externals_fresh = false;
        self.budget = None;
    }

    /// The divergence guard's budget ([`crate::divergence`]), once a step has taken it.
    pub fn divergence_budget(&self) -> Option<&Budget> {
        self.budget.as_ref()
    }

    /// The warnings a user should see about this simulation's setup, in words: `dt` above the
    /// explicit integrator's critical step ([`Self::dt_exceeds_critical`]), and an integrator
    /// unstable at any step on this model ([`Self::unstable_at_any_dt`]). Empty when neither.
    pub fn setup_warnings(&self) -> Vec<String> {
        let config = self.config;
        let mut out = Vec::new();
        if self.dt_exceeds_critical() {
            out.push(format!(
                "dt = {:e} s exceeds the estimated critical time step {:.3e} s of the explicit integrator \"{}\"; \
                 the simulation will likely blow up (reduce dt or use a stabler integrator)",
                self.dt,
                self.critical_dt() * config.stability_factor(),
                config.name()
            ));
        }
        if self.unstable_at_any_dt() {
            let growth = match config {
                IntegratorConfig::Euler => "1 + (w dt)^2",
                _ => "1 + (w dt)^4 / 4",
            };
            out.push(format!(
                "the integrator \"{}\" is unstable at any dt on this model: its springs are undamped, and it \
                 multiplies an undamped oscillation's energy by {growth} every step; use \"symplectic_euler\", \
                 \"verlet\" or \"rk4\" (stable below the critical time step {:.3e} s) or \"implicit_euler\" (any dt)",
                config.name(),
                self.critical_dt()
            ));
        }
        out
    }

    /// The warning for `steps` steps whose linear solve ended above the tolerance (the worst at
    /// relative residual `worst`), or `None` when the integrator is not implicit Euler or its
    /// options do not ask to warn ([`Unconverged::Warn`](crate::Unconverged::Warn)).
    pub fn unconverged_warning(&self, steps: u64, worst: f64) -> Option<String> {
        let IntegratorConfig::ImplicitEuler(o) = &self.config else { return None };
        if o.on_unconverged != crate::Unconverged::Warn {
            return None;
        }
        Some(format!(
            "implicit Euler: {steps} step(s) ended above the {} solver's tolerance {:.0e} (worst relative residual \
             {worst:.2e}): the steps are less accurate than asked. Raise max_iterations, choose \
             preconditioner=\"multigrid\" or solver=\"cholesky\", or loosen the tolerance; \
             ImplicitEuler(on_unconverged=\"raise\") makes it an error. Further such steps are counted in \
             sim.unconverged_steps, not warned of again.",
            o.solver.name(),
            o.tolerance
        ))
    }

    /// Whether the integrator is unstable at every `dt` on this model: explicit Euler and
    /// midpoint multiply an undamped oscillator's energy by `1 + (w h)^2` and `1 + (w h)^4 / 4`
    /// every step, so a model whose springs and anchors are all undamped (and at least one
    /// stiff) grows under them at any step.
    pub fn unstable_at_any_dt(&self) -> bool {
        if !matches!(self.config, IntegratorConfig::Euler | IntegratorConfig::Midpoint) {
            return false;
        }
        let sp = self.model.springs();
        let anchors = self.model.anchors();
        let stiff = sp.stiffness.iter().any(|&k| k > 0.0) || anchors.iter().any(|a| a.stiffness > 0.0);
        let damped = sp.damping.iter().any(|&c| c > 0.0) || anchors.iter().any(|a| a.damping > 0.0);
        stiff && !damped
    }
    /// Total linear momentum [kg m/s].
    pub fn momentum(&self) -> Vector3<f64> {
        diagnostics::momentum(&self.model, &self.state)
    }
    /// Total angular momentum about the origin [kg m^2/s].
    pub fn angular_momentum(&self) -> Vector3<f64> {
        diagnostics::angular_momentum(&self.model, &self.state)
    }
}

/// Refuses an integrator that cannot step `model` (distance constraints without Verlet) or
/// whose options are out of range.
fn check_config(model: &Model, config: &IntegratorConfig) -> Result<()> {
    if !model.constraints().is_empty() && !config.projects_constraints() {
        return Err(Error::Unsupported(format!(
            "the model has {} distance constraint(s), which only the \"verlet\" integrator projects; \
             got integrator \"{}\"",
            model.constraints().len(),
            config.name()
        )));
    }
    if let IntegratorConfig::Verlet(o) = &config {
        if o.constraint_iterations == 0 {
            return Err(Error::InvalidParameter {
                name: "constraint_iterations",
                reason: "must be >= 1, got 0".into(),
            });
        }
        if o.tolerance.is_nan() || o.tolerance < 0.0 {
            return Err(Error::InvalidParameter {
                name: "tolerance",
                reason: format!("must be >= 0, got {}", o.tolerance),
            });
        }
    }
    Ok(())
}

fn check_dt(dt: f64) -> Result<()> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter { name: "dt", reason: format!("must be finite and > 0, got {dt}") })
    }
}

fn check_rows(a: &[Vector3<f64>], n: usize, what: &'static str) -> Result<()> {
    if a.len() != n {
        return Err(Error::ShapeMismatch { what, expected: n, got: a.len() });
    }
    if let Some(i) = a.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
        let v = a[i];
        return Err(Error::InvalidParticle {
            particle: i,
            reason: format!("{what} must be finite, got [{}, {}, {}]", v.x, v.y, v.z),
        });
    }
    Ok(())
}
