//! [`Recorder`]: logs a simulation's states. The calling thread only copies the state and
//! computes the energies; a writer thread (module `writer`) encodes, compresses and writes,
//! so recording costs the simulation little. A file recorder claims its file's canonical
//! path for the process, so that a second recorder on an open file is refused instead of
//! truncating the first one's frames.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender, channel, sync_channel};
use std::thread::JoinHandle;

use hooke_core::Simulation;

use crate::draw::Draw;
use crate::error::{Error, Result};
use crate::messages::{energy_json, fill_cloud};
use crate::sink::{Compression, McapSink, Sink};
use crate::writer::{Frame, FrameWriter};

/// Scene updates per simulated second at most (positions are logged at every frame).
pub const SCENE_RATE: f64 = 60.0;

/// Writes a simulation's states to a [`Sink`] (an MCAP file: [`Recorder::create`]).
pub struct Recorder {
    path: PathBuf,
    /// Frames to the writer thread (bounded: a slow disk slows the logging, it does not fill
    /// memory).
    frames_tx: Option<SyncSender<Frame>>,
    /// Point cloud buffers the writer is done with, for the next frames (no allocation per
    /// frame); in a mutex only so that a recorder is `Sync` (Python may drop it on any thread).
    spare_rx: std::sync::Mutex<Receiver<Vec<u8>>>,
    writer: Option<JoinHandle<Result<()>>>,
    frames: u64,
    last_logged_step: Option<u64>,
    /// Simulated time of the last scene update (the heavy message, logged at most
    /// [`SCENE_RATE`] times per simulated second).
    last_scene: Option<f64>,
    /// Simulated time of the last frame.
    last_frame_time: Option<f64>,
    /// The particle count of the simulation the file was created for: a recording holds one
    /// model, so logging another simulation is refused.
    particle_count: usize,
    /// The key of `path` in [`OPEN`], released when the file is finished.
    open_key: Option<PathBuf>,
}

/// The files being written by a recorder of this process (canonical paths).
static OPEN: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// `path` made absolute with its folder resolved (the file itself need not exist yet).
fn open_key(path: &Path) -> PathBuf {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    match (absolute.parent(), absolute.file_name()) {
        (Some(dir), Some(name)) => {
            std::fs::canonicalize(dir).map(|d| d.join(name)).unwrap_or_else(|_| absolute.clone())
        }
        _ => absolute,
    }
}

/// Claims `path` for a recorder, or says which recorder holds it.
pub(crate) fn claim(path: &Path) -> Result<PathBuf> {
    let key = open_key(path);
    let mut open = OPEN.lock().unwrap_or_else(|e| e.into_inner());
    if open.contains(&key) {
        return Err(Error::invalid(
            path,
            "another Recorder of this process is writing this file; close it first (a second one would \
             overwrite its frames)",
        ));
    }
    open.push(key.clone());
    Ok(key)
}

pub(crate) fn release(key: &Path) {
    let mut open = OPEN.lock().unwrap_or_else(|e| e.into_inner());
    open.retain(|k| k != key);
}

impl Recorder {
    /// Creates (or overwrites) the MCAP file `path` and writes the metadata of `sim`'s model;
    /// the scene updates draw what `draw` names ([`Draw::DEFAULT`]: what every recording drew
    /// before the option existed).
    pub fn create(path: &Path, sim: &Simulation, compression: Compression, draw: Draw) -> Result<Self> {
        let key = claim(path)?;
        let owned = path.to_path_buf();
        Self::start(path, sim, draw, Some(key.clone()), move || McapSink::create(&owned, compression))
            .inspect_err(|_| release(&key))
    }

    /// A recorder writing to the sink `make` creates on the writer thread (`target` names
    /// what it writes to, in errors). It claims no file: a sink that writes one claims it
    /// itself, or is built by a constructor that does ([`Recorder::create`], and with the
    /// feature `live` `Recorder::live`).
    pub fn with_sink<S, F>(target: &Path, sim: &Simulation, draw: Draw, make: F) -> Result<Self>
    where
        S: Sink + 'static,
        F: FnOnce() -> Result<S> + Send + 'static,
    {
        Self::start(target, sim, draw, None, make)
    }

