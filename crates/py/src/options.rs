//! The integrator option objects (`Verlet`, `ImplicitEuler`, `ProjectiveDynamics`) and the
//! conversion of an `integrator=` argument (a name or one of them) to core's configuration.

use hooke_core as core;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

use crate::error::IntoPyResult;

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
        constraint_iterations: i128,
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
        max_iterations: i128,
        newton_iterations: i128,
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
    fn new(iterations: i128, acceleration: Option<&str>, rho: Option<f64>) -> PyResult<Self> {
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

/// The core configuration of an `integrator=` argument: a name or an option object.
pub(crate) fn integrator_config(obj: &Bound<'_, PyAny>) -> PyResult<core::IntegratorConfig> {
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
