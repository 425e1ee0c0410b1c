//! Python bindings of hooke-record: the native half of `hooke.Recorder` and
//! `hooke.read_recording` (the Python half adds the context manager and numpy shapes).

use std::collections::BTreeMap;
use std::path::PathBuf;

use hooke_record::{Compression, Draw};
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::error::record_to_py as to_py;
use crate::sim::Simulation;

/// Writes a simulation to an MCAP file (use `hooke.Recorder`, which wraps this).
// the MCAP writer (with its compressor contexts, raw C pointers) lives on the recorder's writer
// thread; the recorder itself may be used and dropped on any Python thread
#[pyclass(module = "hooke._native")]
pub struct NativeRecorder {
    inner: hooke_record::Recorder,
}

#[pymethods]
impl NativeRecorder {
    /// `draw`: the scene's parts by name (`None`: the default, `("surfaces", "loose_springs")`).
    #[new]
    #[pyo3(signature = (path, sim, compression = Some("zstd"), draw = None))]
    fn new(
        path: PathBuf,
        sim: PyRef<'_, Simulation>,
        compression: Option<&str>,
        draw: Option<Vec<String>>,
    ) -> PyResult<Self> {
        crate::error::guarded("Recorder()", || {
            let compression = Compression::from_name(compression).map_err(to_py)?;
            let draw = match draw {
                Some(names) => Draw::from_names(&names).map_err(to_py)?,
                None => Draw::DEFAULT,
            };
            Ok(Self {
                inner: hooke_record::Recorder::create(&path, &sim.lock(sim.py()).sim, compression, draw)
                    .map_err(to_py)?,
            })
        })
    }
    /// Logs the simulation's current state (with a scene update if at most 60 per simulated
    /// second allow, or `force_scene`).
    #[pyo3(signature = (sim, force_scene = false))]
    fn log(&mut self, sim: PyRef<'_, Simulation>, force_scene: bool) -> PyResult<()> {
        let mut g = sim.lock(sim.py());
        crate::error::guarded("Recorder.log", || self.inner.log(&mut g.sim, force_scene).map_err(to_py))
    }
    /// Writes only a scene update of the current state.
    fn log_scene(&mut self, sim: PyRef<'_, Simulation>) -> PyResult<()> {
        crate::error::guarded("Recorder.log_scene", || {
            self.inner.log_scene(&sim.lock(sim.py()).sim).map_err(to_py)
        })
    }
    /// Whether the last logged frame carried a scene update.
    #[getter]
    fn last_frame_has_scene(&self) -> bool {
        self.inner.last_frame_has_scene()
    }
    /// Writes the summary and closes the file (idempotent).
    fn finish(&mut self) -> PyResult<()> {
        crate::error::guarded("Recorder.finish", || self.inner.finish().map_err(to_py))
    }
    /// Frames logged so far.
    #[getter]
    fn frames(&self) -> u64 {
        self.inner.frames()
    }
    /// The step count of the last logged state (None before the first).
    #[getter]
    fn last_logged_step(&self) -> Option<u64> {
        self.inner.last_logged_step()
    }
    /// Whether the file is finished.
    #[getter]
    fn closed(&self) -> bool {
        self.inner.is_closed()
    }
    /// The file being written.
    #[getter]
    fn path(&self) -> PathBuf {
        self.inner.path().to_path_buf()
    }
}

/// What [`read_recording_raw`] returns: times, flat positions, energy series, metadata and
/// why the read stopped early (if it did).
type RawRecording<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyDict>,
    Bound<'py, PyDict>,
    Option<String>,
);

/// Reads a recording into `(times, positions (T, 3N) flat, energy dict, metadata dict, truncated)`.
#[pyfunction]
pub fn read_recording_raw<'py>(py: Python<'py>, path: PathBuf) -> PyResult<RawRecording<'py>> {
    let rec =
        crate::error::guard("read_recording", || py.detach(|| hooke_record::read(&path)))?.map_err(to_py)?;
    let flat: Vec<f64> = rec.positions.iter().flatten().copied().collect();
    let energy = PyDict::new(py);
    for (k, v) in rec.energy {
        energy.set_item(k, v.into_pyarray(py))?;
    }
    let meta = PyDict::new(py);
    for (k, v) in rec.metadata {
        meta.set_item(k, v)?;
    }
    let counts: BTreeMap<String, String> =
        rec.message_counts.iter().map(|(k, v)| (k.clone(), v.to_string())).collect();
    meta.set_item("_message_counts", counts)?;
    Ok((rec.times.into_pyarray(py), flat.into_pyarray(py), energy, meta, rec.truncated))
}
