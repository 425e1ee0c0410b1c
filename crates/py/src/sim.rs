//! `Simulation`, its integrator options and the small result types.

use std::ffi::CString;

use hooke_core as core;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn};
use pyo3::exceptions::{PyRuntimeWarning, PyTypeError};
use pyo3::prelude::*;

use crate::convert::{rows3, to_numpy_vec, to_numpy3};
use crate::error::{IntoPyResult, guard};
use crate::model::Model;

/// How long [`Simulation::step`] runs without the GIL before it checks for signals (Ctrl-C).
const SIGNAL_CHECK: std::time::Duration = std::time::Duration::from_millis(50);

/// Position Verlet with constraint projection, as an integrator option object.
///
/// >>> import hooke
/// >>> hooke.Verlet(constraint_iterations=10).constraint_iterations
/// 10
#[pyclass(module = "hooke._native", frozen)]
#[derive(Clone)]
pub struct Verlet {
    inner: core::VerletOptions,
}

#[pymethods]
impl Verlet {
    #[new]
    #[pyo3(signature = (constraint_iterations = 20, tolerance = 0.0, project_obstacles = true, projection = "shake"))]
    fn new(
        constraint_iterations: i64,
        tolerance: f64,
        project_obstacles: bool,
        projection: &str,
    ) -> PyResult<Self> {
        let constraint_iterations = crate::error::count("constraint_iterations", constraint_iterations)?;
        let projection = core::Projection::from_name(projection).py()?;
        let inner = core::VerletOptions { constraint_iterations, tolerance, project_obstacles, projection };
        Ok(Self { inner })
    }
    /// Gauss-Seidel sweeps per step.
    #[getter]
    fn constraint_iterations(&self) -> u32 {
        self.inner.constraint_iterations
    }
    /// Early-exit violation [m] (0: always all sweeps).
    #[getter]
    fn tolerance(&self) -> f64 {
        self.inner.tolerance
    }
    /// Whether obstacles are projected as non-penetration constraints.
    #[getter]
    fn project_obstacles(&self) -> bool {
        self.inner.project_obstacles
    }
    /// How distance constraints are corrected: "shake" (along the rod at the start of the
    /// step; keeps Verlet second order) or "seed" (the lecture's rule, along the predicted
    /// rod; a first-order drag).
    #[getter]
    fn projection(&self) -> &'static str {
        self.inner.projection.name()
    }
    fn __repr__(&self) -> String {
        let yes_no = |b: bool| if b { "True" } else { "False" };
        format!(
            "Verlet(constraint_iterations={}, tolerance={}, project_obstacles={}, projection={:?})",
            self.inner.constraint_iterations,
            self.inner.tolerance,
            yes_no(self.inner.project_obstacles),
            self.inner.projection.name()
        )
    }
}

/// Implicit (backward) Euler, Baraff-Witkin step with optional Newton iterations, as an
/// integrator option object.
///
/// >>> import hooke
/// >>> hooke.ImplicitEuler(solver="cholesky").solver
/// 'cholesky'
#[pyclass(module = "hooke._native", frozen)]
#[derive(Clone)]
pub struct ImplicitEuler {
    inner: core::ImplicitOptions,
}

