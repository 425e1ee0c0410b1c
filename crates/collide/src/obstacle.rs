//! Static obstacles: a plane, a sphere, a box (with a pose) and a closed triangle mesh, as
//! penalty forces ([`StaticObstacles`], a [`hooke_core::ExternalForce`]) and as projections
//! for position Verlet ([`Obstacle::project`]).
//!
//! Every obstacle gives a signed distance `sd(x)` (negative inside) and the outward unit
//! normal `n` of the nearest surface point ([`Obstacle::signed_distance`]). Boxes and meshes
//! are parry shapes (`Cuboid`, and `TriMesh` with `TriMeshFlags::ORIENTED`, without which
//! parry cannot tell inside from outside); plane and sphere are closed-form.
//!
//! The penalty on a particle inside (`sd < 0`) is `f = k (-sd) n - c (v . n) n`, with energy
//! `0.5 k sd^2` and diagonal Jacobian blocks `-k n n^T` and `-c n n^T`. The latter are exact
//! for the plane and for a point nearest a face of a box or mesh; near curved parts they
//! leave out the curvature term, which would make `-K` indefinite.
//!
//! Mesh obstacles are checked to be closed and consistently oriented: every directed edge
//! `(a, b)` of a triangle appears exactly once, and its reverse `(b, a)` exactly once; and the
//! enclosed signed volume must be positive (outward normals, counter-clockwise seen from
//! outside).

use std::collections::HashMap;

use hooke_core::{ExternalForce, ExternalStats, Model};
use nalgebra::{Matrix3, Rotation3, Vector3};
use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{Cuboid, TriMesh, TriMeshFlags};
use rayon::prelude::*;

use crate::{Error, Result};

