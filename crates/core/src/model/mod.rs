//! The model: everything a step never changes (masses, springs, anchors, obstacles,
//! constraints, bodies, collision settings), validated once by [`ModelBuilder::build`]. Plain
//! data: no force or integrator code here. The model is what seed parts 2 and 3 (particles
//! with masses, springs with dampers), 6 (obstacles and distance constraints) and 11 (anchors,
//! soft bodies) describe before any time stepping.
//!
//! Map of the module (arrows point down only):
//! - this file: [`Model`] and its read-only accessors.
//! - [`elements`]: the plain elements ([`SpringLaw`], [`Springs`], [`Anchor`], [`Obstacle`]
//!   with its [`Shape`] ([`Plane`], [`Sphere`]), [`DistanceConstraint`] with its
//!   [`DistanceKind`], [`CollisionSettings`], [`ObstacleMesh`]).
//! - [`bodies`]: [`Body`], the particles of one builder call and its surface.
//! - [`builder`]: [`ModelBuilder`] and its per-element insertions, each checked before it
//!   changes anything.
//! - [`batch`]: all-or-nothing insertions of many elements ([`ModelBuilder::add_particles`],
//!   [`ModelBuilder::add_springs`], [`ModelBuilder::fix_all`]) and
//!   [`ModelBuilder::all_or_nothing`], which undoes what a failing composite call added.
//! - [`build`]: [`ModelBuilder::build`], the final validation into a [`Model`].
//!
//! The builders of whole bodies (cloth, rope, soft body) are in [`crate::builders`].

pub mod batch;
pub mod bodies;
pub mod build;
pub mod builder;
pub mod elements;

pub use batch::Mark;
pub use bodies::Body;
pub use builder::ModelBuilder;
pub use elements::{
    Anchor, CollisionSettings, DistanceConstraint, DistanceKind, Obstacle, ObstacleMesh, Plane, Shape,
    Sphere, SpringLaw, Springs,
};

use nalgebra::Vector3;

use crate::state::State;

/// Everything a step never changes. Built (and validated) by [`ModelBuilder::build`].
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub(crate) masses: Vec<f64>,
    pub(crate) inv_masses: Vec<f64>,
    pub(crate) fixed: Vec<bool>,
    pub(crate) springs: Springs,
    pub(crate) law: SpringLaw,
    pub(crate) anchors: Vec<Anchor>,
    pub(crate) gravity: Vector3<f64>,
    pub(crate) obstacles: Vec<Obstacle>,
    pub(crate) constraints: Vec<DistanceConstraint>,
    pub(crate) bodies: Vec<Body>,
    pub(crate) collisions: Option<CollisionSettings>,
    pub(crate) obstacle_meshes: Vec<ObstacleMesh>,
    pub(crate) initial: State,
}

impl Model {
    /// Number of particles.
    pub fn particle_count(&self) -> usize {
        self.masses.len()
    }
    /// Number of springs.
    pub fn spring_count(&self) -> usize {
        self.springs.len()
    }
    /// Particle masses [kg] (the given mass also for fixed particles).
    pub fn masses(&self) -> &[f64] {
        &self.masses
    }
    /// Inverse masses [1/kg]; 0 for fixed particles (infinite mass).
    pub fn inv_masses(&self) -> &[f64] {
        &self.inv_masses
    }
    /// Whether each particle is pinned.
    pub fn fixed(&self) -> &[bool] {
        &self.fixed
    }
    /// The numbering of the free (unpinned) particles that the implicit solvers' systems use:
    /// `(free, particle)`, with `free[p]` the free index of particle `p` (`u32::MAX` if pinned)
    /// and `particle[a]` the particle of free index `a`, ascending.
    pub fn free_numbering(&self) -> (Vec<u32>, Vec<u32>) {
        let mut free = vec![u32::MAX; self.fixed.len()];
        let mut particle = Vec::new();
        for (p, (slot, &fixed)) in free.iter_mut().zip(&self.fixed).enumerate() {
            if !fixed {
                *slot = particle.len() as u32;
                particle.push(p as u32);
            }
        }
        (free, particle)
    }
    /// The springs.
    pub fn springs(&self) -> &Springs {
        &self.springs
    }
    /// The spring law shared by all springs.
    pub fn spring_law(&self) -> SpringLaw {
        self.law
    }
    /// Anchors to fixed points in space.
    pub fn anchors(&self) -> &[Anchor] {
        &self.anchors
    }
    /// Gravitational acceleration [m/s^2].
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }
    /// Static obstacles.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }
    /// Collision settings, if collisions are on.
    pub fn collisions(&self) -> Option<&CollisionSettings> {
        self.collisions.as_ref()
    }
    /// Static triangle-mesh obstacles (handled by hooke-collide).
    pub fn obstacle_meshes(&self) -> &[ObstacleMesh] {
        &self.obstacle_meshes
    }
    /// Distance constraints (projected by Verlet).
    pub fn constraints(&self) -> &[DistanceConstraint] {
        &self.constraints
    }
    /// Bodies made by the builders, in creation order.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }
    /// The state the builder described (time 0; fixed particles at rest).
    pub fn initial_state(&self) -> State {
        self.initial.clone()
    }
    /// That state, borrowed (no copy).
    pub fn initial(&self) -> &State {
        &self.initial
    }
    /// Whether any force depends on velocity (dampers, obstacle damping or friction).
    pub fn has_velocity_forces(&self) -> bool {
        self.springs.damping.iter().any(|&c| c != 0.0)
            || self.anchors.iter().any(|a| a.damping != 0.0)
            || self.obstacles.iter().any(|o| o.damping != 0.0 || o.friction != 0.0)
    }
}

#[cfg(test)]
mod tests;