    pub(crate) fn start<S, F>(
        path: &Path,
        sim: &Simulation,
        draw: Draw,
        key: Option<PathBuf>,
        make: F,
    ) -> Result<Self>
    where
        S: Sink + 'static,
        F: FnOnce() -> Result<S> + Send + 'static,
    {
        let metadata = crate::metadata::records(sim);
        let model = Arc::new(sim.model().clone());
        // The MCAP writer holds C compressor contexts, which cannot move between threads: it
        // is created on the writer thread, which reports whether that worked before any frame.
        let (ready_tx, ready_rx) = channel::<Result<()>>();
        let (frames_tx, frames_rx) = sync_channel::<Frame>(4);
        let (spare_tx, spare_rx) = channel::<Vec<u8>>();
        let writer = std::thread::Builder::new()
            .name("hooke-recorder".into())
            .spawn(move || -> Result<()> {
                let opened =
                    make().and_then(|sink| FrameWriter::new(sink, &metadata, model, &draw, spare_tx));
                let mut writer = match opened {
                    Ok(writer) => {
                        let _ = ready_tx.send(Ok(()));
                        writer
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return Ok(());
                    }
                };
                for frame in frames_rx {
                    writer.frame(frame)?;
                }
                writer.finish()
            })
            .map_err(|e| Error::io(path, e))?;
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(e),
            Err(_) => return Err(Error::invalid(path, "the writer thread died")),
        }
        Ok(Self {
            path: path.to_path_buf(),
            frames_tx: Some(frames_tx),
            spare_rx: std::sync::Mutex::new(spare_rx),
            writer: Some(writer),
            frames: 0,
            last_logged_step: None,
            last_scene: None,
            last_frame_time: None,
            particle_count: sim.model().particle_count(),
            open_key: key,
        })
    }

    /// Refuses a simulation other than the one the file was created for (by its size).
    fn check_sim(&self, sim: &Simulation) -> Result<()> {
        let n = sim.model().particle_count();
        if n != self.particle_count {
            return Err(Error::invalid(
                &self.path,
                format!(
                    "this recorder records a simulation of {} particles, not one of {n}: a recording holds one model",
                    self.particle_count
                ),
            ));
        }
        Ok(())
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Frames logged so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// The step count of the last logged state, if any.
    pub fn last_logged_step(&self) -> Option<u64> {
        self.last_logged_step
    }

    /// Whether the file is finished.
    pub fn is_closed(&self) -> bool {
        self.frames_tx.is_none()
    }

    fn send(&mut self, frame: Frame) -> Result<()> {
        let Some(tx) = &self.frames_tx else {
            return Err(Error::invalid(&self.path, "the recorder is closed"));
        };
        if tx.send(frame).is_err() {
            // the writer stopped on an error: finish() reports it
            self.finish()?;
            return Err(Error::invalid(&self.path, "the writer thread stopped"));
        }
        Ok(())
    }

    /// A copy of the state's positions ([`fill_cloud`]), in a buffer the writer is done with
    /// if there is one.
    fn positions(&mut self, sim: &Simulation) -> Vec<u8> {
        let spare = self.spare_rx.get_mut().ok().and_then(|rx| rx.try_recv().ok());
        let mut buf = spare.unwrap_or_default();
        fill_cloud(&mut buf, &sim.state().x);
        buf
    }

    /// Writes only a scene update of `sim`'s current state (for a final frame logged without one).
    pub fn log_scene(&mut self, sim: &Simulation) -> Result<()> {
        self.check_sim(sim)?;
        let t = sim.state().t;
        let cloud = self.positions(sim);
        self.send(Frame { t, cloud, energy: None, scene: true })?;
        self.last_scene = Some(t);
        Ok(())
    }

    /// Logs the current state of `sim` on every channel (the scene only if [`SCENE_RATE`]
    /// allows, or `force_scene`).
    pub fn log(&mut self, sim: &mut Simulation, force_scene: bool) -> Result<()> {
        self.check_sim(sim)?;
        // the contacts and contact energy of this state, not of the last step's start (the next
        // step reuses the detection)
        let e = sim.energy().map_err(|e| Error::invalid(&self.path, e.to_string()))?;
        let contacts = sim.contact_count();
        let (state, s) = (sim.state(), sim.last_step());
        let scene = force_scene || self.last_scene.is_none_or(|t| state.t - t >= 1.0 / SCENE_RATE - 1e-12);
        let energy = energy_json(state.t, &e, contacts, s);
        let t = state.t;
        let cloud = self.positions(sim);
        self.send(Frame { t, cloud, energy: Some(energy), scene })?;
        self.last_frame_time = Some(t);
        if scene {
            self.last_scene = Some(t);
        }
        self.frames += 1;
        self.last_logged_step = Some(sim.steps());
        Ok(())
    }

    /// Whether the last logged frame carried a scene update.
    pub fn last_frame_has_scene(&self) -> bool {
        self.last_scene.is_some() && self.last_scene == self.last_frame_time
    }

    /// Waits for the writer, writes the summary and closes the file (idempotent).
    pub fn finish(&mut self) -> Result<()> {
        self.frames_tx = None; // ends the writer's loop
        let result = match self.writer.take() {
            Some(handle) => handle
                .join()
                .unwrap_or_else(|_| Err(Error::invalid(&self.path, "the writer thread panicked"))),
            None => Ok(()),
        };
        if let Some(key) = self.open_key.take() {
            release(&key);
        }
        result
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        let _ = self.finish();
    }
}
