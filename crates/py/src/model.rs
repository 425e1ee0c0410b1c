//! `ModelBuilder`, `Model` and `Body`: conversions around hooke-core's builder.

use hooke_core as core;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyList;

use crate::convert::{index, index_rows, indices_to_numpy, rows3, scalar_or_n, to_numpy3, vec3};
use crate::error::IntoPyResult;

type F64Like<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;
type I64Like<'py> = crate::convert::Indices<'py>;

/// Builds a mass-spring model; `build()` validates it and returns an immutable `Model`.
///
/// >>> import hooke
/// >>> b = hooke.ModelBuilder(gravity=(0, -9.81, 0))
/// >>> a = b.add_particle((0, 1, 0), mass=1.0)
/// >>> c = b.add_particle((0, 0, 0), mass=1.0)
/// >>> b.add_spring(a, c, stiffness=100.0)
/// 0
/// >>> b.build().spring_count
/// 1
#[pyclass(module = "hooke._native")]
pub struct ModelBuilder {
    inner: core::ModelBuilder,
}

#[pymethods]
impl ModelBuilder {
    #[new]
    #[pyo3(signature = (gravity = None, spring_law = "linear"))]
    fn new(gravity: Option<F64Like<'_>>, spring_law: &str) -> PyResult<Self> {
        crate::error::guarded("ModelBuilder()", || {
            let mut inner = core::ModelBuilder::new();
            inner.set_spring_law(core::SpringLaw::from_name(spring_law).py()?);
            if let Some(g) = gravity {
                inner.set_gravity(vec3(&g, "gravity")?).py()?;
            }
            Ok(Self { inner })
        })
    }

    /// Number of particles added so far.
    #[getter]
    fn particle_count(&self) -> usize {
        self.inner.particle_count()
    }

    /// Number of springs added so far.
    #[getter]
    fn spring_count(&self) -> usize {
        self.inner.spring_count()
    }

    /// Adds one particle; returns its index.
    #[pyo3(signature = (position, mass = 1.0, velocity = None))]
    fn add_particle(
        &mut self,
        position: F64Like<'_>,
        mass: f64,
        velocity: Option<F64Like<'_>>,
    ) -> PyResult<usize> {
        crate::error::guarded("ModelBuilder.add_particle", || {
            let x = vec3(&position, "position")?;
            let v = match velocity {
                Some(v) => vec3(&v, "velocity")?,
                None => [0.0; 3],
            };
            self.inner.add_particle(x, mass, v).py()
        })
    }