#[inline]
fn to_glam(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

#[inline]
fn to_na(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// A static obstacle: build it with [`Obstacle::plane`], [`Obstacle::sphere`],
/// [`Obstacle::cuboid`] or [`Obstacle::mesh`] (parry's shapes stay inside).
#[derive(Debug, Clone)]
pub struct Obstacle(Kind);

#[derive(Debug, Clone)]
enum Kind {
    /// The half space below a plane: `n . (x - point) < 0` is inside.
    Plane { point: Vector3<f64>, normal: Vector3<f64> },
    /// A solid ball.
    Sphere { centre: Vector3<f64>, radius: f64 },
    /// A solid box with a pose (rotation from the box's frame to the world).
    Cuboid { centre: Vector3<f64>, rotation: Rotation3<f64>, shape: Cuboid },
    /// A solid bounded by a closed, outward-oriented triangle mesh.
    Mesh(Box<TriMesh>),
}

impl Obstacle {
    /// A plane through `point` with outward normal `normal` (normalised here).
    pub fn plane(point: Vector3<f64>, normal: Vector3<f64>) -> Result<Self> {
        finite(&point, "plane point")?;
        let n =
            normal.try_normalize(1e-300).filter(|n| n.iter().all(|c| c.is_finite())).ok_or_else(|| {
                Error::InvalidParameter {
                    name: "plane normal",
                    reason: format!("must be finite and non-zero, got {normal:?}"),
                }
            })?;
        Ok(Self(Kind::Plane { point, normal: n }))
    }

    /// A ball of radius `radius > 0` around `centre`.
    pub fn sphere(centre: Vector3<f64>, radius: f64) -> Result<Self> {
        finite(&centre, "sphere centre")?;
        positive(radius, "sphere radius")?;
        Ok(Self(Kind::Sphere { centre, radius }))
    }

    /// A box with the given centre, half extents (each `> 0`) and rotation.
    ///
    /// ```
    /// use hooke_collide::Obstacle;
    /// use nalgebra::{Rotation3, Vector3};
    /// let b = Obstacle::cuboid(Vector3::zeros(), Vector3::new(1.0, 2.0, 3.0), Rotation3::identity()).unwrap();
    /// let (sd, n) = b.signed_distance(&Vector3::new(0.0, 2.5, 0.0));
    /// assert!((sd - 0.5).abs() < 1e-15 && n == Vector3::y());
    /// ```
    pub fn cuboid(
        centre: Vector3<f64>,
        half_extents: Vector3<f64>,
        rotation: Rotation3<f64>,
    ) -> Result<Self> {
        finite(&centre, "box centre")?;
        for k in 0..3 {
            positive(half_extents[k], "box half extent")?;
        }
        Ok(Self(Kind::Cuboid { centre, rotation, shape: Cuboid::new(to_glam(&half_extents)) }))
    }

    /// A closed triangle mesh, counter-clockwise seen from outside (checked: see the module
    /// docs).
    pub fn mesh(vertices: &[Vector3<f64>], triangles: &[[u32; 3]]) -> Result<Self> {
        let bad = |reason: String| Error::InvalidMesh { reason };
        if triangles.is_empty() {
            return Err(bad("has no triangles".into()));
        }
        if let Some(v) = vertices.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(bad(format!("vertex {v} is not finite")));
        }
        let mut directed: HashMap<(u32, u32), usize> = HashMap::with_capacity(3 * triangles.len());
        let mut volume = 0.0;
        for (t, tri) in triangles.iter().enumerate() {
            for &v in tri {
                if v as usize >= vertices.len() {
                    return Err(bad(format!(
                        "triangle {t}: vertex {v} is out of range (there are {})",
                        vertices.len()
                    )));
                }
            }
            if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                return Err(bad(format!("triangle {t} repeats a vertex: {tri:?}")));
            }
            let [a, b, c] = tri.map(|v| vertices[v as usize]);
            volume += a.dot(&b.cross(&c)) / 6.0;
            for k in 0..3 {
                let e = (tri[k], tri[(k + 1) % 3]);
                if let Some(other) = directed.insert(e, t) {
                    return Err(bad(format!(
                        "edge ({}, {}) has the same direction in triangles {other} and {t}: the orientation is inconsistent or the surface is not manifold",
                        e.0, e.1
                    )));
                }
            }
        }
        let mut open: Vec<(u32, u32)> =
            directed.keys().filter(|&&(a, b)| !directed.contains_key(&(b, a))).copied().collect();
        if !open.is_empty() {
            open.sort_unstable();
            let (a, b) = open[0];
            return Err(bad(format!(
                "edge ({a}, {b}) of triangle {} has no opposite edge ({b}, {a}): the surface is not closed ({} such edges)",
                directed[&(a, b)],
                open.len()
            )));
        }
        if volume.is_nan() || volume <= 0.0 {
            return Err(bad(format!(
                "encloses a signed volume of {volume:e}: the triangles must be counter-clockwise seen from outside"
            )));
        }
        let mesh = TriMesh::with_flags(
            vertices.iter().map(to_glam).collect(),
            triangles.to_vec(),
            TriMeshFlags::ORIENTED,
        )
        .map_err(|e| bad(format!("parry refused it: {e:?}")))?;
        Ok(Self(Kind::Mesh(Box::new(mesh))))
    }

    /// Signed distance \[m\] of `x` to the surface (negative inside) and the outward unit
    /// normal at the nearest surface point.
    ///
    /// ```
    /// use hooke_collide::Obstacle;
    /// use nalgebra::Vector3;
    /// let s = Obstacle::sphere(Vector3::zeros(), 2.0).unwrap();
    /// let (sd, n) = s.signed_distance(&Vector3::new(0.0, 0.0, 1.5));
    /// assert_eq!((sd, n), (-0.5, Vector3::z()));
    /// ```
    pub fn signed_distance(&self, x: &Vector3<f64>) -> (f64, Vector3<f64>) {
        match &self.0 {
            Kind::Plane { point, normal } => (normal.dot(&(x - point)), *normal),
            Kind::Sphere { centre, radius } => {
                let d = x - centre;
                let len = d.norm();
                let n = if len > 0.0 { d / len } else { Vector3::y() };
                (len - radius, n)
            }
            Kind::Cuboid { centre, rotation, shape } => {
                let local = rotation.inverse() * (x - centre);
                let proj = shape.project_local_point(to_glam(&local), false);
                let diff = local - to_na(proj.point);
                let dist = diff.norm();
                let n = if dist > 1e-12 * shape.half_extents.max_element() {
                    if proj.is_inside { -diff / dist } else { diff / dist }
                } else {
                    // on the surface: the face the point is closest to
                    let h = to_na(shape.half_extents);
                    let k = (0..3)
                        .max_by(|&a, &b| (local[a].abs() / h[a]).total_cmp(&(local[b].abs() / h[b])))
                        .unwrap_or(0);
                    let mut n = Vector3::zeros();
                    n[k] = local[k].signum();
                    n
                };
                (if proj.is_inside { -dist } else { dist }, rotation * n)
            }
            Kind::Mesh(mesh) => {
                let proj = mesh.project_local_point(to_glam(x), false);
                let diff = x - to_na(proj.point);
                let dist = diff.norm();
                let n = if dist > 1e-12 * (1.0 + x.norm()) {
                    if proj.is_inside { -diff / dist } else { diff / dist }
                } else {
                    let tri = mesh.triangle(proj.subshape);
                    to_na((tri.b - tri.a).cross(tri.c - tri.a)).normalize()
                };
                (if proj.is_inside { -dist } else { dist }, n)
            }
        }
    }

    /// What kind of obstacle this is: "plane", "sphere", "box" or "mesh".
    pub fn kind(&self) -> &'static str {
        match self.0 {
            Kind::Plane { .. } => "plane",
            Kind::Sphere { .. } => "sphere",
            Kind::Cuboid { .. } => "box",
            Kind::Mesh(_) => "mesh",
        }
    }

    /// `x` moved onto the surface along the normal if it is inside; `x` otherwise.
    pub fn project(&self, x: &Vector3<f64>) -> Vector3<f64> {
        let (sd, n) = self.signed_distance(x);
        if sd < 0.0 { x - n * sd } else { *x }
    }
}

