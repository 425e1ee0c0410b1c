//! Forces computed outside hooke-core and composed into a [`crate::Simulation`]: the contact
//! forces of hooke-collide implement [`ExternalForce`], so core never depends on collide.

use nalgebra::{Matrix3, Vector3};

use crate::error::Result;
use crate::model::Model;

/// What an external force reports about the last step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExternalStats {
    /// Number of active contacts (penetrating points).
    pub contacts: u32,
    /// Wall time spent in detection during the last `begin_step` [s].
    pub seconds: f64,
}

/// A change of a contact force's parameters ([`ExternalForce::update_contacts`]); `None`
/// keeps a value.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactUpdate {
    /// Contact stiffness [N/m].
    pub stiffness: Option<f64>,
    /// Contact damping [N s/m].
    pub damping: Option<f64>,
    /// Coulomb friction coefficient.
    pub friction: Option<f64>,
}

/// What [`ExternalForce::coupling_blocks`] calls with each block: `(i, j, df/dx block,
/// df/dv block)`.
pub type BlockSink<'a> = dyn FnMut(u32, u32, &Matrix3<f64>, &Matrix3<f64>) + 'a;

/// A force field that is refreshed once per step (collision detection) and then evaluated
/// at every stage of the integrator.
///
/// Contract:
/// - `begin_step` sees the state at the start of the step and may do expensive work
///   (detection); it must be deterministic (same bits for any thread count).
/// - `add_forces` adds (never overwrites) the force at `(x, v)` into `f`; it must be cheap and
///   depend only on what `begin_step` found and on `(x, v)`.
/// - `add_jacobian_diagonals` adds the particle-diagonal 3x3 blocks of `df/dx` and `df/dv`
///   (implicit Euler keeps its sparsity pattern fixed, so only diagonal blocks are taken; they
///   must keep `-K` and `-D` positive semidefinite).
pub trait ExternalForce: Send + Sync + std::fmt::Debug {
    /// Refreshes what the force depends on (contacts) from the state at the start of a step.
    fn begin_step(&mut self, model: &Model, x: &[Vector3<f64>], v: &[Vector3<f64>]) -> Result<()>;
    /// [`ExternalForce::begin_step`] for an integrator that linearises the forces at the start
    /// of a step (implicit Euler), with `heading`: where each particle is headed at the step's
    /// end, `x + h (v + h g)` (gravity's part of explicit Euler's prediction; fixed particles
    /// where they are). The force may look there, so that a
    /// contact that starts within the step has its stiffness and damping in the Jacobians from
    /// the start (its force still zero until it penetrates). Linearised at the start alone,
    /// such a contact would be off for the whole step, and the particle would come out of it
    /// as deep as its speed takes it. The default ignores `heading`.
    fn begin_step_ahead(
        &mut self,
        model: &Model,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        heading: &[Vector3<f64>],
    ) -> Result<()> {
        let _ = heading;
        self.begin_step(model, x, v)
    }
    /// Adds the force [N] at positions `x` and velocities `v` to `f`.
    fn add_forces(&self, x: &[Vector3<f64>], v: &[Vector3<f64>], f: &mut [Vector3<f64>]);
    /// Adds the diagonal blocks of `df/dx` (into `k`) and `df/dv` (into `d`), one per particle.
    fn add_jacobian_diagonals(
        &self,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        k: &mut [Matrix3<f64>],
        d: &mut [Matrix3<f64>],
    );
    /// Adds the products of the Jacobians' coupling (off-diagonal) blocks with `y`: into `ky`
    /// for `K`, into `dy` for `D`. Implicit Euler applies them matrix-free on top of its fixed
    /// pattern, which holds the diagonal blocks, so that couplings the pattern lacks still act
    /// (and momentum is conserved). The default adds nothing: a force on each particle alone.
    fn add_coupling_product(
        &self,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        y: &[Vector3<f64>],
        ky: &mut [Vector3<f64>],
        dy: &mut [Vector3<f64>],
    ) {
        let _ = (x, v, y, ky, dy);
    }
    /// Calls `f(i, j, k, d)` with the coupling (off-diagonal, `i != j`) blocks of `df/dx` and
    /// `df/dv` at rows of particle `i` and columns of particle `j`: the blocks that
    /// [`ExternalForce::add_coupling_product`] applies (a block may come in parts, to be
    /// summed). Returns whether it listed them; the default lists none and returns `false`.
    /// Implicit Euler's Cholesky solver factorises the whole coupled system when every
    /// coupling force lists its blocks, and iterates with conjugate gradients otherwise.
    fn coupling_blocks(&self, x: &[Vector3<f64>], v: &[Vector3<f64>], f: &mut BlockSink<'_>) -> bool {
        let _ = (x, v, f);
        false
    }
    /// Whether the Jacobians couple particles (off-diagonal blocks), so that implicit Euler must
    /// apply [`ExternalForce::add_coupling_product`] on top of its pattern. Default: no.
    fn couples(&self) -> bool {
        false
    }
    /// Applies `update` if this is a force between soft bodies with contact parameters, and
    /// returns the `[stiffness, damping, friction]` in force afterwards; `None` (the default)
    /// for any other force. The values are checked by the caller.
    fn update_contacts(&mut self, update: &ContactUpdate) -> Option<[f64; 3]> {
        let _ = update;
        None
    }
    /// Potential energy of the force at `x` [J] (0 if it has none).
    fn energy(&self, x: &[Vector3<f64>]) -> f64;
    /// What the last `begin_step` found.
    fn stats(&self) -> ExternalStats;
    /// The force as `Any`, so that its owner can read its details back (the contacts).
    fn as_any(&self) -> &dyn std::any::Any;
}
