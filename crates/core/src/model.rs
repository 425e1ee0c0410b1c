//! The model: everything a step never changes (masses, springs, obstacles, constraints),
//! validated once by [`ModelBuilder::build`]. Plain data: no force or integrator code here.

use nalgebra::Vector3;

use crate::error::{Error, Result, finite3, non_negative};
use crate::state::State;

/// How a spring's force depends on its length `L` and rest length `l0`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SpringLaw {
    /// Hooke's law: `|f| = ks (L - l0)`, energy `ks (L - l0)^2 / 2`.
    #[default]
    Linear,
    /// Strain law: `|f| = ks (L - l0) / l0`, energy `ks (L - l0)^2 / (2 l0)`; needs `l0 > 0`.
    Strain,
}

impl SpringLaw {
    /// Parses "linear" or "strain".
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "linear" | "hooke" => Ok(Self::Linear),
            "strain" => Ok(Self::Strain),
            _ => {
                Err(Error::UnknownName { what: "spring law", name: name.into(), expected: "linear, strain" })
            }
        }
    }

    /// The name accepted by [`SpringLaw::from_name`].
    pub fn name(self) -> &'static str {
        match self {
            Self::Linear => "linear",
            Self::Strain => "strain",
        }
    }

    /// The stiffness that multiplies `(L - l0)` under this law [N/m].
    #[inline]
    pub fn effective_stiffness(self, stiffness: f64, rest_length: f64) -> f64 {
        match self {
            Self::Linear => stiffness,
            Self::Strain => stiffness / rest_length,
        }
    }
}

/// Springs with dampers, as parallel arrays (one entry per spring).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Springs {
    /// End particles `(i, j)`, distinct.
    pub ends: Vec<[u32; 2]>,
    /// Rest length `l0` [m].
    pub rest_length: Vec<f64>,
    /// Stiffness `ks` [N/m] (linear law) or [N] (strain law).
    pub stiffness: Vec<f64>,
    /// Damping coefficient `kd` [N s/m] of the damper along the spring.
    pub damping: Vec<f64>,
}

impl Springs {
    /// Number of springs.
    pub fn len(&self) -> usize {
        self.ends.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }
}

/// A zero-length spring (with damper) that ties a particle to a fixed point in space,
/// e.g. cloth anchored to its rest pose (seed part 11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Anchor {
    /// The anchored particle.
    pub particle: u32,
    /// The point it is tied to [m].
    pub target: Vector3<f64>,
    /// Stiffness [N/m].
    pub stiffness: f64,
    /// Damping [N s/m].
    pub damping: f64,
}

/// A half-space obstacle `{ x : (x - point) . normal < 0 }` is solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// A point on the plane [m].
    pub point: Vector3<f64>,
    /// Unit normal pointing out of the solid.
    pub normal: Vector3<f64>,
}

/// A solid ball obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    /// Centre [m].
    pub center: Vector3<f64>,
    /// Radius [m].
    pub radius: f64,
}

/// The geometry of an obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A half-space.
    Plane(Plane),
    /// A ball.
    Sphere(Sphere),
}

/// A static obstacle that pushes penetrating particles out with a penalty force
/// `f = (k d - c v_n) n`, clamped so it never pulls, plus optional regularised Coulomb friction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    /// The solid region.
    pub shape: Shape,
    /// Penalty stiffness `k` [N/m].
    pub stiffness: f64,
    /// Normal damping `c` [N s/m].
    pub damping: f64,
    /// Coulomb friction coefficient `mu` (0: frictionless).
    pub friction: f64,
}

/// How a distance constraint restricts `|x_i - x_j|`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DistanceKind {
    /// `|x_i - x_j| = length` (a rigid rod).
    Equal,
    /// `|x_i - x_j| <= length` (an inextensible string: never pushes).
    Max,
}

impl DistanceKind {
    /// Parses "equal" or "max".
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "equal" => Ok(Self::Equal),
            "max" => Ok(Self::Max),
            _ => {
                Err(Error::UnknownName { what: "constraint kind", name: name.into(), expected: "equal, max" })
            }
        }
    }
}

