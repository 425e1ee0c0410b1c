//! Time integrators, one per file, each a transcription of its formula in the seed (parts 4
//! to 9; restated with their files in `docs/physics.md`):
//!
//! | integrator | file | order | force evaluations | stability (undamped, `w = sqrt(k/m)`) |
//! |---|---|---|---|---|
//! | explicit Euler | [`euler`] | 1 | 1 | none: energy grows by `1 + (w h)^2` every step |
//! | symplectic Euler | [`euler`] (the same loop, the new velocity in `x`) | 1 | 1 | `w h < 2` |
//! | midpoint (the seed's RK2) | [`midpoint`] | 2 | 2 | none: energy grows by `1 + (w h)^4 / 4` |
//! | RK4 | [`rk4`] | 4 | 4 | `w h < 2 sqrt(2)` |
//! | position Verlet (+ constraints) | [`verlet`] | 2 | 1 | `w h < 2` |
//! | velocity Verlet | [`velocity_verlet`] | 2 | 2 (1 without velocity forces) | `w h < 2` |
//! | implicit Euler | [`implicit_euler`] | 1 | 1 + one sparse solve per Newton iteration | unconditional |
//! | projective dynamics | [`projective`] | 1 | 1 explicit + per iteration a local step and 3 solves with one factor | unconditional (springs; obstacles explicit) |
//!
//! Besides the schemes: [`step`] holds the interface ([`Integrator`], the [`Step`] context,
//! [`StepStats`]); this file the [`IntegratorConfig`] that names and builds them, and the
//! per-particle update loops they share. Verlet's options ([`VerletOptions`], [`Projection`])
//! live with its projection in [`crate::constraints`]; implicit Euler's linear algebra in
//! [`crate::linear`].
//!
//! An integrator reads the current [`State`](crate::State) and writes the next one; it may
//! keep scratch buffers but no physics state a user cannot read back.
//! [`Simulation`](crate::Simulation) checks the result for non-finite values and keeps the
//! last finite state.

pub mod euler;
pub mod implicit_euler;
pub mod midpoint;
pub mod projective;
pub mod rk4;
pub mod step;
pub mod velocity_verlet;
pub mod verlet;

use nalgebra::Vector3;
use rayon::prelude::*;

pub use crate::constraints::{Projection, VerletOptions};
use crate::error::{Error, Result};
use crate::model::Model;
use crate::parallel::CHUNK;
pub use euler::{ExplicitEuler, SymplecticEuler};
pub use implicit_euler::{ImplicitOptions, LinearSolver, Preconditioner, Unconverged};
pub use projective::{Acceleration, ProjectiveDynamics, ProjectiveOptions};
pub use step::{Integrator, Step, StepStats};

/// The symplectic Euler scheme, kept under its own path; it shares [`euler`]'s loop.
pub mod symplectic_euler {
    pub use super::euler::SymplecticEuler;
}

/// Which integrator a [`Simulation`](crate::Simulation) uses, with its options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IntegratorConfig {
    /// [`euler::ExplicitEuler`].
    Euler,
    /// [`euler::SymplecticEuler`].
    SymplecticEuler,
    /// [`midpoint::Midpoint`] (the seed's RK2).
    Midpoint,
    /// [`rk4::Rk4`].
    Rk4,
    /// [`verlet::Verlet`] with constraint projection.
    Verlet(VerletOptions),
    /// [`velocity_verlet::VelocityVerlet`].
    VelocityVerlet,
    /// [`implicit_euler::ImplicitEuler`].
    ImplicitEuler(ImplicitOptions),
    /// [`projective::ProjectiveDynamics`].
    ProjectiveDynamics(ProjectiveOptions),
}

/// The integrator names [`IntegratorConfig::from_name`] accepts.
pub const INTEGRATOR_NAMES: &str = "euler, symplectic_euler, midpoint (rk2), rk4, verlet, velocity_verlet, implicit_euler, projective_dynamics";

impl IntegratorConfig {
    /// Parses an integrator name (`"rk2"` is an alias of `"midpoint"`).
    pub fn from_name(name: &str) -> Result<Self> {
        Ok(match name {
            "euler" | "explicit_euler" => Self::Euler,
            "symplectic_euler" | "semi_implicit_euler" => Self::SymplecticEuler,
            "midpoint" | "rk2" => Self::Midpoint,
            "rk4" => Self::Rk4,
            "verlet" => Self::Verlet(VerletOptions::default()),
            "velocity_verlet" => Self::VelocityVerlet,
            "implicit_euler" | "backward_euler" => Self::ImplicitEuler(ImplicitOptions::default()),
            "projective_dynamics" | "projective" => Self::ProjectiveDynamics(ProjectiveOptions::default()),
            _ => {
                return Err(Error::UnknownName {
                    what: "integrator",
                    name: name.into(),
                    expected: INTEGRATOR_NAMES,
                });
            }
        })
    }

