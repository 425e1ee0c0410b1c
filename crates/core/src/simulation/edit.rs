//! Changing a running simulation without rebuilding it (what the live viewer's controls do):
//! the mouse spring ([`Drag`]), back to the initial state, another integrator, gravity, the
//! springs' stiffness and damping, the contacts' parameters and pins. Each change refreshes
//! exactly what depends on it: the force loop's spring layout, the integrator's cached
//! factorisation (projective dynamics re-factorises once, keeping its symbolic analysis; a
//! change of pins rebuilds the integrator, whose unknowns are the free particles), the
//! critical step, and the divergence guard's baseline, taken anew at the next step (the user
//! did work on the system).

use nalgebra::Vector3;

use super::{Simulation, check_config};
use crate::diagnostics;
use crate::error::{Error, Result};
use crate::forces::drag::{Drag, DragForce};
use crate::forces::external::{ContactUpdate, ExternalForce};
use crate::integrate::IntegratorConfig;

fn is_drag(e: &dyn ExternalForce) -> bool {
    e.as_any().is::<DragForce>()
}

/// Which springs a parameter change applies to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpringSelection {
    /// Every spring of the model.
    All,
    /// The springs with both ends in body `i` (index into [`crate::Model::bodies`]).
    Body(usize),
}

impl Simulation {
    /// Pulls the point `sum_a w_a x_a` of `particles` toward `target` with a mouse spring
    /// ([`crate::forces::drag`]), replacing any earlier one; gains left `None` get the defaults
    /// of [`Drag::with_defaults`] for this simulation's step and integrator.
    pub fn set_drag(
        &mut self,
        particles: &[u32],
        weights: &[f64],
        target: Vector3<f64>,
        stiffness: Option<f64>,
        damping: Option<f64>,
        max_force: Option<f64>,
    ) -> Result<()> {
        let explicit = !matches!(self.config, IntegratorConfig::ImplicitEuler(_));
        let drag = Drag::with_defaults(
            &self.model,
            particles,
            weights,
            target,
            stiffness,
            damping,
            max_force,
            self.dt,
            explicit,
        )?;
        self.install_drag(Some(drag));
        Ok(())
    }