#[pymethods]
impl ImplicitEuler {
    #[new]
    #[pyo3(signature = (solver = "cg", tolerance = 1e-5, max_iterations = 500, newton_iterations = 1,
                        clamp_compression = true, preconditioner = "multigrid", on_unconverged = "warn"))]
    fn new(
        solver: &str,
        tolerance: f64,
        max_iterations: i64,
        newton_iterations: i64,
        clamp_compression: bool,
        preconditioner: &str,
        on_unconverged: &str,
    ) -> PyResult<Self> {
        let max_iterations = crate::error::count("max_iterations", max_iterations)?;
        let newton_iterations = crate::error::count("newton_iterations", newton_iterations)?;
        let inner = core::ImplicitOptions {
            solver: core::LinearSolver::from_name(solver).py()?,
            tolerance,
            max_iterations,
            newton_iterations,
            clamp_compression,
            preconditioner: core::Preconditioner::from_name(preconditioner).py()?,
            on_unconverged: core::Unconverged::from_name(on_unconverged).py()?,
        };
        inner.validate().py()?;
        Ok(Self { inner })
    }
    /// "cg" (preconditioned conjugate gradients) or "cholesky" (sparse LLT).
    #[getter]
    fn solver(&self) -> &'static str {
        self.inner.solver.name()
    }
    /// Relative residual at which conjugate gradients stop.
    #[getter]
    fn tolerance(&self) -> f64 {
        self.inner.tolerance
    }
    /// Iteration cap of conjugate gradients per Newton iteration.
    #[getter]
    fn max_iterations(&self) -> u32 {
        self.inner.max_iterations
    }
    /// Newton iterations per step (1: the Baraff-Witkin step).
    #[getter]
    fn newton_iterations(&self) -> u32 {
        self.inner.newton_iterations
    }
    /// Whether compressed springs' negative transverse stiffness is clamped at zero.
    #[getter]
    fn clamp_compression(&self) -> bool {
        self.inner.clamp_compression
    }
    /// "none", "jacobi", "block_jacobi" or "multigrid" (smoothed-aggregation algebraic
    /// multigrid, the default; coupled contacts fall back to block Jacobi).
    #[getter]
    fn preconditioner(&self) -> &'static str {
        self.inner.preconditioner.name()
    }
    /// What a step whose solve ends above the tolerance does: "warn" (a RuntimeWarning, once
    /// per simulation; the default), "raise" (`hooke.SolverError`, the state kept) or "ignore".
    #[getter]
    fn on_unconverged(&self) -> &'static str {
        self.inner.on_unconverged.name()
    }
    fn __repr__(&self) -> String {
        format!(
            "ImplicitEuler(solver={:?}, tolerance={:e}, max_iterations={}, newton_iterations={}, \
             clamp_compression={}, preconditioner={:?}, on_unconverged={:?})",
            self.inner.solver.name(),
            self.inner.tolerance,
            self.inner.max_iterations,
            self.inner.newton_iterations,
            if self.inner.clamp_compression { "True" } else { "False" },
            self.inner.preconditioner.name(),
            self.inner.on_unconverged.name()
        )
    }
}

/// Projective dynamics (the local/global solver of Liu et al. 2013, with Wang's Chebyshev
/// acceleration), as an integrator option object.
///
/// >>> import hooke
/// >>> hooke.ProjectiveDynamics(iterations=20).iterations
/// 20
#[pyclass(module = "hooke._native", frozen)]
#[derive(Clone)]
pub struct ProjectiveDynamics {
    inner: core::ProjectiveOptions,
}

#[pymethods]
impl ProjectiveDynamics {
    #[new]
    #[pyo3(signature = (iterations = 10, acceleration = Some("chebyshev"), rho = None),
           text_signature = "(iterations=10, acceleration='chebyshev', rho=None)")]
    fn new(iterations: i64, acceleration: Option<&str>, rho: Option<f64>) -> PyResult<Self> {
        let iterations = crate::error::count("iterations", iterations)?;
        let acceleration = match acceleration {
            Some(name) => core::Acceleration::from_name(name).py()?,
            None => core::Acceleration::None,
        };
        let inner = core::ProjectiveOptions { iterations, acceleration, rho };
        inner.validate().py()?;
        Ok(Self { inner })
    }
    /// Local/global iterations per step.
    #[getter]
    fn iterations(&self) -> u32 {
        self.inner.iterations
    }
    /// "chebyshev", or None for plain iterations.
    #[getter]
    fn acceleration(&self) -> Option<&'static str> {
        match self.inner.acceleration {
            core::Acceleration::None => None,
            a => Some(a.name()),
        }
    }
    /// The spectral radius Chebyshev's weights use, or None (estimated every step).
    #[getter]
    fn rho(&self) -> Option<f64> {
        self.inner.rho
    }
    fn __repr__(&self) -> String {
        let acc = match self.acceleration() {
            Some(a) => format!("{a:?}"),
            None => "None".into(),
        };
        let rho = self.inner.rho.map_or("None".into(), |r| format!("{r}"));
        format!("ProjectiveDynamics(iterations={}, acceleration={acc}, rho={rho})", self.inner.iterations)
    }
}

