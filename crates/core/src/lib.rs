//! hooke-core: the mass-spring engine of hooke, free of Python.
//!
//! Map of the crate (data below, physics above; arrows point down only):
//! - [`model`]: [`ModelBuilder`] -> [`Model`] (masses, springs, anchors, obstacles,
//!   constraints, bodies), validated once; [`state`]: [`State`] (x, v, t).
//! - [`forces`]: per-element kernels ([`forces::spring`], [`forces::gravity`],
//!   [`forces::obstacle`]), the deterministic parallel loop [`ForceField`] and [`forces::energy`].
//! - [`integrate`]: one file per scheme (explicit Euler, symplectic Euler, midpoint/RK2, RK4,
//!   position Verlet, velocity Verlet) behind [`Integrator`]; [`constraints`]: Verlet's
//!   projection of distance and non-penetration constraints.
//! - [`diagnostics`]: momenta and the critical time step; [`divergence`]: the energy budget
//!   by which [`Simulation`] catches a blow-up while it is still finite; [`memory`]: fallible
//!   allocation and memory estimates for sizes from user input and files.
//! - [`builders`]: cloth grids and ropes.
//! - [`mesh`]: triangle and tet meshes, their files, tetrahedralisation, embedding.
//! - [`Simulation`]: model + state + integrator, with the divergence guard.
//!
//! Units are SI, f64 throughout, y up, gravity (0, -9.81, 0) by default.

pub mod builders;
pub mod constraints;
pub mod diagnostics;
pub mod divergence;
pub mod error;
pub mod forces;
pub mod integrate;
pub mod memory;
pub mod mesh;
pub mod model;
pub mod parallel;
pub mod simulation;
pub mod state;
#[cfg(test)]
pub(crate) mod testing;

pub use builders::ClothSpec;
pub use diagnostics::{angular_momentum, critical_dt, momentum};
pub use error::{Error, Result};
pub use forces::external::{ExternalForce, ExternalStats};
pub use forces::{Energy, ForceField, energy};
pub use constraints::{Projection, VerletOptions};
pub use integrate::{
    INTEGRATOR_NAMES, ImplicitOptions, Integrator, IntegratorConfig, LinearSolver, Preconditioner, Step,
    StepStats, Unconverged,
};
pub use model::{
    Anchor, Body, CollisionSettings, DistanceConstraint, DistanceKind, Model, ModelBuilder, Obstacle,
    ObstacleMesh, Plane, Shape, Sphere, SpringLaw, Springs,
};
pub use simulation::Simulation;
pub use state::State;