fn finite(v: &Vector3<f64>, name: &'static str) -> Result<()> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(Error::InvalidParameter { name, reason: format!("must be finite, got {v:?}") })
    }
}

fn positive(v: f64, name: &'static str) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter { name, reason: format!("must be finite and > 0, got {v}") })
    }
}

/// The penalty force of one obstacle on a particle at `x` moving at `v` \[N\]:
/// `k (-sd) n - c (v . n) n` while inside, zero outside.
#[inline]
pub fn obstacle_force(o: &Obstacle, k: f64, c: f64, x: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    let (sd, n) = o.signed_distance(x);
    if sd < 0.0 { n * (-k * sd - c * v.dot(&n)) } else { Vector3::zeros() }
}

/// Static obstacles sharing one penalty stiffness and damping, as an external force.
#[derive(Debug, Clone)]
pub struct StaticObstacles {
    /// The obstacles.
    pub obstacles: Vec<Obstacle>,
    stiffness: f64,
    damping: f64,
    stats: ExternalStats,
    /// From the last `begin_step_ahead` (implicit Euler's), particle by particle: (obstacle,
    /// normal there) for each obstacle the particle is outside at the step's start and the step
    /// heads into. Those give the penalty's spring and damper in the Jacobian diagonals from
    /// the step's start while still outside (see [`hooke_core::ExternalForce::begin_step_ahead`]).
    ahead: Vec<(u32, Vector3<f64>)>,
    /// Where each particle's entries in `ahead` start (empty without a lookahead).
    ahead_start: Vec<u32>,
}

impl StaticObstacles {
    /// Obstacles with penalty stiffness `k` \[N/m\] and damping `c` \[N s/m\] (finite, `>= 0`).
    ///
    /// ```
    /// use hooke_collide::{Obstacle, StaticObstacles};
    /// use nalgebra::Vector3;
    /// let floor = Obstacle::plane(Vector3::zeros(), Vector3::y()).unwrap();
    /// let mut o = StaticObstacles::try_new(vec![floor], 1e3, 0.0).unwrap();
    /// let mut x = [Vector3::new(0.3, -0.01, 0.0)];
    /// o.project(&mut x);
    /// assert_eq!(x[0], Vector3::new(0.3, 0.0, 0.0));
    /// ```
    pub fn try_new(obstacles: Vec<Obstacle>, k: f64, c: f64) -> Result<Self> {
        for (name, v) in [("obstacle stiffness", k), ("obstacle damping", c)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::InvalidParameter {
                    name,
                    reason: format!("must be finite and >= 0, got {v}"),
                });
            }
        }
        Ok(Self {
            obstacles,
            stiffness: k,
            damping: c,
            stats: ExternalStats::default(),
            ahead: Vec::new(),
            ahead_start: Vec::new(),
        })
    }

    /// Moves every particle inside an obstacle onto its surface (obstacles in order).
    pub fn project(&self, x: &mut [Vector3<f64>]) {
        x.par_iter_mut().with_min_len(1024).for_each(|p| {
            for o in &self.obstacles {
                *p = o.project(p);
            }
        });
    }
}