    /// Adds particles at `positions` (N, 3); `masses` a scalar or (N,); returns their indices.
    #[pyo3(signature = (positions, masses = None, velocities = None))]
    fn add_particles<'py>(
        &mut self,
        py: Python<'py>,
        positions: F64Like<'py>,
        masses: Option<F64Like<'py>>,
        velocities: Option<F64Like<'py>>,
    ) -> PyResult<Bound<'py, PyArray1<i64>>> {
        crate::error::guarded("ModelBuilder.add_particles", || {
            let x = rows3(&positions, "positions")?;
            let n = x.len();
            let m = match masses {
                Some(m) => scalar_or_n(&m, n, "masses")?,
                None => vec![1.0; n],
            };
            let v = match velocities {
                Some(v) => {
                    let v = rows3(&v, "velocities")?;
                    if v.len() != n {
                        return Err(PyValueError::new_err(format!(
                            "velocities must have shape ({n}, 3), got ({}, 3)",
                            v.len()
                        )));
                    }
                    v
                }
                None => vec![nalgebra::Vector3::zeros(); n],
            };
            let ids = self.inner.add_particles(&x, &m, &v).py()?;
            Ok(ids.map(|i| i as i64).collect::<Vec<_>>().into_pyarray(py))
        })
    }

    /// Adds a spring with damper; `rest_length=None` takes the current distance. Returns its index.
    #[pyo3(signature = (i, j, stiffness = 100.0, damping = 0.1, rest_length = None))]
    fn add_spring(
        &mut self,
        i: i128,
        j: i128,
        stiffness: f64,
        damping: f64,
        rest_length: Option<f64>,
    ) -> PyResult<usize> {
        crate::error::guarded("ModelBuilder.add_spring", || {
            let (i, j) = (index(i, "particle")?, index(j, "particle")?);
            self.inner.add_spring(i, j, stiffness, damping, rest_length).map(|s| s as usize).py()
        })
    }

    /// Adds springs for `pairs` (S, 2); parameters scalars or (S,). Returns their indices.
    #[pyo3(signature = (pairs, stiffness = None, damping = None, rest_lengths = None))]
    fn add_springs<'py>(
        &mut self,
        py: Python<'py>,
        pairs: I64Like<'py>,
        stiffness: Option<F64Like<'py>>,
        damping: Option<F64Like<'py>>,
        rest_lengths: Option<F64Like<'py>>,
    ) -> PyResult<Bound<'py, PyArray1<i64>>> {
        crate::error::guarded("ModelBuilder.add_springs", || {
            let pairs = index_rows::<2>(&pairs, "pairs")?;
            let s = pairs.len();
            let k = stiffness.map_or(Ok(vec![100.0; s]), |a| scalar_or_n(&a, s, "stiffness"))?;
            let c = damping.map_or(Ok(vec![0.1; s]), |a| scalar_or_n(&a, s, "damping"))?;
            let rest = match rest_lengths {
                Some(a) => scalar_or_n(&a, s, "rest_lengths")?.into_iter().map(Some).collect(),
                None => vec![None; s],
            };
            let ids = self.inner.add_springs(&pairs, &k, &c, &rest).py()?;
            Ok(ids.map(|i| i as i64).collect::<Vec<_>>().into_pyarray(py))
        })
    }

    /// Pins particles (an index or a sequence of indices): they never move.
    fn fix(&mut self, indices: I64Like<'_>) -> PyResult<()> {
        crate::error::guarded("ModelBuilder.fix", || {
            let view = indices.as_array();
            let mut ids = Vec::with_capacity(view.len());
            for &i in view.iter() {
                match index(i, "particle") {
                    Ok(i) => ids.push(i),
                    Err(e) => {
                        // an index out of range before the negative one is the first error
                        self.inner.check_particles(&ids).py()?;
                        return Err(e);
                    }
                }
            }
            self.inner.fix_all(&ids).py()
        })
    }

    /// Ties particle `i` to `target` (default: where it is now) by a zero-length spring.
    #[pyo3(signature = (i, target = None, stiffness = 100.0, damping = 0.0))]
    fn add_anchor(
        &mut self,
        i: i128,
        target: Option<F64Like<'_>>,
        stiffness: f64,
        damping: f64,
    ) -> PyResult<usize> {
        crate::error::guarded("ModelBuilder.add_anchor", || {
            let t = target.map(|t| vec3(&t, "target")).transpose()?;
            self.inner.add_anchor(index(i, "particle")?, t, stiffness, damping).map(|a| a as usize).py()
        })
    }

    /// Adds a distance constraint, `kind` "equal" or "max" (projected by the Verlet integrator).
    #[pyo3(signature = (i, j, length = None, kind = "equal"))]
    fn add_distance_constraint(
        &mut self,
        i: i128,
        j: i128,
        length: Option<f64>,
        kind: &str,
    ) -> PyResult<usize> {
        crate::error::guarded("ModelBuilder.add_distance_constraint", || {
            let kind = core::DistanceKind::from_name(kind).py()?;
            let (i, j) = (index(i, "particle")?, index(j, "particle")?);
            self.inner.add_distance_constraint(i, j, length, kind).map(|c| c as usize).py()
        })
    }

    /// Adds a half-space obstacle (solid below the plane, `normal` pointing out).
    #[pyo3(signature = (point = None, normal = None, stiffness = 1e4, damping = 10.0, friction = 0.0))]
    fn add_plane(
        &mut self,
        point: Option<F64Like<'_>>,
        normal: Option<F64Like<'_>>,
        stiffness: f64,
        damping: f64,
        friction: f64,
    ) -> PyResult<usize> {
        crate::error::guarded("ModelBuilder.add_plane", || {
            let p = point.map_or(Ok([0.0; 3]), |p| vec3(&p, "point"))?;
            let n = normal.map_or(Ok([0.0, 1.0, 0.0]), |n| vec3(&n, "normal"))?;
            self.inner.add_plane(p, n, stiffness, damping, friction).map(|o| o as usize).py()
        })
    }

    /// Adds a solid ball obstacle.
    #[pyo3(signature = (center = None, radius = 0.5, stiffness = 1e4, damping = 10.0, friction = 0.0))]
    fn add_sphere(
        &mut self,
        center: Option<F64Like<'_>>,
        radius: f64,
        stiffness: f64,
        damping: f64,
        friction: f64,
    ) -> PyResult<usize> {
        crate::error::guarded("ModelBuilder.add_sphere", || {
            let c = center.map_or(Ok([0.0; 3]), |c| vec3(&c, "center"))?;
            self.inner.add_sphere(c, radius, stiffness, damping, friction).map(|o| o as usize).py()
        })
    }

    /// Adds a static closed triangle mesh obstacle (`vertices` (V, 3), `triangles` (F, 3),
    /// outward); particles inside are pushed out along its normal by a penalty force.
    /// Returns its index among the mesh obstacles.
    #[pyo3(signature = (vertices, triangles, stiffness = 1e4, damping = 10.0))]
    fn add_obstacle_mesh(
        &mut self,
        vertices: F64Like<'_>,
        triangles: I64Like<'_>,
        stiffness: f64,
        damping: f64,
    ) -> PyResult<usize> {
        crate::error::guarded("ModelBuilder.add_obstacle_mesh", || {
            let v = rows3(&vertices, "vertices")?;
            let t = crate::convert::index_rows_u32::<3>(&triangles, "triangles")?;
            let surface = core::mesh::TriMesh::try_new(v, t).py()?;
            self.inner.add_obstacle_mesh(surface, stiffness, damping).py()
        })
    }

    /// Turns on collisions between soft bodies (and, with `self_collisions`, within one):
    /// Teschner's spatial hash finds vertices inside other bodies' tets, Heidelberger's
    /// consistent penetration depth gives each a depth and direction, and a penalty force
    /// `stiffness * depth` plus `damping` along that direction pushes it out (with the equal
    /// and opposite reaction on the tet it is in). `cell_size` defaults to the mean tet edge;
    /// `friction` is a Coulomb coefficient against the contacts' relative sliding (0: none;
    /// without it a resting stack is only neutrally stable and drifts sideways).
    #[pyo3(signature = (stiffness = 1e4, damping = 10.0, self_collisions = true, cell_size = None, friction = 0.5))]
    fn enable_collisions(
        &mut self,
        stiffness: f64,
        damping: f64,
        self_collisions: bool,
        cell_size: Option<f64>,
        friction: f64,
    ) -> PyResult<()> {
        crate::error::guarded("ModelBuilder.enable_collisions", || {
            self.inner
                .enable_collisions(core::CollisionSettings {
                    stiffness,
                    damping,
                    self_collisions,
                    cell_size,
                    friction,
                })
                .py()
        })
    }

    /// Adds a cloth grid in the plane y = origin[1] (rows along z, cols along x, `mass` in
    /// total); returns its `Body`.
    #[pyo3(signature = (rows = 32, cols = 32, size = None, origin = None, mass = 1.0, stiffness = 1e3,
                        damping = 0.1, structural = true, shear = true, bend = true, anchor_stiffness = 0.0))]
    #[allow(
        clippy::too_many_arguments,
        reason = "mirrors the keyword arguments of hooke.ModelBuilder.add_cloth"
    )]
    fn add_cloth(
        &mut self,
        rows: i128,
        cols: i128,
        size: Option<F64Like<'_>>,
        origin: Option<F64Like<'_>>,
        mass: f64,
        stiffness: f64,
        damping: f64,
        structural: bool,
        shear: bool,
        bend: bool,
        anchor_stiffness: f64,
    ) -> PyResult<Body> {
        crate::error::guarded("ModelBuilder.add_cloth", || {
            let size = match size {
                Some(s) => {
                    let v = s.as_array();
                    if v.shape() != [2] {
                        return Err(PyValueError::new_err(format!(
                            "size must have shape (2,), got {:?}",
                            v.shape()
                        )));
                    }
                    [v[[0]], v[[1]]]
                }
                None => [1.0, 1.0],
            };
            let origin = origin.map_or(Ok([0.0, 1.0, 0.0]), |o| vec3(&o, "origin"))?;
            let (rows, cols) = (crate::error::count("rows", rows)?, crate::error::count("cols", cols)?);
            let spec = core::ClothSpec {
                rows,
                cols,
                size,
                origin,
                mass,
                stiffness,
                damping,
                structural,
                shear,
                bend,
                anchor_stiffness,
            };
            let body = self.inner.all_or_nothing(|b| b.add_cloth(&spec)).py()?;
            Ok(Body { inner: body })
        })
    }

    /// Adds a rope of `segments` springs from `start` to `end` (`mass` in total); returns its `Body`.
    #[pyo3(signature = (start, end, segments = 20, mass = 1.0, stiffness = 1e3, damping = 0.1))]
    fn add_rope(
        &mut self,
        start: F64Like<'_>,
        end: F64Like<'_>,
        segments: i128,
        mass: f64,
        stiffness: f64,
        damping: f64,
    ) -> PyResult<Body> {
        crate::error::guarded("ModelBuilder.add_rope", || {
            let (a, b) = (vec3(&start, "start")?, vec3(&end, "end")?);
            let segments = crate::error::count("segments", segments)?;
            let body =
                self.inner.all_or_nothing(|m| m.add_rope(a, b, segments, mass, stiffness, damping)).py()?;
            Ok(Body { inner: body })
        })
    }

    /// Adds a soft body from a `TetMesh`: every vertex a particle, every unique edge a spring
    /// (rest length = edge length), each tet's mass `density x volume` [kg/m^3 x m^3] spread
    /// evenly over its four vertices. With a `TriMesh` `surface`, its vertices are embedded in
    /// the tets and follow them (`Body.surface_vertices`); a `UserWarning` says when some lie
    /// far outside every tet (their positions are then extrapolated). Returns its `Body`.
    #[pyo3(signature = (tetmesh, density = 1000.0, stiffness = 1e4, damping = 1.0, surface = None))]
    fn add_soft_body(
        &mut self,
        py: Python<'_>,
        tetmesh: &crate::mesh::TetMesh,
        density: f64,
        stiffness: f64,
        damping: f64,
        surface: Option<&crate::mesh::TriMesh>,
    ) -> PyResult<Body> {
        crate::error::guarded("ModelBuilder.add_soft_body", || {
            // a warning raised as an error also leaves the builder as it was
            let body = self.inner.all_or_nothing(|b| {
                let body = b
                    .add_soft_body(&tetmesh.inner, density, stiffness, damping, surface.map(|s| &s.inner))
                    .py()?;
                if let Some(e) = &body.embedding {
                    crate::mesh::warn_if_extrapolated(py, e, "add_soft_body's surface", 1)?;
                }
                Ok::<_, PyErr>(body)
            })?;
            Ok(Body { inner: body })
        })
    }

    /// Validates everything and returns the immutable `Model`.
    fn build(&self) -> PyResult<Model> {
        crate::error::guarded("ModelBuilder.build", || Ok(Model { inner: self.inner.build().py()? }))
    }
}