/// Energies of a state [J].
#[pyclass(module = "hooke._native", frozen, get_all)]
#[derive(Clone)]
pub struct Energy {
    /// Kinetic energy of the free particles.
    kinetic: f64,
    /// Elastic energy of springs and anchors.
    spring: f64,
    /// Gravitational potential energy (zero at y = 0 for gravity along -y).
    gravity: f64,
    /// Obstacle penalty (and contact) energy.
    contact: f64,
    /// The sum of the four.
    total: f64,
}

#[pymethods]
impl Energy {
    /// `(kinetic, spring, gravity, contact, total)`, so that it unpacks like a named tuple.
    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyIterator>> {
        pyo3::types::PyTuple::new(py, self.values())?.into_any().try_iter()
    }
    fn __len__(&self) -> usize {
        5
    }
    fn __getitem__(&self, index: isize) -> PyResult<f64> {
        let v = self.values();
        let i = if index < 0 { index + 5 } else { index };
        usize::try_from(i).ok().and_then(|i| v.get(i).copied()).ok_or_else(|| {
            pyo3::exceptions::PyIndexError::new_err(format!("Energy index {index} out of range"))
        })
    }
    /// The energies as a dict.
    fn as_dict(&self) -> std::collections::BTreeMap<&'static str, f64> {
        [
            ("kinetic", self.kinetic),
            ("spring", self.spring),
            ("gravity", self.gravity),
            ("contact", self.contact),
            ("total", self.total),
        ]
        .into_iter()
        .collect()
    }
    fn __repr__(&self) -> String {
        format!(
            "Energy(kinetic={:.6e}, spring={:.6e}, gravity={:.6e}, contact={:.6e}, total={:.6e})",
            self.kinetic, self.spring, self.gravity, self.contact, self.total
        )
    }
}

/// What the last step reported.
#[pyclass(module = "hooke._native", frozen, get_all)]
#[derive(Clone)]
pub struct StepStats {
    /// Solver or constraint iterations used.
    iterations: u32,
    /// Final relative residual of an iterative solver (0 if none).
    residual: f64,
    /// Largest remaining constraint violation [m].
    constraint_error: f64,
    /// Particles penetrating an obstacle after the step, plus collision contacts found at its start.
    contacts: u32,
    /// Wall time spent in collision detection during the step [s].
    collision_seconds: f64,
}

#[pymethods]
impl StepStats {
    fn __repr__(&self) -> String {
        format!(
            "StepStats(iterations={}, residual={:e}, constraint_error={:e}, contacts={}, collision_seconds={:e})",
            self.iterations, self.residual, self.constraint_error, self.contacts, self.collision_seconds
        )
    }
}

type Triplets<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<f64>>);

impl Energy {
    fn values(&self) -> [f64; 5] {
        [self.kinetic, self.spring, self.gravity, self.contact, self.total]
    }
}

fn integrator_config(obj: &Bound<'_, PyAny>) -> PyResult<core::IntegratorConfig> {
    if let Ok(name) = obj.extract::<String>() {
        return core::IntegratorConfig::from_name(&name).py();
    }
    if let Ok(v) = obj.cast::<Verlet>() {
        return Ok(core::IntegratorConfig::Verlet(v.get().inner));
    }
    if let Ok(v) = obj.cast::<ImplicitEuler>() {
        return Ok(core::IntegratorConfig::ImplicitEuler(v.get().inner));
    }
    if let Ok(v) = obj.cast::<ProjectiveDynamics>() {
        return Ok(core::IntegratorConfig::ProjectiveDynamics(v.get().inner));
    }
    Err(PyTypeError::new_err(format!(
        "integrator must be a name ({}), a hooke.Verlet, a hooke.ImplicitEuler or a hooke.ProjectiveDynamics, got {}",
        core::INTEGRATOR_NAMES,
        obj.get_type().name()?
    )))
}

/// Steps a `Model` forward in time with one integrator.
///
/// >>> import hooke
/// >>> b = hooke.ModelBuilder()
/// >>> _ = b.add_particle((0, 1, 0))
/// >>> sim = hooke.Simulation(b.build(), integrator="rk4", dt=1e-3)
/// >>> sim.step(1000)
/// >>> round(float(sim.positions[0, 1]), 6)  # 1 - g t^2 / 2
/// -3.905
#[pyclass(module = "hooke._native", subclass)]
pub struct Simulation {
    pub(crate) inner: core::Simulation,
    model: Py<Model>,
    /// Steps whose linear solve ended above its tolerance, and whether that was warned of.
    unconverged_steps: u64,
    warned_unconverged: bool,
}

