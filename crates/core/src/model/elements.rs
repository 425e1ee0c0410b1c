//! The plain elements a [`super::Model`] is made of: the spring law and the springs' parallel
//! arrays (seed parts 2 and 3), anchors to a rest position (seed part 11), obstacles and their
//! shapes and distance constraints (seed part 6), and the settings of body collisions (seed
//! parts 12 and 13) and mesh obstacles that hooke-collide turns into forces. Data only: no
//! force code here.

use nalgebra::Vector3;

use crate::error::{Error, Result};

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

impl CollisionSettings {
    /// Checks the settings: stiffness, damping and friction >= 0, a cell size (when given)
    /// finite and > 0. What [`super::ModelBuilder::enable_collisions`] checks.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &'static str, reason: String| Error::InvalidParameter { name, reason };
        crate::error::non_negative(self.stiffness, "stiffness").map_err(|r| bad("collision stiffness", r))?;
        crate::error::non_negative(self.damping, "damping").map_err(|r| bad("collision damping", r))?;
        crate::error::non_negative(self.friction, "friction").map_err(|r| bad("collision friction", r))?;
        if let Some(h) = self.cell_size
            && !(h.is_finite() && h > 0.0)
        {
            return Err(bad("cell_size", format!("must be finite and > 0, got {h}")));
        }
        Ok(())
    }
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