/// An immutable, validated mass-spring model (what a step never changes).
#[pyclass(module = "hooke._native", frozen)]
pub struct Model {
    pub(crate) inner: core::Model,
}

#[pymethods]
impl Model {
    /// Number of particles.
    #[getter]
    fn particle_count(&self) -> usize {
        self.inner.particle_count()
    }
    /// Number of springs.
    #[getter]
    fn spring_count(&self) -> usize {
        self.inner.spring_count()
    }
    /// Particle masses [kg], (N,).
    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.masses())
    }
    /// Spring end points, (S, 2) int64.
    #[getter]
    fn springs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        indices_to_numpy(py, &self.inner.springs().ends)
    }
    /// Rest lengths [m], (S,).
    #[getter]
    fn rest_lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.springs().rest_length)
    }
    /// Spring stiffness, (S,).
    #[getter]
    fn stiffness<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.springs().stiffness)
    }
    /// Damper coefficients [N s/m], (S,).
    #[getter]
    fn damping<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.springs().damping)
    }
    /// Whether each particle is pinned, (N,) bool.
    #[getter]
    fn fixed<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_slice(py, self.inner.fixed())
    }
    /// Initial positions [m], (N, 3).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy3(py, &self.inner.initial().x)
    }
    /// Initial velocities [m/s], (N, 3).
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy3(py, &self.inner.initial().v)
    }
    /// Gravity [m/s^2], (3,).
    #[getter]
    fn gravity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::convert::to_numpy_vec(py, &self.inner.gravity())
    }
    /// "linear" or "strain".
    #[getter]
    fn spring_law(&self) -> &'static str {
        self.inner.spring_law().name()
    }
    /// Number of plane and sphere obstacles (mesh obstacles: `obstacle_mesh_count`).
    #[getter]
    fn obstacle_count(&self) -> usize {
        self.inner.obstacles().len()
    }
    /// Number of static mesh obstacles (`add_obstacle_mesh`).
    #[getter]
    fn obstacle_mesh_count(&self) -> usize {
        self.inner.obstacle_meshes().len()
    }
    /// The plane and sphere obstacles, as dicts: `{"kind": "plane", "point", "normal", ...}` or
    /// `{"kind": "sphere", "center", "radius", ...}`, each with its `stiffness`, `damping` and
    /// `friction`.
    #[getter]
    fn obstacles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        for o in self.inner.obstacles() {
            let d = pyo3::types::PyDict::new(py);
            match o.shape {
                core::Shape::Plane(p) => {
                    d.set_item("kind", "plane")?;
                    d.set_item("point", crate::convert::to_numpy_vec(py, &p.point))?;
                    d.set_item("normal", crate::convert::to_numpy_vec(py, &p.normal))?;
                }
                core::Shape::Sphere(s) => {
                    d.set_item("kind", "sphere")?;
                    d.set_item("center", crate::convert::to_numpy_vec(py, &s.center))?;
                    d.set_item("radius", s.radius)?;
                }
            }
            d.set_item("stiffness", o.stiffness)?;
            d.set_item("damping", o.damping)?;
            d.set_item("friction", o.friction)?;
            out.append(d)?;
        }
        Ok(out)
    }
    /// The static mesh obstacles' surfaces, as `(vertices (V, 3), triangles (T, 3))` pairs.
    #[getter]
    fn obstacle_meshes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        for m in self.inner.obstacle_meshes() {
            let pair = (to_numpy3(py, &m.surface.vertices), indices_to_numpy(py, &m.surface.triangles));
            out.append(pair)?;
        }
        Ok(out)
    }
    /// Number of distance constraints.
    #[getter]
    fn constraint_count(&self) -> usize {
        self.inner.constraints().len()
    }
    /// Number of anchors.
    #[getter]
    fn anchor_count(&self) -> usize {
        self.inner.anchors().len()
    }
    /// The bodies made by `add_cloth` / `add_rope`, in order.
    #[getter]
    fn bodies<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let bodies: Vec<Body> = self.inner.bodies().iter().map(|b| Body { inner: b.clone() }).collect();
        PyList::new(py, bodies)
    }
    fn __repr__(&self) -> String {
        format!(
            "Model(particles={}, springs={}, obstacles={}, obstacle_meshes={}, constraints={}, spring_law={:?})",
            self.inner.particle_count(),
            self.inner.spring_count(),
            self.inner.obstacles().len(),
            self.inner.obstacle_meshes().len(),
            self.inner.constraints().len(),
            self.inner.spring_law().name()
        )
    }
}

