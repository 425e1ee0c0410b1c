//! From a [`hooke_core::Model`] to its collision forces: the soft bodies' contacts (when the
//! model has collisions on) and its static mesh obstacles. This is the composition that the
//! bindings (and Rust users) apply to a [`hooke_core::Simulation`].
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

use crate::{Config, ContactForces, ContactParams, NO_BODY, Obstacle, Result, StaticObstacles};

/// The contact forces between the model's soft bodies (the bodies with tets), or `None` when
/// collisions are off or no body has tets. Body indices are the model's.
pub fn contact_forces(model: &Model) -> Result<Option<ContactForces>> {
    let Some(settings) = model.collisions() else { return Ok(None) };
    let mut vertex_body = vec![NO_BODY; model.particle_count()];
    let (mut tets, mut tet_body) = (Vec::new(), Vec::new());
    for (b, body) in model.bodies().iter().enumerate() {
        if body.tets.is_empty() {
            continue;
        }
        for &p in &body.particles {
            vertex_body[p as usize] = b as u32;
        }
        for t in &body.tets {
            tets.push(t.map(|k| body.particles[k as usize]));
            tet_body.push(b as u32);
        }
    }
    if tets.is_empty() {
        return Ok(None);
    }
    let config = Config {
        cell_size: settings.cell_size,
        self_collisions: settings.self_collisions,
        ..Config::default()
    };
    let params = ContactParams {
        stiffness: settings.stiffness,
        damping: settings.damping,
        friction: settings.friction,
        config,
    };
    ContactForces::try_new(tets, tet_body, vertex_body, params).map(Some)
}

/// One static-obstacle force per mesh obstacle of the model.
pub fn mesh_obstacles(model: &Model) -> Result<Vec<StaticObstacles>> {
    model
        .obstacle_meshes()
        .iter()
        .map(|m| {
            let o = Obstacle::mesh(&m.surface.vertices, &m.surface.triangles)?;
            StaticObstacles::try_new(vec![o], m.stiffness, m.damping)
        })
        .collect()
}

/// Adds the model's collision forces (contacts, mesh obstacles) to `sim`; returns whether the
/// contact force was added.
pub fn attach(sim: &mut Simulation) -> hooke_core::Result<bool> {
    let contacts = contact_forces(sim.model())?;
    for o in mesh_obstacles(sim.model())? {
        sim.add_external_force(Box::new(o));
    }
    let any = contacts.is_some();
    if let Some(c) = contacts {
        sim.add_external_force(Box::new(c));
    }
    Ok(any)
}

/// The contacts of the last refresh ([`Simulation::refresh_externals`]: at the start of the last
/// step, or later at the current state), if the simulation has a contact force.
pub fn last_contacts(sim: &Simulation) -> Option<&crate::Contacts> {
    sim.externals().iter().find_map(|e| e.as_any().downcast_ref::<ContactForces>()).map(|c| c.contacts())
}
