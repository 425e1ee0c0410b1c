//! Python binding of hooke-record's live Foxglove server: the native half of
//! `hooke.LiveStream` (the Python half adds the context manager and `every`).

use std::path::PathBuf;

use hooke_record::{Compression, Draw, LiveSink, Recorder};
use pyo3::prelude::*;

use crate::error::record_to_py as to_py;
use crate::sim::Simulation;

/// Streams a simulation to Foxglove over WebSocket, and to an MCAP file if `path` is given
/// (use `hooke.LiveStream`, which wraps this).
#[pyclass(module = "hooke._native")]
pub struct NativeLiveStream {
    inner: Recorder,
    port: u16,
    url: String,
}

#[pymethods]
impl NativeLiveStream {
    /// Starts the server on `host`:`port` (0: a free port); `path`, `compression` and `draw`
    /// as for `Recorder`.
    #[new]
    #[pyo3(signature = (sim, port = 8765, host = "127.0.0.1", path = None, compression = Some("zstd"), draw = None))]
    fn new(
        py: Python<'_>,
        sim: PyRef<'_, Simulation>,
        port: i128,
        host: &str,
        path: Option<PathBuf>,
        compression: Option<&str>,
        draw: Option<Vec<String>>,
    ) -> PyResult<Self> {
        let port: u16 = crate::error::count("port", port)?;
        crate::error::guarded("LiveStream()", || {
            let compression = Compression::from_name(compression).map_err(to_py)?;
            let draw = match draw {
                Some(names) => Draw::from_names(&names).map_err(to_py)?,
                None => Draw::DEFAULT,
            };
            let live = py.detach(|| LiveSink::start(host, port)).map_err(to_py)?;
            let (port, url) = (live.port(), live.url().to_string());
            let file = path.as_deref().map(|p| (p, compression));
            let inner = Recorder::live(&sim.lock(py).sim, draw, live, file).map_err(to_py)?;
            Ok(Self { inner, port, url })
        })
    }
    /// Logs the simulation's current state (with a scene update if at most 60 per simulated
    /// second allow, or `force_scene`).
    #[pyo3(signature = (sim, force_scene = false))]
    fn log(&mut self, sim: PyRef<'_, Simulation>, force_scene: bool) -> PyResult<()> {
        let mut g = sim.lock(sim.py());
        crate::error::guarded("LiveStream.log", || self.inner.log(&mut g.sim, force_scene).map_err(to_py))
    }
    /// Writes only a scene update of the current state.
    fn log_scene(&mut self, sim: PyRef<'_, Simulation>) -> PyResult<()> {
        crate::error::guarded("LiveStream.log_scene", || {
            self.inner.log_scene(&sim.lock(sim.py()).sim).map_err(to_py)
        })
    }
    /// Whether the last logged frame carried a scene update.
    #[getter]
    fn last_frame_has_scene(&self) -> bool {
        self.inner.last_frame_has_scene()
    }
    /// Stops the server and finishes the file, if any (idempotent).
    fn finish(&mut self, py: Python<'_>) -> PyResult<()> {
        let inner = &mut self.inner;
        crate::error::guarded("LiveStream.close", || py.detach(|| inner.finish()).map_err(to_py))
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
    /// Whether the stream is closed.
    #[getter]
    fn closed(&self) -> bool {
        self.inner.is_closed()
    }
    /// The port the server listens on.
    #[getter]
    fn port(&self) -> u16 {
        self.port
    }
    /// `ws://host:port`.
    #[getter]
    fn url(&self) -> &str {
        &self.url
    }
}