/// A distance constraint between two particles, projected after each Verlet step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DistanceConstraint {
    /// The two particles.
    pub ends: [u32; 2],
    /// The target (or maximum) distance [m].
    pub length: f64,
    /// Equality or upper bound.
    pub kind: DistanceKind,
}

/// A group of particles made by one builder call (a cloth, a rope, a soft body), with its
/// surface if any.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Body {
    /// The body's particles, in the body's own order.
    pub particles: Vec<u32>,
    /// Triangles, outward by the right-hand rule. Without an embedding they index `particles`
    /// (local indices); with one they index the embedded surface's vertices.
    pub surface_triangles: Vec<[u32; 3]>,
    /// A soft body's tets, indexing `particles` (local indices), positively oriented.
    pub tets: Vec<[u32; 4]>,
    /// A detailed surface anchored in the tets by barycentric weights (its weights refer to
    /// local particle indices).
    pub embedding: Option<crate::mesh::Embedding>,
}

impl Body {
    /// The surface's vertices for the model's particle positions `x`: through the embedding
    /// when there is one, else the body's particles in local order.
    pub fn surface_vertices(&self, x: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        let local: Vec<Vector3<f64>> = self.particles.iter().map(|&p| x[p as usize]).collect();
        match &self.embedding {
            Some(e) => e.apply_unchecked(&local),
            None => local,
        }
    }

    /// Number of surface vertices ([`Body::surface_vertices`] rows).
    pub fn surface_vertex_count(&self) -> usize {
        self.embedding.as_ref().map_or(self.particles.len(), |e| e.tet_indices.len())
    }
}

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

/// Builds a [`Model`] particle by particle; [`ModelBuilder::build`] validates everything.
///
/// ```
/// use hooke_core::{ModelBuilder, Simulation, IntegratorConfig};
/// let mut b = ModelBuilder::new();
/// let a = b.add_particle([0.0, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
/// let c = b.add_particle([1.0, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
/// b.add_spring(a, c, 100.0, 0.0, None).unwrap();
/// let model = b.build().unwrap();
/// assert_eq!(model.spring_count(), 1);
/// ```
#[derive(Debug, Clone)]
pub struct ModelBuilder {
    positions: Vec<Vector3<f64>>,
    velocities: Vec<Vector3<f64>>,
    masses: Vec<f64>,
    fixed: Vec<bool>,
    springs: Springs,
    law: SpringLaw,
    anchors: Vec<Anchor>,
    gravity: Vector3<f64>,
    obstacles: Vec<Obstacle>,
    constraints: Vec<DistanceConstraint>,
    bodies: Vec<Body>,
    collisions: Option<CollisionSettings>,
    obstacle_meshes: Vec<ObstacleMesh>,
}

/// Collisions between (and within) soft bodies, to be handled by hooke-collide: plain settings
/// that core stores and validates; the bindings compose the contact force from them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CollisionSettings {
    /// Penalty stiffness `k_c` of a contact [N/m]: force `k_c d` at penetration depth `d`.
    pub stiffness: f64,
    /// Damping of a contact along its direction [N s/m].
    pub damping: f64,
    /// Also detect a body's vertices inside its own tets (not those of the tet itself).
    pub self_collisions: bool,
    /// Cell size of the spatial hash [m]; `None`: the average tet edge length.
    pub cell_size: Option<f64>,
    /// Coulomb friction coefficient `mu` between bodies (regularised as the obstacles'
    /// friction is: [`crate::forces::obstacle::FRICTION_EPS`]); 0: frictionless. Without it a
    /// resting stack of bodies is only neutrally stable and drifts sideways.
    pub friction: f64,
}

impl Default for CollisionSettings {
    /// The defaults of `enable_collisions`: `k_c = 1e4`, `c_c = 10`, self-collisions on, the
    /// cell size from the meshes, and friction 0.5 (the common default of game engines), so
    /// that bodies dropped on each other come to rest in a stack.
    fn default() -> Self {
        Self { stiffness: 1e4, damping: 10.0, self_collisions: true, cell_size: None, friction: 0.5 }
    }
}

/// A static closed triangle mesh obstacle, pushing particles out by a penalty force.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleMesh {
    /// The surface (closed, outward).
    pub surface: crate::mesh::TriMesh,
    /// Penalty stiffness [N/m].
    pub stiffness: f64,
    /// Damping along the normal [N s/m].
    pub damping: f64,
}