#[pymethods]
impl Simulation {
    #[new]
    #[pyo3(signature = (model, integrator = None, dt = 1e-3))]
    fn new(
        py: Python<'_>,
        model: Py<Model>,
        integrator: Option<Bound<'_, PyAny>>,
        dt: f64,
    ) -> PyResult<Self> {
        let config = match integrator {
            Some(obj) => integrator_config(&obj)?,
            None => core::IntegratorConfig::Rk4,
        };
        let mut inner =
            guard("Simulation()", || core::Simulation::new(model.get().inner.clone(), config, dt))?.py()?;
        // contacts between soft bodies and mesh obstacles, if the model asks for them
        guard("Simulation()", || hooke_collide::attach::attach(&mut inner))?.py()?;
        for msg in inner.setup_warnings() {
            let category = py.get_type::<PyRuntimeWarning>();
            PyErr::warn(py, &category, &CString::new(msg).expect("no NUL in message"), 1)?;
        }
        Ok(Self { inner, model, unconverged_steps: 0, warned_unconverged: false })
    }

    /// Advances `n` steps of `dt` (the GIL is released meanwhile). Raises `DivergenceError`
    /// when the simulation blows up: a state that is not finite, or whose kinetic energy is far
    /// more than the energy at the start and gravity's work can supply; the last state that
    /// passed the check is kept. Every [`SIGNAL_CHECK`] of wall time it takes the GIL back to
    /// run Python's signal handlers, so that Ctrl-C (`KeyboardInterrupt`) stops it after a
    /// whole step.
    #[pyo3(signature = (n = 1))]
    fn step(&mut self, py: Python<'_>, n: i128) -> PyResult<()> {
        let mut left = crate::error::count("n (steps)", n)?;
        let mut worst: Option<f64> = None;
        while left > 0 {
            let sim = &mut self.inner;
            let unconverged = &mut self.unconverged_steps;
            let worst_so_far = &mut worst;
            let done = crate::error::guard("step", || {
                py.detach(move || -> core::Result<u64> {
                    let start = std::time::Instant::now();
                    let mut done = 0;
                    while done < left {
                        let stats = sim.step()?;
                        if stats.unconverged {
                            *unconverged += 1;
                            *worst_so_far =
                                Some(worst_so_far.map_or(stats.residual, |w: f64| w.max(stats.residual)));
                        }
                        done += 1;
                        if start.elapsed() >= SIGNAL_CHECK {
                            break;
                        }
                    }
                    Ok(done)
                })
            })?;
            self.warn_unconverged(py, worst)?;
            left -= done.py()?;
            py.check_signals()?;
        }
        Ok(())
    }

    /// Steps so far whose linear solve (implicit Euler) ended above its tolerance.
    #[getter]
    fn unconverged_steps(&self) -> u64 {
        self.unconverged_steps
    }

