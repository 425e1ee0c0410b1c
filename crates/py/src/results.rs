//! The small result types of a simulation: `Energy`, `StepStats`, `Drag` and `Snapshot`.

use hooke_core as core;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

/// Energies of a state [J].
#[pyclass(module = "hooke._native", frozen, get_all)]
#[derive(Clone)]
pub struct Energy {
    /// Kinetic energy of the free particles.
    pub(crate) kinetic: f64,
    /// Elastic energy of springs and anchors.
    pub(crate) spring: f64,
    /// Gravitational potential energy (zero at y = 0 for gravity along -y).
    pub(crate) gravity: f64,
    /// Obstacle penalty (and contact) energy.
    pub(crate) contact: f64,
    /// The sum of the four.
    pub(crate) total: f64,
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
    pub(crate) iterations: u32,
    /// Final relative residual of an iterative solver (0 if none).
    pub(crate) residual: f64,
    /// Largest remaining constraint violation [m].
    pub(crate) constraint_error: f64,
    /// Particles penetrating an obstacle after the step, plus collision contacts found at its start.
    pub(crate) contacts: u32,
    /// Wall time spent in collision detection during the step [s].
    pub(crate) collision_seconds: f64,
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

impl Energy {
    pub(crate) fn values(&self) -> [f64; 5] {
        [self.kinetic, self.spring, self.gravity, self.contact, self.total]
    }
}

impl From<core::Energy> for Energy {
    fn from(e: core::Energy) -> Self {
        Self {
            kinetic: e.kinetic,
            spring: e.spring,
            gravity: e.gravity,
            contact: e.contact,
            total: e.total(),
        }
    }
}

/// The mouse spring of a simulation (`Simulation.drag`): `F = stiffness (target - point) -
/// damping (velocity of point)`, at most `max_force`, shared by `particles` by `weights`.
#[pyclass(module = "hooke._native", frozen, get_all)]
pub struct Drag {
    /// The grabbed point's particles.
    pub(crate) particles: Py<PyArray1<i64>>,
    /// Their weights (summing to 1).
    pub(crate) weights: Py<PyArray1<f64>>,
    /// Where the spring pulls [m], (3,).
    pub(crate) target: Py<PyArray1<f64>>,
    /// The grabbed point now [m], (3,).
    pub(crate) point: Py<PyArray1<f64>>,
    /// Stiffness [N/m].
    pub(crate) stiffness: f64,
    /// Damping [N s/m].
    pub(crate) damping: f64,
    /// Largest force [N].
    pub(crate) max_force: f64,
}

#[pymethods]
impl Drag {
    fn __repr__(&self) -> String {
        format!(
            "Drag(stiffness={:e}, damping={:e}, max_force={:e})",
            self.stiffness, self.damping, self.max_force
        )
    }
}

/// One consistent state of a simulation (`Simulation.snapshot()`), read in one go while
/// another thread may be stepping it.
#[pyclass(module = "hooke._native", frozen, get_all)]
pub struct Snapshot {
    /// Simulated time [s].
    pub(crate) time: f64,
    /// Steps taken.
    pub(crate) steps: u64,
    /// Positions [m], (N, 3).
    pub(crate) positions: Py<PyArray2<f64>>,
    /// Velocities [m/s], (N, 3).
    pub(crate) velocities: Py<PyArray2<f64>>,
    /// Energies of the state.
    pub(crate) energy: Py<Energy>,
}

#[pymethods]
impl Snapshot {
    fn __repr__(&self) -> String {
        format!("Snapshot(time={}, steps={})", self.time, self.steps)
    }
}