    /// The canonical name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Euler => "euler",
            Self::SymplecticEuler => "symplectic_euler",
            Self::Midpoint => "midpoint",
            Self::Rk4 => "rk4",
            Self::Verlet(_) => "verlet",
            Self::VelocityVerlet => "velocity_verlet",
            Self::ImplicitEuler(_) => "implicit_euler",
            Self::ProjectiveDynamics(_) => "projective_dynamics",
        }
    }

    /// Order of accuracy in `dt`.
    pub fn order(&self) -> u32 {
        match self {
            Self::Euler | Self::SymplecticEuler | Self::ImplicitEuler(_) | Self::ProjectiveDynamics(_) => 1,
            Self::Midpoint | Self::Verlet(_) | Self::VelocityVerlet => 2,
            Self::Rk4 => 4,
        }
    }

    /// Whether the scheme is explicit (subject to [`crate::critical_dt`]).
    pub fn is_explicit(&self) -> bool {
        !matches!(self, Self::ImplicitEuler(_) | Self::ProjectiveDynamics(_))
    }

    /// How far past [`crate::critical_dt`] (the limit `w h < 2`) this scheme stays stable:
    /// `sqrt(2)` for RK4, 1 for the others.
    pub fn stability_factor(&self) -> f64 {
        match self {
            Self::Rk4 => std::f64::consts::SQRT_2,
            _ => 1.0,
        }
    }

    /// Whether the scheme projects distance constraints.
    pub fn projects_constraints(&self) -> bool {
        matches!(self, Self::Verlet(_))
    }

    /// A fresh integrator for `model` (scratch, and for implicit Euler the sparse pattern and
    /// symbolic factorisation).
    pub fn build(&self, model: &Model) -> Result<Box<dyn Integrator>> {
        let n = model.particle_count();
        Ok(match *self {
            Self::Euler => Box::new(euler::ExplicitEuler::new(n)),
            Self::SymplecticEuler => Box::new(euler::SymplecticEuler::new(n)),
            Self::Midpoint => Box::new(midpoint::Midpoint::new(n)),
            Self::Rk4 => Box::new(rk4::Rk4::new(n)),
            Self::Verlet(o) => Box::new(verlet::Verlet::new(n, o)),
            Self::VelocityVerlet => Box::new(velocity_verlet::VelocityVerlet::new(n)),
            Self::ImplicitEuler(o) => {
                // the 3x3 blocks of M - h D - h^2 K (one per particle, two per spring) as values
                // and indices, their triplets, the multigrid's coarser levels or a Cholesky
                // factor's fill, and a dozen vectors of 3n: an estimate, to refuse a system
                // the machine cannot hold before the allocator aborts the process
                let blocks = n as u128 + 2 * model.spring_count() as u128;
                let bytes = blocks * 9 * 16 * 6 + 12 * 3 * 8 * n as u128;
                crate::memory::check(bytes, || {
                    format!("the implicit Euler system of {n} particles and {} springs", model.spring_count())
                })?;
                Box::new(implicit_euler::ImplicitEuler::new(model, o)?)
            }
            Self::ProjectiveDynamics(o) => Box::new(projective::ProjectiveDynamics::new(model, o)?),
        })
    }
}

/// Runs `op(i, &mut x[i], &mut v[i])` for every particle; on several threads for models of
/// more than one [`CHUNK`]. Each particle is independent, so the result never depends on it.
#[inline]
pub(crate) fn update_particles<F>(x: &mut [Vector3<f64>], v: &mut [Vector3<f64>], op: F)
where
    F: Fn(usize, &mut Vector3<f64>, &mut Vector3<f64>) + Sync + Send,
{
    if x.len() > CHUNK {
        x.par_chunks_mut(CHUNK).zip(v.par_chunks_mut(CHUNK)).enumerate().for_each(|(c, (xs, vs))| {
            for (k, (xi, vi)) in xs.iter_mut().zip(vs.iter_mut()).enumerate() {
                op(c * CHUNK + k, xi, vi);
            }
        });
    } else {
        for (i, (xi, vi)) in x.iter_mut().zip(v.iter_mut()).enumerate() {
            op(i, xi, vi);
        }
    }
}

/// Runs `op(i, &mut out[i])` for every particle, like [`update_particles`] for one array.
#[inline]
pub(crate) fn update_each<F>(out: &mut [Vector3<f64>], op: F)
where
    F: Fn(usize, &mut Vector3<f64>) + Sync + Send,
{
    if out.len() > CHUNK {
        out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, os)| {
            for (k, o) in os.iter_mut().enumerate() {
                op(c * CHUNK + k, o);
            }
        });
    } else {
        for (i, o) in out.iter_mut().enumerate() {
            op(i, o);
        }
    }
}

/// Scratch vector of `n` zeros.
pub(crate) fn zeros(n: usize) -> Vec<Vector3<f64>> {
    vec![Vector3::zeros(); n]
}