    /// The model being simulated.
    #[getter]
    fn model(&self, py: Python<'_>) -> Py<Model> {
        self.model.clone_ref(py)
    }
    /// The integrator's name.
    #[getter]
    fn integrator(&self) -> &'static str {
        self.inner.integrator().name()
    }
    /// Time step [s].
    #[getter]
    fn get_dt(&self) -> f64 {
        self.inner.dt()
    }
    #[setter]
    fn set_dt(&mut self, dt: f64) -> PyResult<()> {
        self.inner.set_dt(dt).py()
    }
    /// Simulated time [s].
    #[getter]
    fn time(&self) -> f64 {
        self.inner.state().t
    }
    /// Steps taken.
    #[getter]
    fn steps(&self) -> u64 {
        self.inner.steps()
    }
    /// Positions [m], a fresh (N, 3) array.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy3(py, &self.inner.state().x)
    }
    /// Velocities [m/s], a fresh (N, 3) array (Verlet: the backward difference of positions).
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy3(py, &self.inner.state().v)
    }
    /// Replaces all positions, (N, 3).
    fn set_positions(&mut self, x: PyArrayLikeDyn<'_, f64, AllowTypeChange>) -> PyResult<()> {
        let x = rows3(&x, "positions")?;
        guard("Simulation.set_positions", || self.inner.set_positions(&x))?.py()
    }
    /// Replaces all velocities, (N, 3); pinned particles stay at rest.
    fn set_velocities(&mut self, v: PyArrayLikeDyn<'_, f64, AllowTypeChange>) -> PyResult<()> {
        let v = rows3(&v, "velocities")?;
        guard("Simulation.set_velocities", || self.inner.set_velocities(&v))?.py()
    }
    /// Total force [N] on every particle at the current state, (N, 3).
    fn forces<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = guard("Simulation.forces", || self.inner.forces())?.py()?;
        Ok(to_numpy3(py, &f))
    }
    /// The true Jacobians `(K, D) = (df/dx, df/dv)` at the current state over all 3N degrees
    /// of freedom, unclamped, as `((rows, cols, values), (rows, cols, values))` triplets whose
    /// duplicates sum (`stiffness_matrix()` and `damping_matrix()` wrap them in scipy).
    fn jacobian_triplets<'py>(&mut self, py: Python<'py>) -> PyResult<(Triplets<'py>, Triplets<'py>)> {
        let (k, d) = guard("Simulation.jacobian_triplets", || self.inner.jacobians())?.py()?;
        let conv = |t: hooke_core::forces::jacobian::Triplets| {
            let idx = |v: Vec<usize>| v.into_iter().map(|i| i as i64).collect::<Vec<_>>().into_pyarray(py);
            (idx(t.rows), idx(t.cols), t.values.into_pyarray(py))
        };
        Ok((conv(k), conv(d)))
    }
    /// Kinetic, spring, gravity and contact energy [J] of the current state.
    fn energy(&mut self) -> PyResult<Energy> {
        let e = guard("Simulation.energy", || self.inner.energy())?.py()?;
        Ok(Energy {
            kinetic: e.kinetic,
            spring: e.spring,
            gravity: e.gravity,
            contact: e.contact,
            total: e.total(),
        })
    }
    /// Total linear momentum [kg m/s] of the free particles, (3,).
    fn momentum<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy_vec(py, &self.inner.momentum())
    }
    /// Total angular momentum [kg m^2/s] about the origin, (3,).
    fn angular_momentum<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy_vec(py, &self.inner.angular_momentum())
    }
    /// Estimated largest stable dt [s] of symplectic Euler / Verlet on this model
    /// (RK4: about sqrt(2) times more). Infinite when nothing limits it.
    fn critical_dt(&self) -> f64 {
        self.inner.critical_dt()
    }
    /// The collision contacts of the current state (empty without collisions): one row per
    /// (penetrating particle, body it penetrates).
    fn contacts(&mut self) -> PyResult<crate::collide::Contacts> {
        guard("Simulation.contacts", || self.inner.refresh_externals())?.py()?;
        Ok(match hooke_collide::model::last_contacts(&self.inner) {
            Some(c) => crate::collide::Contacts::from(c),
            None => crate::collide::Contacts::from(&hooke_collide::Contacts::default()),
        })
    }

    /// Statistics of the last step.
    #[getter]
    fn last_step(&self) -> StepStats {
        let s = self.inner.last_step();
        StepStats {
            iterations: s.iterations,
            residual: s.residual,
            constraint_error: s.constraint_error,
            contacts: s.contacts,
            collision_seconds: s.collision_seconds,
        }
    }
    fn __repr__(&self) -> String {
        format!(
            "Simulation(integrator={:?}, dt={:e}, t={}, steps={}, particles={})",
            self.inner.integrator().name(),
            self.inner.dt(),
            self.inner.state().t,
            self.inner.steps(),
            self.inner.model().particle_count()
        )
    }
}

impl Simulation {
    /// Warns once per simulation (a `RuntimeWarning`) that steps ended above the solver's
    /// tolerance, when the integrator's options say to.
    fn warn_unconverged(&mut self, py: Python<'_>, worst: Option<f64>) -> PyResult<()> {
        let (Some(worst), false) = (worst, self.warned_unconverged) else { return Ok(()) };
        let Some(msg) = self.inner.unconverged_warning(self.unconverged_steps, worst) else { return Ok(()) };
        self.warned_unconverged = true;
        let category = py.get_type::<PyRuntimeWarning>();
        PyErr::warn(py, &category, &CString::new(msg).expect("no NUL in message"), 1)
    }
}
