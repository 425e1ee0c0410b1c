//! hooke-core: the mass-spring engine of hooke, free of Python.
//!
//! Map of the crate, top to bottom; a module uses only modules listed below it (the import
//! graph is a DAG), and every module uses [`error`]:
//! - [`Simulation`] ([`simulation`]): model + state + integrator, with the divergence guard.
//! - [`integrate`]: one file per scheme (explicit and symplectic Euler, midpoint/RK2, RK4,
//!   position Verlet, velocity Verlet, implicit Euler) behind [`Integrator`], which works on
//!   a [`Step`] context.
//! - [`constraints`]: Verlet's options and its projection of distance and non-penetration
//!   constraints.
//! - [`divergence`]: the energy budget by which [`Simulation`] catches a blow-up while it is
//!   still finite; [`diagnostics`]: momenta and the critical time step.
//! - [`forces`]: per-element kernels ([`forces::spring`], [`forces::gravity`],
//!   [`forces::obstacle`]), their Jacobians, the deterministic parallel loop [`ForceField`]
//!   and [`forces::energy`].
//! - [`builders`]: cloth grids and ropes.
//! - [`model`]: [`ModelBuilder`] -> [`Model`] (masses, springs, anchors, obstacles,
//!   constraints, bodies), validated once.
//! - [`mesh`]: triangle and tet meshes, their files, tetrahedralisation, embedding.
//! - `linear` (crate-private): implicit Euler's linear algebra (spring operator, conjugate
//!   gradients, multigrid, sparse Cholesky).
//! - [`state`]: [`State`] (x, v, t); [`parallel`]: the chunk size of the parallel loops;
//!   [`memory`]: fallible allocation and memory estimates for sizes from user input and files.
//!
//! Units are SI, f64 throughout, y up, gravity (0, -9.81, 0) by default.

pub mod builders;
pub mod constraints;
pub mod diagnostics;
pub mod divergence;
pub mod error;
pub mod forces;
pub mod integrate;
pub(crate) mod linear;
pub mod memory;
pub mod mesh;
pub mod model;
pub mod parallel;
pub mod simulation;
pub mod state;
#[cfg(test)]
pub(crate) mod testing;

pub use builders::ClothSpec;
pub use constraints::{Projection, VerletOptions};
pub use diagnostics::{angular_momentum, critical_dt, momentum};
pub use error::{Error, Result};
pub use forces::drag::Drag;
pub use forces::external::{ContactUpdate, ExternalForce, ExternalStats};
pub use forces::{Energy, ForceField, energy};
pub use integrate::{Acceleration, ProjectiveDynamics, ProjectiveOptions};
pub use integrate::{
    INTEGRATOR_NAMES, ImplicitOptions, Integrator, IntegratorConfig, LinearSolver, Preconditioner, Step,
    StepStats, Unconverged,
};
pub use model::{
    Anchor, Body, CollisionSettings, DistanceConstraint, DistanceKind, Model, ModelBuilder, Obstacle,
    ObstacleMesh, Plane, Shape, Sphere, SpringLaw, Springs,
};
pub use simulation::{Simulation, SpringSelection};
pub use state::State;
