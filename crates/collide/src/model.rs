//! From a [`hooke_core::Model`] to its collision forces: the soft bodies' contacts (when the
//! model has collisions on), its static mesh obstacles and the last contacts of a simulation.
//! The entry points that attach them to a [`hooke_core::Simulation`] are in [`crate::attach`].
//!
//! ```
//! use hooke_core::mesh::{shapes, tetrahedralize, Method, TetrahedralizeOptions};
//! use hooke_core::{CollisionSettings, IntegratorConfig, ModelBuilder};
//! let cube = tetrahedralize(&shapes::cuboid([0.2, 0.2, 0.2]).unwrap(),
//!     &TetrahedralizeOptions { spacing: 0.1, method: Method::Bcc, seed: 0 }).unwrap();
//! let mut b = ModelBuilder::new();
//! b.add_soft_body(&cube, 500.0, 1e4, 1.0, None).unwrap();
//! b.enable_collisions(CollisionSettings { self_collisions: false, ..Default::default() }).unwrap();
//! let model = b.build().unwrap();
//! let mut sim = hooke_core::Simulation::new(model, IntegratorConfig::ImplicitEuler(Default::default()), 1e-2).unwrap();
//! hooke_collide::model::attach(&mut sim).unwrap();
//! sim.step().unwrap();
//! ```

use hooke_core::{Model, Simulation};

use crate::{ContactForces, Result};

/// The contact forces between the model's soft bodies under the model's own collision
/// settings, or `None` when collisions are off or no body has tets
/// ([`crate::attach::contact_forces`] with the model's settings).
pub fn contact_forces(model: &Model) -> Result<Option<ContactForces>> {
    match model.collisions() {
        Some(settings) => crate::attach::contact_forces(model, settings),
        None => Ok(None),
    }
}

pub use crate::attach::mesh_obstacles;

/// Adds the model's collision forces (mesh obstacles, then contacts) to `sim`; returns
/// whether the contact force was added. The same as [`crate::attach::attach`], kept at this
/// path for existing callers.
pub fn attach(sim: &mut Simulation) -> hooke_core::Result<bool> {
    crate::attach::attach(sim)
}

/// The contacts of the last refresh ([`Simulation::refresh_externals`]: at the start of the last
/// step, or later at the current state), if the simulation has a contact force.
pub fn last_contacts(sim: &Simulation) -> Option<&crate::Contacts> {
    sim.externals().iter().find_map(|e| e.as_any().downcast_ref::<ContactForces>()).map(|c| c.contacts())
}
