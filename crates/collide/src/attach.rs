//! The entry points that put collisions into a [`hooke_core::Simulation`], for the bindings
//! and Rust users alike, and the interpretation of user-given body ids.
//!
//! - [`contact_forces`]: the contact force between a model's soft bodies under given settings.
//! - [`mesh_obstacles`]: one static-obstacle force per mesh obstacle of a model.
//! - [`attach`]: what a model asks for (its mesh obstacles, and contacts between its soft
//!   bodies when it was built with [`hooke_core::ModelBuilder::enable_collisions`]).
//! - [`enable_collisions`]: contacts between a simulation's soft bodies with given
//!   [`CollisionSettings`], whatever its model says.
//! - [`body_ids`]: one body id per tet or per vertex, to the [`crate::Bodies`] arrays
//!   `tet_body` and `vertex_body` ([`BodyIds`]).
//!
//! ```
//! use hooke_core::mesh::{shapes, tetrahedralize, Method, TetrahedralizeOptions};
//! use hooke_core::{CollisionSettings, IntegratorConfig, ModelBuilder, Simulation};
//! let cube = tetrahedralize(&shapes::cuboid([0.2, 0.2, 0.2]).unwrap(),
//!     &TetrahedralizeOptions { spacing: 0.1, method: Method::Bcc, seed: 0 }).unwrap();
//! let mut b = ModelBuilder::new();
//! b.add_soft_body(&cube, 500.0, 1e4, 1.0, None).unwrap();
//! let config = IntegratorConfig::ImplicitEuler(Default::default());
//! let mut sim = Simulation::new(b.build().unwrap(), config, 1e-2).unwrap();
//! let settings = CollisionSettings { self_collisions: false, ..Default::default() };
//! assert!(hooke_collide::attach::enable_collisions(&mut sim, settings).unwrap());
//! sim.step().unwrap();
//! ```

use std::fmt;

use hooke_core::{CollisionSettings, Model, Simulation};

use crate::{Config, ContactForces, ContactParams, NO_BODY, Obstacle, StaticObstacles};

/// The contact forces between the soft bodies (the bodies with tets) of `model` under
/// `settings`, or `None` when no body has tets. Body indices are the model's.
pub fn contact_forces(model: &Model, settings: &CollisionSettings) -> crate::Result<Option<ContactForces>> {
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
pub fn mesh_obstacles(model: &Model) -> crate::Result<Vec<StaticObstacles>> {
    model
        .obstacle_meshes()
        .iter()
        .map(|m| {
            let o = Obstacle::mesh(&m.surface.vertices, &m.surface.triangles)?;
            StaticObstacles::try_new(vec![o], m.stiffness, m.damping)
        })
        .collect()
}

/// Adds the collision forces `sim`'s model asks for: one static-obstacle force per mesh
/// obstacle, then the contacts between its soft bodies if the model has collisions on.
/// Returns whether a contact force was added (not when collisions are off or no body has
/// tets). A simulation made from a model calls this once, before its first step.
pub fn attach(sim: &mut Simulation) -> hooke_core::Result<bool> {
    let contacts = match sim.model().collisions() {
        Some(settings) => contact_forces(sim.model(), settings)?,
        None => None,
    };
    for o in mesh_obstacles(sim.model())? {
        sim.add_external_force(Box::new(o));
    }
    let any = contacts.is_some();
    if let Some(c) = contacts {
        sim.add_external_force(Box::new(c));
    }
    Ok(any)
}

/// Adds contacts between `sim`'s soft bodies under `settings` (checked as
/// [`hooke_core::ModelBuilder::enable_collisions`] checks them), whether or not its model has
/// collisions on; mesh obstacles are [`attach`]'s. Returns whether a contact force was added
/// (not when no body has tets).
pub fn enable_collisions(sim: &mut Simulation, settings: CollisionSettings) -> hooke_core::Result<bool> {
    settings.validate()?;
    let contacts = contact_forces(sim.model(), &settings)?;
    let any = contacts.is_some();
    if let Some(c) = contacts {
        sim.add_external_force(Box::new(c));
    }
    Ok(any)
}

/// The body of every tet and of every vertex, as [`crate::Bodies`] takes them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BodyIds {
    /// Body of each tet.
    pub tet_body: Vec<u32>,
    /// Body of each vertex; [`NO_BODY`] for a vertex in no tet.
    pub vertex_body: Vec<u32>,
}

/// Body ids that are neither one per tet nor one per vertex.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BodyIdCount {
    /// Number of tets.
    pub tets: usize,
    /// Number of vertices.
    pub vertices: usize,
    /// Number of ids given.
    pub got: usize,
}

impl fmt::Display for BodyIdCount {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "body_ids must have one entry per tet ({}) or per position ({}), got {}",
            self.tets, self.vertices, self.got
        )
    }
}

impl std::error::Error for BodyIdCount {}

/// Reads `ids` as one body id per tet of `tets` or one per vertex (of `vertex_count`). One
/// per tet wins when there are as many tets as vertices; with it, a vertex takes the body of
/// the first tet that uses it; with one per vertex, a tet takes the body of its first vertex.
/// A vertex in no tet belongs to no body ([`NO_BODY`]: ignored). Every tet index must be
/// below `vertex_count`.
///
/// ```
/// use hooke_collide::{attach::body_ids, NO_BODY};
/// let ids = body_ids(&[[0, 1, 2, 3]], 5, vec![7]).unwrap();
/// assert_eq!(ids.tet_body, vec![7]);
/// assert_eq!(ids.vertex_body, vec![7, 7, 7, 7, NO_BODY]);
/// assert!(body_ids(&[[0, 1, 2, 3]], 5, vec![1, 2]).is_err());
/// ```
pub fn body_ids(tets: &[[u32; 4]], vertex_count: usize, ids: Vec<u32>) -> Result<BodyIds, BodyIdCount> {
    let n = vertex_count;
    let (tet_body, mut vertex_body) = if ids.len() == tets.len() {
        let mut vb = vec![NO_BODY; n];
        for (t, &b) in tets.iter().zip(&ids) {
            for &k in t {
                if vb[k as usize] == NO_BODY {
                    vb[k as usize] = b;
                }
            }
        }
        (ids, vb)
    } else if ids.len() == n {
        let tb = tets.iter().map(|t| ids[t[0] as usize]).collect();
        (tb, ids)
    } else {
        return Err(BodyIdCount { tets: tets.len(), vertices: n, got: ids.len() });
    };
    let mut used = vec![false; n];
    for t in tets {
        for &k in t {
            used[k as usize] = true;
        }
    }
    for (vb, &u) in vertex_body.iter_mut().zip(&used) {
        if !u {
            *vb = NO_BODY;
        }
    }
    Ok(BodyIds { tet_body, vertex_body })
}
