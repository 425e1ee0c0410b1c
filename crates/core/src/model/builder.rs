//! The builder's per-element insertions: particles, springs, anchors, pins, distance
//! constraints, obstacles, mesh obstacles, bodies and the global settings (gravity, spring law,
//! collisions). Each call checks its arguments before it changes anything, so a failing call
//! leaves the builder as it was; the batch forms are in [`super::batch`].

use nalgebra::Vector3;

use super::{
    Anchor, Body, CollisionSettings, DistanceConstraint, DistanceKind, Obstacle, ObstacleMesh, Plane, Shape,
    Sphere, SpringLaw, Springs,
};
use crate::error::{Error, Result, finite3, non_negative};

/// Builds a [`super::Model`] particle by particle; [`ModelBuilder::build`] validates everything.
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
#[derive(Debug, Clone, PartialEq)]
pub struct ModelBuilder {
    pub(super) positions: Vec<Vector3<f64>>,
    pub(super) velocities: Vec<Vector3<f64>>,
    pub(super) masses: Vec<f64>,
    pub(super) fixed: Vec<bool>,
    pub(super) springs: Springs,
    pub(super) law: SpringLaw,
    pub(super) anchors: Vec<Anchor>,
    pub(super) gravity: Vector3<f64>,
    pub(super) obstacles: Vec<Obstacle>,
    pub(super) constraints: Vec<DistanceConstraint>,
    pub(super) bodies: Vec<Body>,
    pub(super) collisions: Option<CollisionSettings>,
    pub(super) obstacle_meshes: Vec<ObstacleMesh>,
}

impl Default for ModelBuilder {
    fn default() -> Self {
        Self::new()
    }
}

pub(super) fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// Checks particle number `i` (its position `x`, `mass` and velocity `v`) without adding it.
pub(super) fn check_new_particle(i: usize, x: &Vector3<f64>, mass: f64, v: &Vector3<f64>) -> Result<()> {
    let bad = |reason| Error::InvalidParticle { particle: i, reason };
    finite3(x, "position").map_err(bad)?;
    finite3(v, "velocity").map_err(bad)?;
    if !(mass.is_finite() && mass > 0.0) {
        return Err(bad(format!("mass must be finite and > 0, got {mass}")));
    }
    // below that (subnormals included) 1/mass and force/mass overflow to infinity
    if mass < 1e-300 {
        return Err(bad(format!("mass must be >= 1e-300 (1/mass overflows below), got {mass:e}")));
    }
    if i >= u32::MAX as usize {
        return Err(bad("too many particles (at most 2^32 - 1)".into()));
    }
    Ok(())
}

/// A checked spring, ready to append.
#[derive(Debug, Clone, Copy)]
pub(super) struct NewSpring {
    ends: [u32; 2],
    rest: f64,
    stiffness: f64,
    damping: f64,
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
        settings.validate()?;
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
        let (x, v) = (v3(position), v3(velocity));
        check_new_particle(i, &x, mass, &v)?;
        self.push_particle(x, mass, v);
        Ok(i)
    }

    /// Appends a particle that [`check_new_particle`] accepted.
    pub(super) fn push_particle(&mut self, x: Vector3<f64>, mass: f64, v: Vector3<f64>) {
        self.positions.push(x);
        self.velocities.push(v);
        self.masses.push(mass);
        self.fixed.push(false);
    }

    pub(super) fn check_particle(&self, index: usize) -> Result<u32> {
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
        let spring = self.check_spring(s, i, j, stiffness, damping, rest_length)?;
        self.push_spring(spring);
        Ok(s as u32)
    }

    /// Checks spring number `s` between particles `i` and `j` without adding it; returns it
    /// with its rest length resolved (`None`: the particles' current distance).
    pub(super) fn check_spring(
        &self,
        s: usize,
        i: usize,
        j: usize,
        stiffness: f64,
        damping: f64,
        rest_length: Option<f64>,
    ) -> Result<NewSpring> {
        let bad = |reason| Error::InvalidSpring { spring: s, reason };
        let (a, b) = (self.check_particle(i)?, self.check_particle(j)?);
        if a == b {
            return Err(bad(format!("both ends are particle {i}; a spring needs two distinct particles")));
        }
        non_negative(stiffness, "stiffness").map_err(bad)?;
        non_negative(damping, "damping").map_err(bad)?;
        let rest = rest_length.unwrap_or_else(|| (self.positions[j] - self.positions[i]).norm());
        if rest_length.is_none() && rest.is_infinite() {
            return Err(bad(format!(
                "the rest length (the particles' current distance) overflows: particles {i} and {j} are \
                 too far apart (positions [{:e}, {:e}, {:e}] and [{:e}, {:e}, {:e}] m)",
                self.positions[i].x,
                self.positions[i].y,
                self.positions[i].z,
                self.positions[j].x,
                self.positions[j].y,
                self.positions[j].z
            )));
        }
        non_negative(rest, "rest length").map_err(bad)?;
        if self.law == SpringLaw::Strain && rest == 0.0 {
            return Err(bad("rest length must be > 0 under the strain law (it divides by l0)".into()));
        }
        Ok(NewSpring { ends: [a, b], rest, stiffness, damping })
    }

    /// Appends a spring that [`Self::check_spring`] accepted.
    pub(super) fn push_spring(&mut self, s: NewSpring) {
        self.springs.ends.push(s.ends);
        self.springs.rest_length.push(s.rest);
        self.springs.stiffness.push(s.stiffness);
        self.springs.damping.push(s.damping);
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
}
