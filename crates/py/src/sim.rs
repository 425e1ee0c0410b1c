//! `Simulation` (its result types are in [`crate::results`]).
//!
//! The core simulation sits behind a mutex, so that one Python thread can step it (the GIL
//! released) while another reads it: a reader waits for the step chunk in progress (at most
//! [`SIGNAL_CHECK`] of steps) and then sees one consistent state. Two stepping threads take
//! turns chunk by chunk.

use std::ffi::CString;
use std::sync::{Mutex, MutexGuard, TryLockError};

use hooke_core as core;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn};
use pyo3::exceptions::PyRuntimeWarning;
use pyo3::prelude::*;

use crate::convert::{indices1_to_numpy, rows3, to_numpy_vec, to_numpy3, vec3};
use crate::error::{IntoPyResult, guard};
use crate::model::Model;
use crate::results::{Drag, Energy, Snapshot, StepStats};

/// How long [`Simulation::step`] runs without the GIL before it checks for signals (Ctrl-C).
const SIGNAL_CHECK: std::time::Duration = std::time::Duration::from_millis(50);

type Triplets<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<f64>>);

/// What the mutex guards: the core simulation and what the binding keeps beside it.
pub(crate) struct Inner {
    pub(crate) sim: core::Simulation,
    /// The model as last handed out; `None` after a change to the simulation's model (pins,
    /// springs, gravity), made afresh when asked for.
    model: Option<Py<Model>>,
    /// Steps whose linear solve ended above its tolerance, and whether that was warned of.
    unconverged_steps: u64,
    warned_unconverged: bool,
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
#[pyclass(module = "hooke._native", subclass, frozen)]
pub struct Simulation {
    inner: Mutex<Inner>,
}

/// Locks `m` (without the GIL: the holder may be stepping it with the GIL released).
fn lock_blocking(m: &Mutex<Inner>) -> MutexGuard<'_, Inner> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl Simulation {
    /// The simulation, once no other thread holds it. A contended lock is waited for with the
    /// GIL released, so that the holder, which may need the GIL to finish, is not blocked.
    pub(crate) fn lock(&self, py: Python<'_>) -> MutexGuard<'_, Inner> {
        loop {
            match self.inner.try_lock() {
                Ok(g) => return g,
                Err(TryLockError::Poisoned(p)) => return p.into_inner(),
                Err(TryLockError::WouldBlock) => py.detach(|| drop(lock_blocking(&self.inner))),
            }
        }
    }

    /// Runs `f` on the locked core simulation under the panic guard, as `what`, and converts
    /// its error.
    fn with<T>(
        &self,
        py: Python<'_>,
        what: &str,
        f: impl FnOnce(&mut core::Simulation) -> core::Result<T>,
    ) -> PyResult<T> {
        let mut g = self.lock(py);
        guard(what, || f(&mut g.sim))?.py()
    }

    /// [`Self::with`] for a change of the simulation's model: `sim.model` is made afresh.
    fn change<T>(
        &self,
        py: Python<'_>,
        what: &str,
        f: impl FnOnce(&mut core::Simulation) -> core::Result<T>,
    ) -> PyResult<T> {
        let mut g = self.lock(py);
        let out = guard(what, || f(&mut g.sim))?.py()?;
        g.model = None;
        Ok(out)
    }

    /// Warns once per simulation (a `RuntimeWarning`) that steps ended above the solver's
    /// tolerance, when the integrator's options say to.
    fn warn_unconverged(&self, py: Python<'_>, worst: Option<f64>) -> PyResult<()> {
        let Some(worst) = worst else { return Ok(()) };
        let msg = {
            let mut g = self.lock(py);
            if g.warned_unconverged {
                return Ok(());
            }
            let Some(msg) = g.sim.unconverged_warning(g.unconverged_steps, worst) else { return Ok(()) };
            g.warned_unconverged = true;
            msg
        };
        warn(py, msg)
    }
}

fn warn(py: Python<'_>, msg: String) -> PyResult<()> {
    let category = py.get_type::<PyRuntimeWarning>();
    PyErr::warn(py, &category, &CString::new(msg).expect("no NUL in message"), 1)
}

fn energy_of(sim: &mut core::Simulation) -> core::Result<Energy> {
    sim.energy().map(Energy::from)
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
            Some(obj) => crate::options::integrator_config(&obj)?,
            None => core::IntegratorConfig::Rk4,
        };
        let mut inner =
            guard("Simulation()", || core::Simulation::new(model.get().inner.clone(), config, dt))?.py()?;
        // contacts between soft bodies and mesh obstacles, if the model asks for them
        guard("Simulation()", || hooke_collide::attach::attach(&mut inner))?.py()?;
        for msg in inner.setup_warnings() {
            warn(py, msg)?;
        }
        let inner = Inner { sim: inner, model: Some(model), unconverged_steps: 0, warned_unconverged: false };
        Ok(Self { inner: Mutex::new(inner) })
    }

    /// Advances `n` steps of `dt` (the GIL is released meanwhile). Raises `DivergenceError`
    /// when the simulation blows up: a state that is not finite, or whose kinetic energy is far
    /// more than the energy at the start and gravity's work can supply; the last state that
    /// passed the check is kept. Every [`SIGNAL_CHECK`] of wall time it lets go of the
    /// simulation (another thread may read it then) and takes the GIL back to run Python's
    /// signal handlers, so that Ctrl-C (`KeyboardInterrupt`) stops it after a whole step.
    #[pyo3(signature = (n = 1))]
    fn step(&self, py: Python<'_>, n: i128) -> PyResult<()> {
        let mut left = crate::error::count("n (steps)", n)?;
        while left > 0 {
            let mutex = &self.inner;
            let (done, worst) = guard("step", || {
                py.detach(move || -> (core::Result<u64>, Option<f64>) {
                    let mut g = lock_blocking(mutex);
                    let start = std::time::Instant::now();
                    let (mut done, mut worst) = (0, None::<f64>);
                    while done < left {
                        match g.sim.step() {
                            Ok(stats) => {
                                if stats.unconverged {
                                    g.unconverged_steps += 1;
                                    worst = Some(worst.map_or(stats.residual, |w| w.max(stats.residual)));
                                }
                            }
                            Err(e) => return (Err(e), worst),
                        }
                        done += 1;
                        if start.elapsed() >= SIGNAL_CHECK {
                            break;
                        }
                    }
                    (Ok(done), worst)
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
    fn unconverged_steps(&self, py: Python<'_>) -> u64 {
        self.lock(py).unconverged_steps
    }

    /// The model being simulated (with the changes made since: pins, springs, gravity).
    #[getter]
    fn model(&self, py: Python<'_>) -> PyResult<Py<Model>> {
        let mut g = self.lock(py);
        if let Some(m) = &g.model {
            return Ok(m.clone_ref(py));
        }
        let m = Py::new(py, Model { inner: g.sim.model().clone() })?;
        g.model = Some(m.clone_ref(py));
        Ok(m)
    }
    /// The integrator's name.
    #[getter]
    fn integrator(&self, py: Python<'_>) -> &'static str {
        self.lock(py).sim.integrator().name()
    }
    /// Time step [s].
    #[getter]
    fn get_dt(&self, py: Python<'_>) -> f64 {
        self.lock(py).sim.dt()
    }
    #[setter]
    fn set_dt(&self, py: Python<'_>, dt: f64) -> PyResult<()> {
        self.with(py, "Simulation.dt", |s| s.set_dt(dt))
    }
    /// Simulated time [s].
    #[getter]
    fn time(&self, py: Python<'_>) -> f64 {
        self.lock(py).sim.state().t
    }
    /// Steps taken.
    #[getter]
    fn steps(&self, py: Python<'_>) -> u64 {
        self.lock(py).sim.steps()
    }
    /// Positions [m], a fresh (N, 3) array.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy3(py, &self.lock(py).sim.state().x)
    }
    /// Velocities [m/s], a fresh (N, 3) array (Verlet: the backward difference of positions).
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy3(py, &self.lock(py).sim.state().v)
    }
    /// Time, steps, positions, velocities and energies of one state, read together.
    fn snapshot(&self, py: Python<'_>) -> PyResult<Snapshot> {
        let mut g = self.lock(py);
        let energy = guard("Simulation.snapshot", || energy_of(&mut g.sim))?.py()?;
        let st = g.sim.state();
        Ok(Snapshot {
            time: st.t,
            steps: g.sim.steps(),
            positions: to_numpy3(py, &st.x).unbind(),
            velocities: to_numpy3(py, &st.v).unbind(),
            energy: Py::new(py, energy)?,
        })
    }
    /// Replaces all positions, (N, 3).
    fn set_positions(&self, py: Python<'_>, x: PyArrayLikeDyn<'_, f64, AllowTypeChange>) -> PyResult<()> {
        let x = rows3(&x, "positions")?;
        self.with(py, "Simulation.set_positions", |s| s.set_positions(&x))
    }
    /// Replaces all velocities, (N, 3); pinned particles stay at rest.
    fn set_velocities(&self, py: Python<'_>, v: PyArrayLikeDyn<'_, f64, AllowTypeChange>) -> PyResult<()> {
        let v = rows3(&v, "velocities")?;
        self.with(py, "Simulation.set_velocities", |s| s.set_velocities(&v))
    }
    /// Total force [N] on every particle at the current state, (N, 3).
    fn forces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.with(py, "Simulation.forces", |s| s.forces())?;
        Ok(to_numpy3(py, &f))
    }
    /// The true Jacobians `(K, D) = (df/dx, df/dv)` at the current state over all 3N degrees
    /// of freedom, unclamped, as `((rows, cols, values), (rows, cols, values))` triplets whose
    /// duplicates sum (`stiffness_matrix()` and `damping_matrix()` wrap them in scipy).
    fn jacobian_triplets<'py>(&self, py: Python<'py>) -> PyResult<(Triplets<'py>, Triplets<'py>)> {
        let (k, d) = self.with(py, "Simulation.jacobian_triplets", |s| s.jacobians())?;
        let conv = |t: hooke_core::forces::jacobian::Triplets| {
            let idx = |v: Vec<usize>| v.into_iter().map(|i| i as i64).collect::<Vec<_>>().into_pyarray(py);
            (idx(t.rows), idx(t.cols), t.values.into_pyarray(py))
        };
        Ok((conv(k), conv(d)))
    }
    /// Kinetic, spring, gravity and contact energy [J] of the current state (the mouse
    /// spring's energy counts as contact energy).
    fn energy(&self, py: Python<'_>) -> PyResult<Energy> {
        self.with(py, "Simulation.energy", energy_of)
    }
    /// Total linear momentum [kg m/s] of the free particles, (3,).
    fn momentum<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy_vec(py, &self.lock(py).sim.momentum())
    }
    /// Total angular momentum [kg m^2/s] about the origin, (3,).
    fn angular_momentum<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy_vec(py, &self.lock(py).sim.angular_momentum())
    }
    /// Estimated largest stable dt [s] of symplectic Euler / Verlet on this model
    /// (RK4: about sqrt(2) times more). Infinite when nothing limits it.
    fn critical_dt(&self, py: Python<'_>) -> f64 {
        self.lock(py).sim.critical_dt()
    }
    /// The collision contacts of the current state (empty without collisions): one row per
    /// (penetrating particle, body it penetrates).
    fn contacts(&self, py: Python<'_>) -> PyResult<crate::collide::Contacts> {
        let mut g = self.lock(py);
        guard("Simulation.contacts", || g.sim.refresh_externals())?.py()?;
        Ok(match hooke_collide::model::last_contacts(&g.sim) {
            Some(c) => crate::collide::Contacts::from(c),
            None => crate::collide::Contacts::from(&hooke_collide::Contacts::default()),
        })
    }

    /// Statistics of the last step.
    #[getter]
    fn last_step(&self, py: Python<'_>) -> StepStats {
        let g = self.lock(py);
        let s = g.sim.last_step();
        StepStats {
            iterations: s.iterations,
            residual: s.residual,
            constraint_error: s.constraint_error,
            contacts: s.contacts,
            collision_seconds: s.collision_seconds,
        }
    }

    /// Grabs the point `sum_a weights[a] * x[particles[a]]` with a mouse spring toward `target`
    /// (3,), replacing any earlier one. Gains left None get defaults: the grabbed body follows
    /// like a critically damped 4 Hz oscillator, the force is clamped at 20 g times its mass,
    /// and under every integrator but implicit Euler the gains are capped by `dt`.
    #[pyo3(signature = (particles, weights, target, stiffness = None, damping = None, max_force = None))]
    #[allow(
        clippy::too_many_arguments,
        reason = "the Python signature: each argument is a keyword of set_drag"
    )]
    fn set_drag(
        &self,
        py: Python<'_>,
        particles: Vec<i128>,
        weights: Vec<f64>,
        target: PyArrayLikeDyn<'_, f64, AllowTypeChange>,
        stiffness: Option<f64>,
        damping: Option<f64>,
        max_force: Option<f64>,
    ) -> PyResult<()> {
        let ps = particles
            .iter()
            .map(|&p| {
                let i = crate::convert::index(p, "drag particle")?;
                u32::try_from(i).map_err(|_| {
                    crate::error::invalid_index(format!("drag particle index {p} is out of range"))
                })
            })
            .collect::<PyResult<Vec<u32>>>()?;
        let t = vec3(&target, "target")?;
        self.with(py, "Simulation.set_drag", |s| {
            s.set_drag(&ps, &weights, t.into(), stiffness, damping, max_force)
        })
    }
    /// Moves the current drag's target (3,): the pointer moved.
    fn set_drag_target(
        &self,
        py: Python<'_>,
        target: PyArrayLikeDyn<'_, f64, AllowTypeChange>,
    ) -> PyResult<()> {
        let t = vec3(&target, "target")?;
        self.with(py, "Simulation.set_drag_target", |s| s.set_drag_target(t.into()))
    }
    /// Lets go of the drag (nothing happens without one).
    fn clear_drag(&self, py: Python<'_>) {
        self.lock(py).sim.clear_drag();
    }
    /// The current mouse spring, or None.
    #[getter]
    fn drag(&self, py: Python<'_>) -> PyResult<Option<Drag>> {
        let g = self.lock(py);
        let Some(d) = g.sim.drag() else { return Ok(None) };
        Ok(Some(Drag {
            particles: indices1_to_numpy(py, &d.particles).unbind(),
            weights: d.weights.clone().into_pyarray(py).unbind(),
            target: to_numpy_vec(py, &d.target).unbind(),
            point: to_numpy_vec(py, &d.point(&g.sim.state().x)).unbind(),
            stiffness: d.stiffness,
            damping: d.damping,
            max_force: d.max_force,
        }))
    }
    /// Back to the model's initial state (time 0, no steps), the drag let go; parameter
    /// changes (gravity, springs, contacts, pins) stay.
    fn reset(&self, py: Python<'_>) {
        self.lock(py).sim.reset();
    }
    /// Steps on from the current state with another integrator (a name or an option object).
    fn set_integrator(&self, py: Python<'_>, integrator: Bound<'_, PyAny>) -> PyResult<()> {
        let config = crate::options::integrator_config(&integrator)?;
        let warnings = self.with(py, "Simulation.set_integrator", |s| {
            s.set_integrator(config)?;
            Ok(s.setup_warnings())
        })?;
        for msg in warnings {
            warn(py, msg)?;
        }
        Ok(())
    }
    /// Gravity [m/s^2], (3,); settable.
    #[getter]
    fn get_gravity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy_vec(py, &self.lock(py).sim.model().gravity())
    }
    #[setter]
    fn set_gravity(&self, py: Python<'_>, g: PyArrayLikeDyn<'_, f64, AllowTypeChange>) -> PyResult<()> {
        let g = vec3(&g, "gravity")?;
        self.change(py, "Simulation.gravity", |s| s.set_gravity(g.into()))
    }
    /// Sets the stiffness and/or damping of every spring, or of the springs of body `body`
    /// (both ends in it); None keeps a value. Returns how many springs changed. The implicit
    /// solvers' cached factorisations are refreshed.
    #[pyo3(signature = (stiffness = None, damping = None, body = None))]
    fn set_spring_params(
        &self,
        py: Python<'_>,
        stiffness: Option<f64>,
        damping: Option<f64>,
        body: Option<i128>,
    ) -> PyResult<usize> {
        let which = match body {
            None => core::SpringSelection::All,
            Some(b) => core::SpringSelection::Body(crate::convert::index(b, "body")?),
        };
        self.change(py, "Simulation.set_spring_params", |s| s.set_spring_params(which, stiffness, damping))
    }
    /// The springs' stiffness now, (S,).
    #[getter]
    fn spring_stiffness<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.lock(py).sim.model().springs().stiffness.clone().into_pyarray(py)
    }
    /// The springs' damping now, (S,).
    #[getter]
    fn spring_damping<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.lock(py).sim.model().springs().damping.clone().into_pyarray(py)
    }
    /// Changes the contacts between soft bodies; None keeps a value. Returns the
    /// `{"stiffness", "damping", "friction"}` in force. `ValueError` without body collisions.
    #[pyo3(signature = (stiffness = None, damping = None, friction = None))]
    fn set_contact_params(
        &self,
        py: Python<'_>,
        stiffness: Option<f64>,
        damping: Option<f64>,
        friction: Option<f64>,
    ) -> PyResult<std::collections::BTreeMap<&'static str, f64>> {
        let update = core::ContactUpdate { stiffness, damping, friction };
        let [k, c, mu] =
            self.change(py, "Simulation.set_contact_params", |s| s.set_contact_params(update))?;
        Ok([("stiffness", k), ("damping", c), ("friction", mu)].into_iter().collect())
    }
    /// Pins `particle` at `position` (3,) or where it is, at rest.
    #[pyo3(signature = (particle, position = None))]
    fn pin(
        &self,
        py: Python<'_>,
        particle: i128,
        position: Option<PyArrayLikeDyn<'_, f64, AllowTypeChange>>,
    ) -> PyResult<()> {
        let p = crate::convert::index(particle, "particle")?;
        let at = position.map(|a| vec3(&a, "position")).transpose()?;
        self.change(py, "Simulation.pin", |s| s.pin(p, at.map(Into::into)))
    }
    /// Frees `particle`.
    fn unpin(&self, py: Python<'_>, particle: i128) -> PyResult<()> {
        let p = crate::convert::index(particle, "particle")?;
        self.change(py, "Simulation.unpin", |s| s.unpin(p))
    }
    /// Restores the pins as the model was built; returns how many particles changed.
    fn unpin_all(&self, py: Python<'_>) -> PyResult<usize> {
        self.change(py, "Simulation.unpin_all", |s| s.unpin_all())
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let g = self.lock(py);
        let s = &g.sim;
        format!(
            "Simulation(integrator={:?}, dt={:e}, t={}, steps={}, particles={})",
            s.integrator().name(),
            s.dt(),
            s.state().t,
            s.steps(),
            s.model().particle_count()
        )
    }
}