    /// Moves the target of the current drag to `target` [m] (the pointer moved).
    pub fn set_drag_target(&mut self, target: Vector3<f64>) -> Result<()> {
        let Some(mut drag) = self.drag().cloned() else {
            return Err(Error::Unsupported(
                "set_drag_target: no drag is active (call set_drag first)".into(),
            ));
        };
        if !target.iter().all(|c| c.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "drag target",
                reason: format!("must be finite, got [{}, {}, {}]", target.x, target.y, target.z),
            });
        }
        drag.target = target;
        self.install_drag(Some(drag));
        Ok(())
    }

    /// Lets go of the drag, if any.
    pub fn clear_drag(&mut self) {
        if self.drag().is_some() {
            self.install_drag(None);
        }
    }

    /// The current drag, if any.
    pub fn drag(&self) -> Option<&Drag> {
        self.forces.externals().iter().find_map(|e| e.as_any().downcast_ref::<DragForce>()).map(|d| &d.drag)
    }

    fn install_drag(&mut self, drag: Option<Drag>) {
        self.forces.remove_externals(is_drag);
        if let Some(drag) = drag {
            // last, after the contacts: the other forces keep their order and their sums' bits
            self.forces.add_external(Box::new(DragForce { drag }));
        }
        // the integrator keeps what it derived from the model (a factorisation); a drag is an
        // external force, taken at each step like the contacts
        self.externals_fresh = false;
        self.budget = None;
    }

    /// Back to the model's initial state (time 0, no steps), the drag let go. Parameters
    /// changed since (gravity, springs, contacts, pins) stay as changed.
    pub fn reset(&mut self) {
        self.forces.remove_externals(is_drag);
        self.state = self.model.initial_state();
        for (i, v) in self.state.v.iter_mut().enumerate() {
            if self.model.fixed[i] {
                *v = Vector3::zeros();
            }
        }
        self.next = self.state.clone();
        self.steps = 0;
        self.last = Default::default();
        self.integrator.reset();
        self.externals_fresh = false;
        self.budget = None;
    }

    /// Steps on from the current state with another integrator (built for this model).
    pub fn set_integrator(&mut self, config: IntegratorConfig) -> Result<()> {
        check_config(&self.model, &config)?;
        self.integrator = config.build(&self.model)?;
        self.config = config;
        self.externals_fresh = false;
        self.budget = None;
        Ok(())
    }

    /// Changes gravity [m/s^2].
    pub fn set_gravity(&mut self, g: Vector3<f64>) -> Result<()> {
        if !g.iter().all(|c| c.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "gravity",
                reason: format!("must be finite, got [{}, {}, {}]", g.x, g.y, g.z),
            });
        }
        self.model.gravity = g;
        self.parameters_changed()
    }

    /// Sets the stiffness (and/or damping) of the selected springs; `None` keeps a value.
    /// Returns how many springs were changed.
    pub fn set_spring_params(
        &mut self,
        which: SpringSelection,
        stiffness: Option<f64>,
        damping: Option<f64>,
    ) -> Result<usize> {
        for (name, v) in [("spring stiffness", stiffness), ("spring damping", damping)] {
            if let Some(v) = v
                && !(v.is_finite() && v >= 0.0)
            {
                return Err(Error::InvalidParameter {
                    name,
                    reason: format!("must be finite and >= 0, got {v}"),
                });
            }
        }
        let selected: Vec<usize> = match which {
            SpringSelection::All => (0..self.model.spring_count()).collect(),
            SpringSelection::Body(b) => {
                let bodies = self.model.bodies();
                let Some(body) = bodies.get(b) else {
                    return Err(Error::InvalidParameter {
                        name: "body",
                        reason: format!("body {b} out of range (the model has {})", bodies.len()),
                    });
                };
                let mut inside = vec![false; self.model.particle_count()];
                for &p in &body.particles {
                    inside[p as usize] = true;
                }
                let ends = &self.model.springs().ends;
                (0..ends.len())
                    .filter(|&s| inside[ends[s][0] as usize] && inside[ends[s][1] as usize])
                    .collect()
            }
        };
        let sp = &mut self.model.springs;
        for &s in &selected {
            if let Some(k) = stiffness {
                sp.stiffness[s] = k;
            }
            if let Some(c) = damping {
                sp.damping[s] = c;
            }
        }
        self.forces.relayout(&self.model);
        self.parameters_changed()?;
        Ok(selected.len())
    }

    /// Changes the contact parameters between soft bodies (checked as
    /// [`crate::CollisionSettings::validate`] does) and returns the `[stiffness, damping,
    /// friction]` in force; an error when the simulation has no body collisions.
    pub fn set_contact_params(&mut self, update: ContactUpdate) -> Result<[f64; 3]> {
        for (name, v) in [
            ("contact stiffness", update.stiffness),
            ("contact damping", update.damping),
            ("friction", update.friction),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && v >= 0.0)
            {
                return Err(Error::InvalidParameter {
                    name,
                    reason: format!("must be finite and >= 0, got {v}"),
                });
            }
        }
        let mut now = None;
        for e in self.forces.externals_mut() {
            if let Some(v) = e.update_contacts(&update) {
                now = Some(v);
            }
        }
        let Some(now) = now else {
            return Err(Error::Unsupported(
                "set_contact_params: this simulation has no contacts between soft bodies (enable_collisions)"
                    .into(),
            ));
        };
        if let Some(c) = &mut self.model.collisions {
            [c.stiffness, c.damping, c.friction] = now;
        }
        self.parameters_changed()?;
        Ok(now)
    }

    /// Pins `particle` (at `position` when given, else where it is), at rest.
    pub fn pin(&mut self, particle: usize, position: Option<Vector3<f64>>) -> Result<()> {
        self.check_particle(particle)?;
        if let Some(p) = position {
            if !p.iter().all(|c| c.is_finite()) {
                return Err(Error::InvalidParticle {
                    particle,
                    reason: format!("pin position must be finite, got [{}, {}, {}]", p.x, p.y, p.z),
                });
            }
            self.state.x[particle] = p;
        }
        self.state.v[particle] = Vector3::zeros();
        self.set_fixed(&[particle], true)
    }

    /// Frees `particle` (its mass as built).
    pub fn unpin(&mut self, particle: usize) -> Result<()> {
        self.check_particle(particle)?;
        self.set_fixed(&[particle], false)
    }

    /// Restores the pins as the model was built: frees the particles pinned by [`Self::pin`]
    /// and pins again those [`Self::unpin`] freed (where they are now). Returns how many
    /// particles changed.
    pub fn unpin_all(&mut self) -> Result<usize> {
        let n = self.model.particle_count();
        let changed: Vec<usize> = (0..n).filter(|&i| self.model.fixed[i] != self.built_fixed[i]).collect();
        let (free, pin): (Vec<usize>, Vec<usize>) = changed.iter().partition(|&&i| !self.built_fixed[i]);
        self.set_fixed(&free, false)?;
        for &p in &pin {
            self.state.v[p] = Vector3::zeros();
        }
        self.set_fixed(&pin, true)?;
        Ok(changed.len())
    }

    fn check_particle(&self, particle: usize) -> Result<()> {
        let n = self.model.particle_count();
        if particle >= n {
            return Err(Error::InvalidParameter {
                name: "particle",
                reason: format!("particle {particle} out of range (the model has {n})"),
            });
        }
        Ok(())
    }

    fn set_fixed(&mut self, particles: &[usize], fixed: bool) -> Result<()> {
        let before = (self.model.fixed.clone(), self.model.inv_masses.clone());
        for &p in particles {
            self.model.fixed[p] = fixed;
            self.model.inv_masses[p] = if fixed { 0.0 } else { 1.0 / self.model.masses[p] };
        }
        // the implicit solvers' unknowns are the free particles: build the integrator afresh
        match self.config.build(&self.model) {
            Ok(integrator) => self.integrator = integrator,
            Err(e) => {
                (self.model.fixed, self.model.inv_masses) = before;
                return Err(e);
            }
        }
        self.critical_dt = diagnostics::critical_dt(&self.model);
        self.externals_fresh = false;
        self.budget = None;
        Ok(())
    }

    /// What every parameter change ends with.
    fn parameters_changed(&mut self) -> Result<()> {
        self.integrator.parameters_changed(&self.model)?;
        self.critical_dt = diagnostics::critical_dt(&self.model);
        self.externals_fresh = false;
        self.budget = None;
        Ok(())
    }
}