/// The obstacles one particle heads into: (obstacle, normal where it heads).
type Heads = Vec<(u32, Vector3<f64>)>;

impl StaticObstacles {
    /// Counts the particles inside obstacles at `x` and, with `heading`, lists per particle
    /// the obstacles it is outside of there but heads into (`ahead`), in one pass.
    fn refresh(&mut self, x: &[Vector3<f64>], heading: Option<&[Vector3<f64>]>) {
        let start = std::time::Instant::now();
        let obstacles = &self.obstacles;
        let per_particle: Vec<(u32, Heads)> = x
            .par_iter()
            .enumerate()
            .with_min_len(1024)
            .map(|(p, x)| {
                let mut inside = 0;
                let mut heads = Vec::new();
                for (k, o) in obstacles.iter().enumerate() {
                    if o.signed_distance(x).0 < 0.0 {
                        inside += 1;
                    } else if let Some(h) = heading {
                        let (sd, n) = o.signed_distance(&h[p]);
                        if sd < 0.0 {
                            heads.push((k as u32, n));
                        }
                    }
                }
                (inside, heads)
            })
            .collect();
        self.ahead.clear();
        self.ahead_start.clear();
        let mut contacts = 0;
        if heading.is_some() {
            self.ahead_start.push(0);
        }
        for (inside, heads) in per_particle {
            contacts += inside;
            if heading.is_some() {
                self.ahead.extend(heads);
                self.ahead_start.push(self.ahead.len() as u32);
            }
        }
        self.stats = ExternalStats { contacts, seconds: start.elapsed().as_secs_f64() };
    }
}

impl ExternalForce for StaticObstacles {
    fn begin_step(
        &mut self,
        _model: &Model,
        x: &[Vector3<f64>],
        _v: &[Vector3<f64>],
    ) -> hooke_core::Result<()> {
        self.refresh(x, None);
        Ok(())
    }

    fn begin_step_ahead(
        &mut self,
        _model: &Model,
        x: &[Vector3<f64>],
        _v: &[Vector3<f64>],
        heading: &[Vector3<f64>],
    ) -> hooke_core::Result<()> {
        self.refresh(x, (heading.len() == x.len()).then_some(heading));
        Ok(())
    }

    fn add_forces(&self, x: &[Vector3<f64>], v: &[Vector3<f64>], f: &mut [Vector3<f64>]) {
        let (k, c) = (self.stiffness, self.damping);
        f.par_iter_mut().zip(x.par_iter().zip(v.par_iter())).with_min_len(1024).for_each(|(f, (x, v))| {
            for o in &self.obstacles {
                *f += obstacle_force(o, k, c, x, v);
            }
        });
    }

    fn add_jacobian_diagonals(
        &self,
        x: &[Vector3<f64>],
        _v: &[Vector3<f64>],
        kd: &mut [Matrix3<f64>],
        dd: &mut [Matrix3<f64>],
    ) {
        let (k, c) = (self.stiffness, self.damping);
        let (ahead, start) = (&self.ahead, &self.ahead_start);
        kd.par_iter_mut().zip(dd.par_iter_mut()).zip(x.par_iter()).enumerate().with_min_len(1024).for_each(
            |(p, ((kb, db), x))| {
                let heads =
                    if start.is_empty() { &[][..] } else { &ahead[start[p] as usize..start[p + 1] as usize] };
                for (i, o) in self.obstacles.iter().enumerate() {
                    let (sd, mut n) = o.signed_distance(x);
                    if sd >= 0.0 {
                        // outside: does the step head into it?
                        match heads.iter().find(|e| e.0 as usize == i) {
                            Some(e) => n = e.1,
                            None => continue,
                        }
                    }
                    let nn = n * n.transpose();
                    *kb -= nn * k;
                    *db -= nn * c;
                }
            },
        );
    }

    fn energy(&self, x: &[Vector3<f64>]) -> f64 {
        let k = self.stiffness;
        // fixed blocks summed in order: the same bits on any thread count
        let parts: Vec<f64> = x
            .par_chunks(4096)
            .map(|c| {
                c.iter()
                    .map(|p| {
                        self.obstacles
                            .iter()
                            .map(|o| 0.5 * k * o.signed_distance(p).0.min(0.0).powi(2))
                            .sum::<f64>()
                    })
                    .sum()
            })
            .collect();
        parts.iter().sum()
    }

    fn stats(&self) -> ExternalStats {
        self.stats
    }
    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}