/// A group of particles made by one builder call, with its surface triangles if any.
#[pyclass(module = "hooke._native", frozen)]
pub struct Body {
    inner: core::Body,
}

#[pymethods]
impl Body {
    /// The body's particle indices, int64 (K,).
    #[getter]
    fn particles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        crate::convert::indices1_to_numpy(py, &self.inner.particles)
    }
    /// Triangles (F, 3) int64 indexing `surface_vertices(positions)`.
    #[getter]
    fn surface_triangles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        indices_to_numpy(py, &self.inner.surface_triangles)
    }
    /// A soft body's tets (T, 4) int64, indexing `particles` (local indices); empty otherwise.
    #[getter]
    fn tets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        indices_to_numpy(py, &self.inner.tets)
    }
    /// The surface's vertices for the full (N, 3) `positions` array: the embedded surface of a
    /// soft body built with one (deformed through the barycentric weights), else the body's
    /// particles, (K, 3).
    fn surface_vertices<'py>(
        &self,
        py: Python<'py>,
        positions: F64Like<'py>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::error::guarded("Body.surface_vertices", || {
            let x = rows3(&positions, "positions")?;
            if let Some(&p) = self.inner.particles.iter().find(|&&p| p as usize >= x.len()) {
                return Err(crate::error::invalid_index(format!(
                    "positions has {} rows but the body uses particle {p}",
                    x.len()
                )));
            }
            Ok(to_numpy3(py, &self.inner.surface_vertices(&x)))
        })
    }
    fn __len__(&self) -> usize {
        self.inner.particles.len()
    }
    fn __repr__(&self) -> String {
        format!(
            "Body(particles={}, triangles={}, tets={})",
            self.inner.particles.len(),
            self.inner.surface_triangles.len(),
            self.inner.tets.len()
        )
    }
}