impl Default for ModelBuilder {
    fn default() -> Self {
        Self::new()
    }
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl ModelBuilder {
    /// Makes room for `particles`, `springs` and `anchors` more, fallibly: a request larger
    /// than the machine can hold (counting the copy that [`Self::build`] makes and the state a
    /// simulation keeps) is [`Error::OutOfMemory`] naming `what`, before anything is added.
    pub fn reserve(
        &mut self,
        particles: usize,
        springs: usize,
        anchors: usize,
        what: impl Fn() -> String,
    ) -> Result<()> {
        use crate::memory;
        let per_particle = 2 * std::mem::size_of::<Vector3<f64>>() + 8 + 1 + 4; // x, v, mass, fixed, body index
        let per_spring = 8 + 3 * 8; // ends, rest length, stiffness, damping
        let bytes = particles as u128 * per_particle as u128
            + springs as u128 * per_spring as u128
            + anchors as u128 * std::mem::size_of::<Anchor>() as u128;
        // the builder's arrays, the model's copy, and a simulation's state and force buffers
        memory::check(3 * bytes, &what)?;
        memory::reserve(&mut self.positions, particles, &what)?;
        memory::reserve(&mut self.velocities, particles, &what)?;
        memory::reserve(&mut self.masses, particles, &what)?;
        memory::reserve(&mut self.fixed, particles, &what)?;
        memory::reserve(&mut self.springs.ends, springs, &what)?;
        memory::reserve(&mut self.springs.rest_length, springs, &what)?;
        memory::reserve(&mut self.springs.stiffness, springs, &what)?;
        memory::reserve(&mut self.springs.damping, springs, &what)?;
        memory::reserve(&mut self.anchors, anchors, &what)?;
        Ok(())
    }

    /// An empty model with gravity (0, -9.81, 0) and the linear spring law.
    pub fn new() -> Self {
        Self {
            positions: Vec::new(),
            velocities: Vec::new(),
            masses: Vec::new(),
            fixed: Vec::new(),
            springs: Springs::default(),
            law: SpringLaw::Linear,
            anchors: Vec::new(),
            gravity: Vector3::new(0.0, -9.81, 0.0),
            obstacles: Vec::new(),
            constraints: Vec::new(),
            bodies: Vec::new(),
            collisions: None,
            obstacle_meshes: Vec::new(),
        }
    }

    /// Turns on collisions between the soft bodies (those with tets): penalty `stiffness`
    /// [N/m] and `damping` [N s/m] along the consistent penetration direction, and Coulomb
    /// `friction` against the contacts' relative sliding.
    pub fn enable_collisions(&mut self, settings: CollisionSettings) -> Result<()> {
        let bad = |name: &'static str, reason: String| Error::InvalidParameter { name, reason };
        crate::error::non_negative(settings.stiffness, "stiffness")
            .map_err(|r| bad("collision stiffness", r))?;
        crate::error::non_negative(settings.damping, "damping").map_err(|r| bad("collision damping", r))?;
        crate::error::non_negative(settings.friction, "friction")
            .map_err(|r| bad("collision friction", r))?;
        if let Some(h) = settings.cell_size
            && !(h.is_finite() && h > 0.0)
        {
            return Err(bad("cell_size", format!("must be finite and > 0, got {h}")));
        }
        self.collisions = Some(settings);
        Ok(())
    }

    /// Adds a static closed triangle mesh obstacle (penalty `stiffness` [N/m], `damping`
    /// [N s/m] along its normal); returns its index among the mesh obstacles.
    pub fn add_obstacle_mesh(
        &mut self,
        surface: crate::mesh::TriMesh,
        stiffness: f64,
        damping: f64,
    ) -> Result<usize> {
        let k = self.obstacle_meshes.len();
        let bad = |reason: String| Error::InvalidObstacle {
            obstacle: k,
            reason: format!("mesh obstacle: {reason}"),
        };
        crate::error::non_negative(stiffness, "stiffness").map_err(bad)?;
        crate::error::non_negative(damping, "damping").map_err(bad)?;
        let open = surface.boundary_edge_count();
        if open > 0 {
            return Err(bad(format!(
                "the surface must be closed, but {open} edges belong to one triangle only"
            )));
        }
        if surface.signed_volume() <= 0.0 {
            return Err(bad(format!(
                "the surface must be oriented outward (right-hand rule), but it encloses a volume of {:.3e}",
                surface.signed_volume()
            )));
        }
        self.obstacle_meshes.push(ObstacleMesh { surface, stiffness, damping });
        Ok(k)
    }

    /// Sets gravity [m/s^2].
    pub fn with_gravity(mut self, gravity: [f64; 3]) -> Result<Self> {
        self.set_gravity(gravity)?;
        Ok(self)
    }

    /// Sets gravity [m/s^2].
    pub fn set_gravity(&mut self, gravity: [f64; 3]) -> Result<()> {
        let g = v3(gravity);
        finite3(&g, "gravity").map_err(|reason| Error::InvalidParameter { name: "gravity", reason })?;
        self.gravity = g;
        Ok(())
    }

    /// Sets the spring law of all springs.
    pub fn with_spring_law(mut self, law: SpringLaw) -> Self {
        self.law = law;
        self
    }

    /// Sets the spring law of all springs.
    pub fn set_spring_law(&mut self, law: SpringLaw) {
        self.law = law;
    }

    /// Number of particles so far.
    pub fn particle_count(&self) -> usize {
        self.masses.len()
    }

    /// Number of springs so far.
    pub fn spring_count(&self) -> usize {
        self.springs.len()
    }

    /// Current position of a particle [m], if it exists.
    pub fn position(&self, particle: usize) -> Option<Vector3<f64>> {
        self.positions.get(particle).copied()
    }

    /// Adds a particle; returns its index.
    pub fn add_particle(&mut self, position: [f64; 3], mass: f64, velocity: [f64; 3]) -> Result<usize> {
        let i = self.masses.len();
        let x = v3(position);
        let v = v3(velocity);
        let bad = |reason| Error::InvalidParticle { particle: i, reason };
        finite3(&x, "position").map_err(bad)?;
        finite3(&v, "velocity").map_err(bad)?;
        if !(mass.is_finite() && mass > 0.0) {
            return Err(bad(format!("mass must be finite and > 0, got {mass}")));
        }
        if i >= u32::MAX as usize {
            return Err(bad("too many particles (at most 2^32 - 1)".into()));
        }
        self.positions.push(x);
        self.velocities.push(v);
        self.masses.push(mass);
        self.fixed.push(false);
        Ok(i)
    }

    fn check_particle(&self, index: usize) -> Result<u32> {
        if index < self.masses.len() {
            Ok(index as u32)
        } else {
            Err(Error::IndexOutOfRange { what: "particle", index, len: self.masses.len() })
        }
    }

    /// Adds a spring with damper between particles `i` and `j`; `rest_length: None` takes
    /// their current distance. Returns the spring's index.
    pub fn add_spring(
        &mut self,
        i: usize,
        j: usize,
        stiffness: f64,
        damping: f64,
        rest_length: Option<f64>,
    ) -> Result<u32> {
        let s = self.springs.len();
        let bad = |reason| Error::InvalidSpring { spring: s, reason };
        let (a, b) = (self.check_particle(i)?, self.check_particle(j)?);
        if a == b {
            return Err(bad(format!("both ends are particle {i}; a spring needs two distinct particles")));
        }
        non_negative(stiffness, "stiffness").map_err(bad)?;
        non_negative(damping, "damping").map_err(bad)?;
        let rest = rest_length.unwrap_or_else(|| (self.positions[j] - self.positions[i]).norm());
        non_negative(rest, "rest length").map_err(bad)?;
        if self.law == SpringLaw::Strain && rest == 0.0 {
            return Err(bad("rest length must be > 0 under the strain law (it divides by l0)".into()));
        }
        self.springs.ends.push([a, b]);
        self.springs.rest_length.push(rest);
        self.springs.stiffness.push(stiffness);
        self.springs.damping.push(damping);
        Ok(s as u32)
    }

    /// Ties particle `i` to `target` (default: its current position) by a zero-length spring.
    pub fn add_anchor(
        &mut self,
        i: usize,
        target: Option<[f64; 3]>,
        stiffness: f64,
        damping: f64,
    ) -> Result<u32> {
        let a = self.anchors.len();
        let bad = |reason| Error::InvalidAnchor { anchor: a, reason };
        let p = self.check_particle(i)?;
        let target = target.map(v3).unwrap_or(self.positions[i]);
        finite3(&target, "target").map_err(bad)?;
        non_negative(stiffness, "stiffness").map_err(bad)?;
        non_negative(damping, "damping").map_err(bad)?;
        self.anchors.push(Anchor { particle: p, target, stiffness, damping });
        Ok(a as u32)
    }

    /// Pins a particle: it never moves (infinite mass, zero velocity).
    pub fn fix(&mut self, i: usize) -> Result<()> {
        let p = self.check_particle(i)? as usize;
        self.fixed[p] = true;
        Ok(())
    }

    /// Releases a pinned particle.
    pub fn unfix(&mut self, i: usize) -> Result<()> {
        let p = self.check_particle(i)? as usize;
        self.fixed[p] = false;
        Ok(())
    }

    /// Adds a distance constraint (`length: None` takes the current distance).
    pub fn add_distance_constraint(
        &mut self,
        i: usize,
        j: usize,
        length: Option<f64>,
        kind: DistanceKind,
    ) -> Result<u32> {
        let c = self.constraints.len();
        let bad = |reason| Error::InvalidConstraint { constraint: c, reason };
        let (a, b) = (self.check_particle(i)?, self.check_particle(j)?);
        if a == b {
            return Err(bad(format!(
                "both ends are particle {i}; a constraint needs two distinct particles"
            )));
        }
        let length = length.unwrap_or_else(|| (self.positions[j] - self.positions[i]).norm());
        non_negative(length, "length").map_err(bad)?;
        self.constraints.push(DistanceConstraint { ends: [a, b], length, kind });
        Ok(c as u32)
    }

    fn add_obstacle(&mut self, shape: Shape, stiffness: f64, damping: f64, friction: f64) -> Result<u32> {
        let o = self.obstacles.len();
        let bad = |reason| Error::InvalidObstacle { obstacle: o, reason };
        non_negative(stiffness, "stiffness").map_err(bad)?;
        non_negative(damping, "damping").map_err(bad)?;
        non_negative(friction, "friction").map_err(bad)?;
        self.obstacles.push(Obstacle { shape, stiffness, damping, friction });
        Ok(o as u32)
    }

    /// Adds a half-space obstacle below the plane through `point` with outward `normal`.
    pub fn add_plane(
        &mut self,
        point: [f64; 3],
        normal: [f64; 3],
        stiffness: f64,
        damping: f64,
        friction: f64,
    ) -> Result<u32> {
        let o = self.obstacles.len();
        let bad = |reason| Error::InvalidObstacle { obstacle: o, reason };
        let (p, n) = (v3(point), v3(normal));
        finite3(&p, "point").map_err(bad)?;
        finite3(&n, "normal").map_err(bad)?;
        let len = n.norm();
        if len.is_nan() || len <= 1e-300 {
            return Err(bad("normal must be non-zero".into()));
        }
        self.add_obstacle(Shape::Plane(Plane { point: p, normal: n / len }), stiffness, damping, friction)
    }

    /// Adds a solid ball obstacle.
    pub fn add_sphere(
        &mut self,
        center: [f64; 3],
        radius: f64,
        stiffness: f64,
        damping: f64,
        friction: f64,
    ) -> Result<u32> {
        let o = self.obstacles.len();
        let bad = |reason| Error::InvalidObstacle { obstacle: o, reason };
        let c = v3(center);
        finite3(&c, "center").map_err(bad)?;
        if !(radius.is_finite() && radius > 0.0) {
            return Err(bad(format!("radius must be finite and > 0, got {radius}")));
        }
        self.add_obstacle(Shape::Sphere(Sphere { center: c, radius }), stiffness, damping, friction)
    }

    /// Records a body (used by the cloth and rope builders).
    pub fn add_body(&mut self, body: Body) -> Result<u32> {
        for &p in &body.particles {
            self.check_particle(p as usize)?;
        }
        let n = body.particles.len();
        let surface = body.surface_vertex_count();
        for (t, tri) in body.surface_triangles.iter().enumerate() {
            if tri.iter().any(|&k| k as usize >= surface) {
                return Err(Error::InvalidParameter {
                    name: "body surface",
                    reason: format!("triangle {t} indexes past the body's {surface} surface vertices"),
                });
            }
        }
        for (t, tet) in body.tets.iter().enumerate() {
            if tet.iter().any(|&k| k as usize >= n) {
                return Err(Error::InvalidParameter {
                    name: "body tets",
                    reason: format!("tet {t} indexes past the body's {n} particles"),
                });
            }
        }
        if let Some(e) = &body.embedding
            && e.vertex_count != n
        {
            return Err(Error::InvalidParameter {
                name: "body embedding",
                reason: format!("refers to {} tet-mesh vertices, the body has {n} particles", e.vertex_count),
            });
        }
        self.bodies.push(body);
        Ok((self.bodies.len() - 1) as u32)
    }

    /// Validates everything and returns the immutable model.
    pub fn build(&self) -> Result<Model> {
        let n = self.masses.len();
        for (i, &m) in self.masses.iter().enumerate() {
            if !(m.is_finite() && m > 0.0) {
                return Err(Error::InvalidParticle {
                    particle: i,
                    reason: format!("mass must be finite and > 0, got {m}"),
                });
            }
        }
        for (s, ends) in self.springs.ends.iter().enumerate() {
            let bad = |reason| Error::InvalidSpring { spring: s, reason };
            for &e in ends {
                if e as usize >= n {
                    return Err(Error::IndexOutOfRange { what: "particle", index: e as usize, len: n });
                }
            }
            if ends[0] == ends[1] {
                return Err(bad(format!("both ends are particle {}", ends[0])));
            }
            non_negative(self.springs.stiffness[s], "stiffness").map_err(bad)?;
            non_negative(self.springs.damping[s], "damping").map_err(bad)?;
            let rest = self.springs.rest_length[s];
            non_negative(rest, "rest length").map_err(bad)?;
            if self.law == SpringLaw::Strain && rest == 0.0 {
                return Err(bad("rest length must be > 0 under the strain law (it divides by l0)".into()));
            }
        }
        let inv_masses =
            self.masses.iter().zip(&self.fixed).map(|(&m, &f)| if f { 0.0 } else { 1.0 / m }).collect();
        let mut v = self.velocities.clone();
        for (vi, &f) in v.iter_mut().zip(&self.fixed) {
            if f {
                *vi = Vector3::zeros();
            }
        }
        Ok(Model {
            masses: self.masses.clone(),
            inv_masses,
            fixed: self.fixed.clone(),
            springs: self.springs.clone(),
            law: self.law,
            anchors: self.anchors.clone(),
            gravity: self.gravity,
            obstacles: self.obstacles.clone(),
            constraints: self.constraints.clone(),
            bodies: self.bodies.clone(),
            collisions: self.collisions,
            obstacle_meshes: self.obstacle_meshes.clone(),
            initial: State::new(self.positions.clone(), v),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two() -> ModelBuilder {
        let mut b = ModelBuilder::new();
        b.add_particle([0.0; 3], 1.0, [0.0; 3]).unwrap();
        b.add_particle([1.0, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
        b
    }

    #[test]
    fn rejects_bad_mass_naming_the_particle() {
        let mut b = two();
        let e = b.add_particle([0.0; 3], -1.0, [0.0; 3]).unwrap_err();
        assert_eq!(e.to_string(), "particle 2: mass must be finite and > 0, got -1");
        let e = b.add_particle([0.0; 3], f64::NAN, [0.0; 3]).unwrap_err();
        assert!(e.to_string().contains("mass must be finite"), "{e}");
        let e = b.add_particle([0.0, f64::INFINITY, 0.0], 1.0, [0.0; 3]).unwrap_err();
        assert!(e.to_string().starts_with("particle 2: position must be finite"), "{e}");
        let e = b.add_particle([0.0; 3], 1.0, [f64::NAN, 0.0, 0.0]).unwrap_err();
        assert!(e.to_string().starts_with("particle 2: velocity must be finite"), "{e}");
    }

    #[test]
    fn rejects_bad_springs_naming_the_spring() {
        let mut b = two();
        let e = b.add_spring(0, 5, 1.0, 0.0, None).unwrap_err();
        assert_eq!(e, Error::IndexOutOfRange { what: "particle", index: 5, len: 2 });
        assert_eq!(e.to_string(), "particle index 5 is out of range (there are 2)");
        let e = b.add_spring(1, 1, 1.0, 0.0, None).unwrap_err();
        assert!(e.to_string().starts_with("spring 0: both ends are particle 1"), "{e}");
        let e = b.add_spring(0, 1, -1.0, 0.0, None).unwrap_err();
        assert_eq!(e.to_string(), "spring 0: stiffness must be >= 0, got -1");
        let e = b.add_spring(0, 1, 1.0, -2.0, None).unwrap_err();
        assert_eq!(e.to_string(), "spring 0: damping must be >= 0, got -2");
        let e = b.add_spring(0, 1, 1.0, 0.0, Some(f64::NAN)).unwrap_err();
        assert_eq!(e.to_string(), "spring 0: rest length must be finite, got NaN");
        let e = b.add_spring(0, 1, 1.0, 0.0, Some(-0.5)).unwrap_err();
        assert_eq!(e.to_string(), "spring 0: rest length must be >= 0, got -0.5");
        b.set_spring_law(SpringLaw::Strain);
        let e = b.add_spring(0, 1, 1.0, 0.0, Some(0.0)).unwrap_err();
        assert!(e.to_string().contains("strain law"), "{e}");
        assert_eq!(b.add_spring(0, 1, 1.0, 0.0, None).unwrap(), 0);
        assert_eq!(b.build().unwrap().springs().rest_length, vec![1.0]);
    }

    #[test]
    fn rejects_bad_obstacles_constraints_and_names() {
        let mut b = two();
        let e = b.add_plane([0.0; 3], [0.0; 3], 1.0, 0.0, 0.0).unwrap_err();
        assert_eq!(e.to_string(), "obstacle 0: normal must be non-zero");
        let e = b.add_sphere([0.0; 3], 0.0, 1.0, 0.0, 0.0).unwrap_err();
        assert_eq!(e.to_string(), "obstacle 0: radius must be finite and > 0, got 0");
        let e = b.add_sphere([0.0; 3], 1.0, 1.0, 0.0, -0.1).unwrap_err();
        assert_eq!(e.to_string(), "obstacle 0: friction must be >= 0, got -0.1");
        let e = b.add_distance_constraint(0, 0, None, DistanceKind::Equal).unwrap_err();
        assert!(e.to_string().starts_with("constraint 0: both ends"), "{e}");
        let e = b.add_distance_constraint(0, 1, Some(-1.0), DistanceKind::Max).unwrap_err();
        assert_eq!(e.to_string(), "constraint 0: length must be >= 0, got -1");
        let e = b.fix(9).unwrap_err();
        assert_eq!(e.to_string(), "particle index 9 is out of range (there are 2)");
        let e = b.set_gravity([0.0, f64::NAN, 0.0]).unwrap_err();
        assert!(e.to_string().starts_with("invalid gravity: gravity must be finite"), "{e}");
        let e = SpringLaw::from_name("cubic").unwrap_err();
        assert_eq!(e.to_string(), "unknown spring law \"cubic\"; expected one of: linear, strain");
        let e = b.add_anchor(0, None, -1.0, 0.0).unwrap_err();
        assert_eq!(e.to_string(), "anchor 0: stiffness must be >= 0, got -1");
    }

    #[test]
    fn fixed_particles_get_zero_inverse_mass_and_velocity() {
        let mut b = ModelBuilder::new();
        b.add_particle([0.0; 3], 2.0, [1.0, 2.0, 3.0]).unwrap();
        b.add_particle([1.0, 0.0, 0.0], 4.0, [1.0, 0.0, 0.0]).unwrap();
        b.fix(0).unwrap();
        let m = b.build().unwrap();
        assert_eq!(m.inv_masses(), &[0.0, 0.25]);
        assert_eq!(m.initial_state().v[0], Vector3::zeros());
        assert_eq!(m.initial_state().v[1], Vector3::new(1.0, 0.0, 0.0));
    }
}
