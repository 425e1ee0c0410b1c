//! Recording simulations to MCAP with Foxglove schemas, and reading them back. Pure Rust (no
//! Python here): [`Recorder`] writes, [`read`] reads.
//!
//! Channels (see API.md, "Recordings"):
//! - `/hooke/particles`: `foxglove.PointCloud` with float64 `x`, `y`, `z`: the exact positions.
//! - `/hooke/scene`: `foxglove.SceneUpdate`: springs as a line list (those not drawn by a
//!   body's surface), body surfaces as triangle lists, obstacles as primitives, coloured by
//!   body; at most [`SCENE_RATE`] updates per simulated second, and always the first frame.
//! - `/hooke/energy`: JSON `{t, kinetic, spring, gravity, contact, total, contacts, iterations, residual}`.
//! - `/tf`: `foxglove.FrameTransforms` from the z-up frame `map` to hooke's y-up `world`.
//!
//! The metadata record `hooke` (version, integrator, dt, counts) and `hooke.topology` (springs,
//! masses, pinned flags, as JSON) come first, so a recording is self-describing and a file
//! whose writer died still says what it holds.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use foxglove::Encode;
use foxglove::schemas::{
    Color, CubePrimitive, FrameTransform, FrameTransforms, LinePrimitive, PackedElementField, PointCloud,
    Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, TriangleListPrimitive, Vector3,
    line_primitive, packed_element_field,
};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, SyncSender, channel, sync_channel};
use std::thread::JoinHandle;

use hooke_core::{Model, Shape, Simulation};

/// Errors of recording and reading, naming the file.
#[derive(Debug)]
pub enum RecordError {
    /// The file could not be created, written or read.
    Io(PathBuf, std::io::Error),
    /// The file is not a valid (or not a hooke) MCAP recording.
    Invalid(PathBuf, String),
}

impl std::fmt::Display for RecordError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Io(p, e) => write!(f, "{}: {e}", p.display()),
            Self::Invalid(p, e) => write!(f, "{}: {e}", p.display()),
        }
    }
}

impl std::error::Error for RecordError {}

impl RecordError {
    /// An error of the mcap writer: its I/O errors (a full disk: ENOSPC) stay I/O errors, with
    /// their errno, so that Python sees `OSError`; the rest mean the data was refused.
    fn from_mcap(path: &Path, e: mcap::McapError) -> Self {
        match e {
            mcap::McapError::Io(io) => Self::Io(path.to_path_buf(), io),
            other => Self::Invalid(path.to_path_buf(), other.to_string()),
        }
    }
}

/// Chunk compression of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// zstd (the default).
    Zstd,
    /// lz4.
    Lz4,
    /// No compression.
    None,
}

impl Compression {
    /// Parses "zstd", "lz4" or "none".
    pub fn from_name(name: Option<&str>) -> Result<Self, String> {
        match name {
            Some("zstd") => Ok(Self::Zstd),
            Some("lz4") => Ok(Self::Lz4),
            None | Some("none") => Ok(Self::None),
            Some(other) => Err(format!("unknown compression {other:?}; expected one of: zstd, lz4, None")),
        }
    }
}

const TOPICS: [&str; 4] = ["/hooke/particles", "/hooke/scene", "/hooke/energy", "/tf"];

/// The JSON schema of the energy channel.
const ENERGY_SCHEMA: &str = r#"{"type":"object","title":"hooke.Energy","properties":{"t":{"type":"number"},"kinetic":{"type":"number"},"spring":{"type":"number"},"gravity":{"type":"number"},"contact":{"type":"number"},"total":{"type":"number"},"contacts":{"type":"integer"},"iterations":{"type":"integer"},"residual":{"type":"number"}}}"#;

/// Writes a simulation's states to an MCAP file. The calling thread only copies the state
/// and computes the energies; a writer thread encodes, compresses and writes, so recording
/// costs the simulation little.
pub struct Recorder {
    path: PathBuf,
    /// Frames to the writer thread (bounded: a slow disk slows the logging, it does not fill
    /// memory).
    frames_tx: Option<SyncSender<Frame>>,
    /// Point cloud buffers the writer is done with, for the next frames (no allocation per
    /// frame); in a mutex only so that a recorder is `Sync` (Python may drop it on any thread).
    spare_rx: std::sync::Mutex<Receiver<Vec<u8>>>,
    writer: Option<JoinHandle<Result<(), RecordError>>>,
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

/// The files being written by a recorder of this process (canonical paths), so that a
/// second recorder on an open file is refused instead of truncating the first one's frames.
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
fn claim(path: &Path) -> Result<PathBuf, RecordError> {
    let key = open_key(path);
    let mut open = OPEN.lock().unwrap_or_else(|e| e.into_inner());
    if open.contains(&key) {
        return Err(RecordError::Invalid(
            path.to_path_buf(),
            "another Recorder of this process is writing this file; close it first (a second one would \
             overwrite its frames)"
                .into(),
        ));
    }
    open.push(key.clone());
    Ok(key)
}

fn release(key: &Path) {
    let mut open = OPEN.lock().unwrap_or_else(|e| e.into_inner());
    open.retain(|k| k != key);
}

/// One frame for the writer thread.
struct Frame {
    t: f64,
    /// The positions as the point cloud's `data`, after [`CLOUD_ROOM`] bytes for the
    /// message's other fields ([`fill_cloud`]): the only copy of the state a frame makes on
    /// the simulation's thread, into a buffer the writer handed back, and the writer sends
    /// the message from this buffer without copying the positions again.
    cloud: Vec<u8>,
    /// The energy message; `None` for a scene-only frame (which writes no point cloud).
    energy: Option<String>,
    scene: bool,
}

/// Field number of `PointCloud.data` (the last field of foxglove's `PointCloud`).
const CLOUD_DATA_FIELD: u64 = 6;

/// Appends `v` as a protobuf varint.
fn put_varint(buf: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        buf.push((v as u8) | 0x80);
        v >>= 7;
    }
    buf.push(v as u8);
}

/// Wire type 2 (length-delimited) key of field `field`.
const fn len_key(field: u64) -> u64 {
    (field << 3) | 2
}

/// Bytes of `v` as a protobuf varint.
fn varint_len(v: u64) -> usize {
    (64 - (v | 1).leading_zeros() as usize).div_ceil(7)
}

/// Appends the key and the length of a length-delimited field (its bytes come next).
fn put_len_field(buf: &mut Vec<u8>, field: u64, len: usize) {
    put_varint(buf, len_key(field));
    put_varint(buf, len as u64);
}

/// Encoded size of a `Point3` message (prost leaves out zero coordinates).
fn point_len(p: &nalgebra::Vector3<f64>) -> usize {
    9 * ((p.x != 0.0) as usize + (p.y != 0.0) as usize + (p.z != 0.0) as usize)
}

/// Encoded size of `points` as the repeated `Point3` field (one key and length per point).
fn points_field_len(points: &[nalgebra::Vector3<f64>]) -> usize {
    points.iter().map(|p| 2 + point_len(p)).sum()
}

/// Appends `points` as the repeated `Point3` field `field`, byte for byte as prost does.
fn put_points(buf: &mut Vec<u8>, field: u64, points: &[nalgebra::Vector3<f64>]) {
    let key = len_key(field) as u8; // fields below 16: a one-byte key
    for p in points {
        buf.push(key);
        buf.push(point_len(p) as u8); // at most 27: a one-byte length
        for (tag, c) in [(0x09u8, p.x), (0x11, p.y), (0x19, p.z)] {
            if c != 0.0 {
                buf.push(tag);
                buf.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
}

/// The packed `fixed32` field `field` of `indices`, encoded once (topology never changes).
fn indices_field(field: u64, indices: &[u32]) -> Vec<u8> {
    let mut buf = Vec::with_capacity(16 + 4 * indices.len());
    if indices.is_empty() {
        return buf; // prost leaves an empty packed field out
    }
    put_len_field(&mut buf, field, 4 * indices.len());
    for i in indices {
        buf.extend_from_slice(&i.to_le_bytes());
    }
    buf
}

/// Bytes kept in front of the positions in a frame's buffer for the point cloud's other
/// fields (which take about 110: [`cloud_header`]).
const CLOUD_ROOM: usize = 192;

/// Writes positions `x` into `buf` as the `data` of a point cloud message, after
/// [`CLOUD_ROOM`] bytes. A buffer handed back by the writer already has the size, so nothing
/// is allocated or zeroed: one pass over `x`.
fn fill_cloud(buf: &mut Vec<u8>, x: &[nalgebra::Vector3<f64>]) {
    let len = CLOUD_ROOM + 24 * x.len();
    if buf.len() != len {
        buf.clear();
        buf.resize(len, 0);
    }
    for (out, p) in buf[CLOUD_ROOM..].chunks_exact_mut(24).zip(x) {
        out[..8].copy_from_slice(&p.x.to_le_bytes());
        out[8..16].copy_from_slice(&p.y.to_le_bytes());
        out[16..].copy_from_slice(&p.z.to_le_bytes());
    }
}

/// The positions of a buffer [`fill_cloud`] wrote, into `out` (cleared first).
fn cloud_positions(cloud: &[u8], out: &mut Vec<nalgebra::Vector3<f64>>) {
    let f = |b: &[u8]| f64::from_le_bytes(b.try_into().expect("8 bytes"));
    out.clear();
    out.extend(
        cloud[CLOUD_ROOM..]
            .chunks_exact(24)
            .map(|c| nalgebra::Vector3::new(f(&c[..8]), f(&c[8..16]), f(&c[16..]))),
    );
}

/// Encodes the fields of the `/hooke/particles` message of `n` points at `stamp` that come
/// before the positions into `head` (cleared first): the other fields through prost, then the
/// key and length of `data`. These bytes followed by the positions are those of encoding the
/// whole `PointCloud` (prost writes fields in field-number order and `data` is the last; a
/// test checks them against prost and the protobuf library's encoding).
fn cloud_header(head: &mut Vec<u8>, n: usize, stamp: Timestamp) {
    head.clear();
    let field = |name: &str, offset| PackedElementField {
        name: name.into(),
        offset,
        r#type: packed_element_field::NumericType::Float64 as i32,
    };
    let header = PointCloud {
        timestamp: Some(stamp),
        frame_id: "world".into(),
        pose: identity_pose(),
        point_stride: 24,
        fields: vec![field("x", 0), field("y", 8), field("z", 16)],
        data: Default::default(),
    };
    header.encode(head).expect("encoding into a Vec cannot fail");
    if n > 0 {
        // prost leaves an empty `bytes` field out
        put_len_field(head, CLOUD_DATA_FIELD, 24 * n);
    }
}

/// The zstd level of recordings: -1, zstd's first fast level. Positions are float64 whose low
/// mantissa bytes are noise. On the positions of cloth-128 (128 x 128 particles, the recording
/// benchmark's scene) level 1 shrinks a frame by 27% at 0.3 s and 5% at 1 s, level -1 by 25%
/// and 0%, in a third to a tenth of level 1's time (0.6 against 1.8 ms, 0.04 against 0.36 ms
/// a frame); at rest (t = 0) both shrink it fifty-fold in 0.4 ms.
const ZSTD_LEVEL: i32 = -1;

/// The lz4 level of recordings (lz4's fast mode).
const LZ4_LEVEL: u32 = 1;

/// `level` as `mcap::WriteOptions::compression_level` takes it. mcap 0.26 takes the level as
/// a `u32` and hands zstd `level as i32`, so a negative level goes through as its two's
/// complement (the round trip of `as` between `i32` and `u32` is exact); the tests check that
/// such chunks are written, compressed, and read back.
fn zstd_level_option(level: i32) -> u32 {
    level as u32
}

/// Scene updates per simulated second at most (positions are logged at every frame).
pub const SCENE_RATE: f64 = 60.0;

fn timestamp(t: f64) -> (Timestamp, u64) {
    let ns = (t.max(0.0) * 1e9).round() as u64;
    (Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32), ns)
}

fn identity_pose() -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3 { x: 0.0, y: 0.0, z: 0.0 }),
        orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
    })
}

/// A colour per body (and one for loose springs), from a fixed palette.
fn color(k: usize) -> Color {
    const PALETTE: [(f64, f64, f64); 6] = [
        (0.12, 0.47, 0.71),
        (1.0, 0.5, 0.05),
        (0.17, 0.63, 0.17),
        (0.84, 0.15, 0.16),
        (0.58, 0.4, 0.74),
        (0.55, 0.34, 0.29),
    ];
    let (r, g, b) = PALETTE[k % PALETTE.len()];
    Color { r, g, b, a: 1.0 }
}

/// The writer thread's side: the MCAP writer and what it needs to draw scenes.
struct Sink {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    channels: [u16; 4],
    sequence: u32,
    model: Arc<Model>,
    /// What the scene updates draw, encoded up to the positions.
    scene: SceneEncoder,
    buf: Vec<u8>,
    /// Where written frames' buffers go back to the recorder.
    spare_tx: Sender<Vec<u8>>,
    /// The positions of a scene update's frame, reused.
    positions: Vec<nalgebra::Vector3<f64>>,
}

impl Sink {
    fn create(
        path: &Path,
        compression: Compression,
        metadata: Vec<(String, BTreeMap<String, String>)>,
        model: Arc<Model>,
        spare_tx: Sender<Vec<u8>>,
    ) -> Result<Self, RecordError> {
        let io = |e: std::io::Error| RecordError::Io(path.to_path_buf(), e);
        let mcap_err = |e: mcap::McapError| RecordError::from_mcap(path, e);
        let file = File::create(path).map_err(io)?;
        let (compression, level) = match compression {
            Compression::Zstd => (Some(mcap::Compression::Zstd), zstd_level_option(ZSTD_LEVEL)),
            Compression::Lz4 => (Some(mcap::Compression::Lz4), LZ4_LEVEL),
            Compression::None => (None, 0),
        };
        let mut w = mcap::WriteOptions::new()
            .compression(compression)
            .profile("")
            .library(format!("hooke {}", env!("CARGO_PKG_VERSION")))
            .chunk_size(Some(256 * 1024))
            .compression_level(level)
            // zstd on the writer thread itself: its default, a worker per core, only competes
            // with the simulation's threads for the same cores (a chunk is one job anyway)
            .compression_threads(0)
            .create(BufWriter::new(file))
            .map_err(mcap_err)?;
        for (name, metadata) in metadata {
            w.write_metadata(&mcap::records::Metadata { name, metadata }).map_err(mcap_err)?;
        }
        let mut schema = |s: Option<foxglove::Schema>| -> Result<u16, RecordError> {
            let s = s.expect("foxglove schemas are known");
            w.add_schema(&s.name, &s.encoding, &s.data).map_err(mcap_err)
        };
        let s_cloud = schema(PointCloud::get_schema())?;
        let s_scene = schema(SceneUpdate::get_schema())?;
        let s_tf = schema(FrameTransforms::get_schema())?;
        let s_energy =
            w.add_schema("hooke.Energy", "jsonschema", ENERGY_SCHEMA.as_bytes()).map_err(mcap_err)?;
        let none = BTreeMap::new();
        let pb = PointCloud::get_message_encoding();
        let channels = [
            w.add_channel(s_cloud, TOPICS[0], &pb, &none).map_err(mcap_err)?,
            w.add_channel(s_scene, TOPICS[1], &pb, &none).map_err(mcap_err)?,
            w.add_channel(s_energy, TOPICS[2], "json", &none).map_err(mcap_err)?,
            w.add_channel(s_tf, TOPICS[3], &pb, &none).map_err(mcap_err)?,
        ];
        let scene = SceneEncoder::new(&model);
        Ok(Self {
            path: path.to_path_buf(),
            writer: w,
            channels,
            sequence: 0,
            model,
            scene,
            buf: Vec::new(),
            spare_tx,
            positions: Vec::new(),
        })
    }

    fn write(&mut self, channel: usize, log_time: u64, encoded: Option<&[u8]>) -> Result<(), RecordError> {
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[channel],
            sequence: self.sequence,
            log_time,
            publish_time: log_time,
        };
        let bytes = encoded.unwrap_or(&self.buf[..]);
        self.writer.write_to_known_channel(&header, bytes).map_err(|e| RecordError::from_mcap(&self.path, e))
    }

    fn encode<M: Encode>(&mut self, msg: &M) {
        self.buf.clear();
        msg.encode(&mut self.buf).expect("encoding into a Vec cannot fail");
    }

    fn frame(&mut self, mut f: Frame) -> Result<(), RecordError> {
        let (stamp, ns) = timestamp(f.t);
        if f.scene {
            cloud_positions(&f.cloud, &mut self.positions);
            self.scene.encode(&mut self.buf, &self.model, &self.positions, stamp);
            self.write(1, ns, None)?;
        }
        let Some(energy) = &f.energy else {
            let _ = self.spare_tx.send(f.cloud);
            return Ok(());
        };
        // the message's other fields go in front of the positions, in the room left for them
        cloud_header(&mut self.buf, (f.cloud.len() - CLOUD_ROOM) / 24, stamp);
        let start = CLOUD_ROOM.checked_sub(self.buf.len()).expect("CLOUD_ROOM holds the cloud's header");
        f.cloud[start..CLOUD_ROOM].copy_from_slice(&self.buf);
        self.write(0, ns, Some(&f.cloud[start..]))?;
        self.write(2, ns, Some(energy.as_bytes()))?;
        let tf = FrameTransforms {
            transforms: vec![FrameTransform {
                timestamp: Some(stamp),
                parent_frame_id: "map".into(),
                child_frame_id: "world".into(),
                translation: Some(Vector3 { x: 0.0, y: 0.0, z: 0.0 }),
                // +90 degrees about x: hooke's y-up world shows upright in the z-up 3D panel
                rotation: Some(Quaternion {
                    x: std::f64::consts::FRAC_1_SQRT_2,
                    y: 0.0,
                    z: 0.0,
                    w: std::f64::consts::FRAC_1_SQRT_2,
                }),
            }],
        };
        self.encode(&tf);
        self.write(3, ns, None)?;
        self.sequence += 1;
        // the recorder may be gone (finishing): then the buffer is simply dropped
        let _ = self.spare_tx.send(f.cloud);
        Ok(())
    }

    fn finish(mut self) -> Result<(), RecordError> {
        self.writer.finish().map(|_| ()).map_err(|e| RecordError::from_mcap(&self.path, e))
    }
}

impl Recorder {
    /// Creates (or overwrites) `path` and writes the metadata of `sim`'s model.
    pub fn create(path: &Path, sim: &Simulation, compression: Compression) -> Result<Self, RecordError> {
        let key = claim(path)?;
        Self::create_claimed(path, sim, compression, key.clone()).inspect_err(|_| release(&key))
    }

    fn create_claimed(
        path: &Path,
        sim: &Simulation,
        compression: Compression,
        key: PathBuf,
    ) -> Result<Self, RecordError> {
        let model = sim.model();
        let mut meta = BTreeMap::new();
        meta.insert("version".to_string(), env!("CARGO_PKG_VERSION").to_string());
        meta.insert("integrator".to_string(), sim.integrator().name().to_string());
        meta.insert("dt".to_string(), format!("{:e}", sim.dt()));
        meta.insert("particle_count".to_string(), model.particle_count().to_string());
        meta.insert("spring_count".to_string(), model.spring_count().to_string());
        meta.insert("body_count".to_string(), model.bodies().len().to_string());
        meta.insert("obstacle_count".to_string(), model.obstacles().len().to_string());
        meta.insert("obstacle_mesh_count".to_string(), model.obstacle_meshes().len().to_string());
        meta.insert("spring_law".to_string(), model.spring_law().name().to_string());
        let mut topo = BTreeMap::new();
        let json = |v: serde_json::Value| v.to_string();
        topo.insert("springs".to_string(), json(serde_json::json!(model.springs().ends)));
        topo.insert("masses".to_string(), json(serde_json::json!(model.masses())));
        topo.insert("fixed".to_string(), json(serde_json::json!(model.fixed())));
        topo.insert("rest_lengths".to_string(), json(serde_json::json!(model.springs().rest_length)));
        let bodies: Vec<_> = model
            .bodies()
            .iter()
            .map(|b| {
                let mut body =
                    serde_json::json!({"particles": b.particles, "triangles": b.surface_triangles});
                if !b.tets.is_empty() {
                    body["tets"] = serde_json::json!(b.tets);
                }
                if let Some(e) = &b.embedding {
                    // the triangles index the embedded surface: vertex v = sum_k w[v][k] x[particles[tets[t[v]][k]]]
                    body["embedding"] =
                        serde_json::json!({"tet_indices": e.tet_indices, "weights": e.weights});
                }
                body
            })
            .collect();
        topo.insert("bodies".to_string(), json(serde_json::Value::Array(bodies)));
        let metadata = vec![("hooke".to_string(), meta), ("hooke.topology".to_string(), topo)];
        let model = Arc::new(model.clone());
        // The MCAP writer holds C compressor contexts, which cannot move between threads: it
        // is created on the writer thread, which reports whether that worked before any frame.
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<(), RecordError>>();
        let (frames_tx, frames_rx) = sync_channel::<Frame>(4);
        let (spare_tx, spare_rx) = channel::<Vec<u8>>();
        let owned = path.to_path_buf();
        let writer = std::thread::Builder::new()
            .name("hooke-recorder".into())
            .spawn(move || -> Result<(), RecordError> {
                let mut sink = match Sink::create(&owned, compression, metadata, model, spare_tx) {
                    Ok(sink) => {
                        let _ = ready_tx.send(Ok(()));
                        sink
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return Ok(());
                    }
                };
                for frame in frames_rx {
                    sink.frame(frame)?;
                }
                sink.finish()
            })
            .map_err(|e| RecordError::Io(path.to_path_buf(), e))?;
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(e),
            Err(_) => return Err(RecordError::Invalid(path.to_path_buf(), "the writer thread died".into())),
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
            open_key: Some(key),
        })
    }

    /// Refuses a simulation other than the one the file was created for (by its size).
    fn check_sim(&self, sim: &Simulation) -> Result<(), RecordError> {
        let n = sim.model().particle_count();
        if n != self.particle_count {
            return Err(RecordError::Invalid(
                self.path.clone(),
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

    fn send(&mut self, frame: Frame) -> Result<(), RecordError> {
        let Some(tx) = &self.frames_tx else {
            return Err(RecordError::Invalid(self.path.clone(), "the recorder is closed".into()));
        };
        if tx.send(frame).is_err() {
            // the writer stopped on an error: finish() reports it
            self.finish()?;
            return Err(RecordError::Invalid(self.path.clone(), "the writer thread stopped".into()));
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
    pub fn log_scene(&mut self, sim: &Simulation) -> Result<(), RecordError> {
        self.check_sim(sim)?;
        let t = sim.state().t;
        let cloud = self.positions(sim);
        self.send(Frame { t, cloud, energy: None, scene: true })?;
        self.last_scene = Some(t);
        Ok(())
    }

    /// Logs the current state of `sim` on every channel (the scene only if [`SCENE_RATE`]
    /// allows, or `force_scene`).
    pub fn log(&mut self, sim: &mut Simulation, force_scene: bool) -> Result<(), RecordError> {
        self.check_sim(sim)?;
        // the contacts and contact energy of this state, not of the last step's start (the next
        // step reuses the detection)
        let e = sim.energy().map_err(|e| RecordError::Invalid(self.path.clone(), e.to_string()))?;
        let contacts = sim.contact_count();
        let (state, s) = (sim.state(), sim.last_step());
        let scene = force_scene || self.last_scene.is_none_or(|t| state.t - t >= 1.0 / SCENE_RATE - 1e-12);
        let energy = serde_json::json!({
            "t": state.t, "kinetic": e.kinetic, "spring": e.spring, "gravity": e.gravity, "contact": e.contact,
            "total": e.total(), "contacts": contacts, "iterations": s.iterations, "residual": s.residual,
        })
        .to_string();
        let cloud = self.positions(sim);
        self.send(Frame { t: state.t, cloud, energy: Some(energy), scene })?;
        self.last_frame_time = Some(state.t);
        if scene {
            self.last_scene = Some(state.t);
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
    pub fn finish(&mut self) -> Result<(), RecordError> {
        self.frames_tx = None; // ends the writer's loop
        let result = match self.writer.take() {
            Some(handle) => handle.join().unwrap_or_else(|_| {
                Err(RecordError::Invalid(self.path.clone(), "the writer thread panicked".into()))
            }),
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

fn point(p: &nalgebra::Vector3<f64>) -> foxglove::schemas::Point3 {
    foxglove::schemas::Point3 { x: p.x, y: p.y, z: p.z }
}

/// The springs to draw as lines: those with an end outside every body that has a surface
/// (a cloth's springs are drawn by its triangles).
fn line_springs(model: &Model) -> Vec<u32> {
    let mut covered = vec![false; model.particle_count()];
    for b in model.bodies().iter().filter(|b| !b.surface_triangles.is_empty()) {
        for &p in &b.particles {
            covered[p as usize] = true;
        }
    }
    (0..model.spring_count() as u32)
        .filter(|&s| {
            let [i, j] = model.springs().ends[s as usize];
            !(covered[i as usize] && covered[j as usize])
        })
        .collect()
}

/// What the scene updates draw, with everything that does not change from frame to frame
/// (styles, poses, the index lists) encoded once: a scene update is then its entities'
/// headers, the points written straight from the positions, and these bytes. The result is
/// byte for byte what prost writes for the same `SceneUpdate` (a test compares them), at
/// about one pass over the points instead of a `Point3` per point, the index lists rebuilt,
/// and prost's nested length passes.
struct SceneEncoder {
    meshes: Vec<MeshEntity>,
    /// Surface vertices of a body without an embedding (its particles), reused.
    scratch: Vec<nalgebra::Vector3<f64>>,
    /// One entity's header, reused.
    head: Vec<u8>,
}

/// A scene entity whose one primitive's points move with the particles.
struct MeshEntity {
    id: String,
    /// Its points: all particles (the line list of springs) or a body's surface vertices.
    body: Option<usize>,
    /// Field of the primitive in `SceneEntity` (lines 11, triangles 12).
    entity_field: u64,
    /// Field of the points in the primitive (lines 5, triangles 2).
    points_field: u64,
    /// The primitive's fields before its points (type, pose, thickness, ...).
    before: Vec<u8>,
    /// The primitive's fields after its points (colour, indices).
    after: Vec<u8>,
}

/// `SceneEntity.lines` and `LinePrimitive.points`, `SceneEntity.triangles` and
/// `TriangleListPrimitive.points`, `SceneUpdate.entities`, `LinePrimitive.indices`,
/// `TriangleListPrimitive.indices`.
const ENTITY_LINES: u64 = 11;
const LINE_POINTS: u64 = 5;
const LINE_INDICES: u64 = 8;
const ENTITY_TRIANGLES: u64 = 12;
const TRIANGLE_POINTS: u64 = 2;
const TRIANGLE_INDICES: u64 = 5;
const UPDATE_ENTITIES: u64 = 2;

/// The style of the springs' line list (its points and indices apart).
fn springs_line() -> LinePrimitive {
    LinePrimitive {
        r#type: line_primitive::Type::LineList as i32,
        pose: identity_pose(),
        thickness: 1.5,
        scale_invariant: true,
        color: Some(Color { r: 0.3, g: 0.3, b: 0.35, a: 0.8 }),
        ..Default::default()
    }
}

/// A body's triangle list, its points and indices apart.
fn body_triangles(k: usize) -> TriangleListPrimitive {
    TriangleListPrimitive { pose: identity_pose(), color: Some(color(k)), ..Default::default() }
}

fn encoded<M: Encode>(m: &M) -> Vec<u8> {
    let mut buf = Vec::new();
    m.encode(&mut buf).expect("encoding into a Vec cannot fail");
    buf
}

impl SceneEncoder {
    fn new(model: &Model) -> Self {
        let mut meshes = Vec::new();
        let springs = line_springs(model);
        if !springs.is_empty() {
            let style = springs_line();
            let ends = &model.springs().ends;
            let indices = springs.iter().flat_map(|&s| ends[s as usize]);
            let mut after = encoded(&LinePrimitive { color: style.color, ..Default::default() });
            after.extend(indices_field(LINE_INDICES, &indices.collect::<Vec<_>>()));
            meshes.push(MeshEntity {
                id: "springs".into(),
                body: None,
                entity_field: ENTITY_LINES,
                points_field: LINE_POINTS,
                before: encoded(&LinePrimitive { color: None, ..style }),
                after,
            });
        }
        for (k, body) in model.bodies().iter().enumerate() {
            if body.surface_triangles.is_empty() {
                continue;
            }
            let style = body_triangles(k);
            let mut after = encoded(&TriangleListPrimitive { color: style.color, ..Default::default() });
            let indices = body.surface_triangles.iter().flat_map(|t| t.iter().copied());
            after.extend(indices_field(TRIANGLE_INDICES, &indices.collect::<Vec<_>>()));
            meshes.push(MeshEntity {
                id: format!("body{k}"),
                body: Some(k),
                entity_field: ENTITY_TRIANGLES,
                points_field: TRIANGLE_POINTS,
                before: encoded(&TriangleListPrimitive { color: None, ..style }),
                after,
            });
        }
        Self { meshes, scratch: Vec::new(), head: Vec::new() }
    }

    /// Encodes the scene update of positions `x` at `stamp` into `buf` (cleared first).
    fn encode(&mut self, buf: &mut Vec<u8>, model: &Model, x: &[nalgebra::Vector3<f64>], stamp: Timestamp) {
        buf.clear();
        for m in &self.meshes {
            let embedded;
            let points: &[nalgebra::Vector3<f64>] = match m.body.map(|k| &model.bodies()[k]) {
                None => x,
                Some(b) if b.embedding.is_some() => {
                    embedded = b.surface_vertices(x);
                    &embedded
                }
                Some(b) => {
                    self.scratch.clear();
                    self.scratch.extend(b.particles.iter().map(|&p| x[p as usize]));
                    &self.scratch
                }
            };
            self.head.clear();
            entity(stamp, m.id.clone()).encode(&mut self.head).expect("encoding into a Vec cannot fail");
            let primitive = m.before.len() + points_field_len(points) + m.after.len();
            let entity = self.head.len()
                + varint_len(len_key(m.entity_field))
                + varint_len(primitive as u64)
                + primitive;
            buf.reserve(entity + 16);
            put_len_field(buf, UPDATE_ENTITIES, entity);
            buf.extend_from_slice(&self.head);
            put_len_field(buf, m.entity_field, primitive);
            buf.extend_from_slice(&m.before);
            put_points(buf, m.points_field, points);
            buf.extend_from_slice(&m.after);
        }
        // the obstacles: a few small entities, which prost encodes as they are
        SceneUpdate { deletions: vec![], entities: obstacle_entities(model, stamp) }
            .encode(buf)
            .expect("encoding into a Vec cannot fail");
    }
}

/// A scene entity with no primitives yet.
fn entity(stamp: Timestamp, id: String) -> SceneEntity {
    SceneEntity {
        timestamp: Some(stamp),
        frame_id: "world".into(),
        id,
        frame_locked: true,
        ..Default::default()
    }
}

/// The obstacles' entities.
/// The colour of every static obstacle.
const OBSTACLE_GREY: Color = Color { r: 0.6, g: 0.6, b: 0.6, a: 0.6 };

fn obstacle_entities(model: &Model, stamp: Timestamp) -> Vec<SceneEntity> {
    let mut entities = Vec::new();
    for (k, o) in model.obstacles().iter().enumerate() {
        let mut e = entity(stamp, format!("obstacle{k}"));
        match &o.shape {
            Shape::Sphere(s) => e.spheres.push(SpherePrimitive {
                pose: Some(Pose {
                    position: Some(Vector3 { x: s.center.x, y: s.center.y, z: s.center.z }),
                    orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
                }),
                size: Some(Vector3 { x: 2.0 * s.radius, y: 2.0 * s.radius, z: 2.0 * s.radius }),
                color: Some(OBSTACLE_GREY),
            }),
            Shape::Plane(p) => {
                // a thin slab whose top face is the plane: rotate +y onto the normal
                let q = nalgebra::UnitQuaternion::rotation_between(&nalgebra::Vector3::y(), &p.normal)
                    .unwrap_or_else(|| {
                        nalgebra::UnitQuaternion::from_axis_angle(
                            &nalgebra::Vector3::x_axis(),
                            std::f64::consts::PI,
                        )
                    });
                let c = p.point - p.normal * 0.005;
                e.cubes.push(CubePrimitive {
                    pose: Some(Pose {
                        position: Some(Vector3 { x: c.x, y: c.y, z: c.z }),
                        orientation: Some(Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }),
                    }),
                    size: Some(Vector3 { x: 10.0, y: 0.01, z: 10.0 }),
                    color: Some(OBSTACLE_GREY),
                })
            }
        }
        entities.push(e);
    }
    // the static meshes, as their triangles
    for (k, m) in model.obstacle_meshes().iter().enumerate() {
        let mut e = entity(stamp, format!("obstacle_mesh{k}"));
        e.triangles.push(TriangleListPrimitive {
            pose: identity_pose(),
            points: m.surface.vertices.iter().map(point).collect(),
            color: Some(OBSTACLE_GREY),
            indices: m.surface.triangles.iter().flat_map(|t| t.iter().copied()).collect(),
            ..Default::default()
        });
        entities.push(e);
    }
    entities
}

/// The scene of one frame built as prost messages: what [`SceneEncoder`] must write.
#[cfg(test)]
fn scene_update(model: &Model, x: &[nalgebra::Vector3<f64>], stamp: Timestamp) -> SceneUpdate {
    let mut entities = Vec::new();
    let springs = line_springs(model);
    if !springs.is_empty() {
        let mut e = entity(stamp, "springs".into());
        e.lines.push(LinePrimitive {
            points: x.iter().map(point).collect(),
            indices: springs.iter().flat_map(|&s| model.springs().ends[s as usize]).collect(),
            ..springs_line()
        });
        entities.push(e);
    }
    for (k, body) in model.bodies().iter().enumerate() {
        if body.surface_triangles.is_empty() {
            continue;
        }
        let mut e = entity(stamp, format!("body{k}"));
        e.triangles.push(TriangleListPrimitive {
            points: body.surface_vertices(x).iter().map(point).collect(),
            indices: body.surface_triangles.iter().flat_map(|t| t.iter().copied()).collect(),
            ..body_triangles(k)
        });
        entities.push(e);
    }
    entities.extend(obstacle_entities(model, stamp));
    SceneUpdate { deletions: vec![], entities }
}

/// What [`read`] returns.
#[derive(Debug, Default)]
pub struct Recording {
    /// Times of the frames [s].
    pub times: Vec<f64>,
    /// Positions per frame, flat `x y z` per particle.
    pub positions: Vec<Vec<f64>>,
    /// Energy series by name (`t`, `kinetic`, ..., `contacts`, `iterations`, `residual`).
    pub energy: BTreeMap<String, Vec<f64>>,
    /// The metadata records by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Why the read stopped early, for a file whose writer died (no summary, a cut-off chunk).
    pub truncated: Option<String>,
    /// Messages read per topic.
    pub message_counts: BTreeMap<String, u64>,
}

/// Reads a recording through the checked reader ([`crate::mcap_read`]). A file cut off
/// (its writer died) reads up to its last complete chunk that passes its CRC, with `truncated`
/// saying where it stopped; a corrupt file, one that is not MCAP, or one that is not a hooke
/// recording is an error naming the byte where the reader stopped trusting it.
pub fn read(path: &Path) -> Result<Recording, RecordError> {
    let invalid = |e: String| RecordError::Invalid(path.to_path_buf(), e);
    let bytes = std::fs::read(path).map_err(|e| RecordError::Io(path.to_path_buf(), e))?;
    let data = crate::mcap_read::read(&bytes).map_err(invalid)?;
    if !data.metadata.contains_key("hooke") {
        return Err(invalid(match &data.truncated {
            Some(why) => {
                format!("not a readable hooke recording (no \"hooke\" metadata before the cut: {why})")
            }
            None => "not a hooke recording (no \"hooke\" metadata)".into(),
        }));
    }
    let mut out = Recording { metadata: data.metadata, truncated: data.truncated, ..Recording::default() };
    for m in data.messages {
        *out.message_counts.entry(m.topic.clone()).or_default() += 1;
        match m.topic.as_str() {
            "/hooke/particles" => {
                let cloud = <PointCloud as foxglove::Decode>::decode(&m.data[..])
                    .map_err(|e| invalid(format!("bad PointCloud message: {e}")))?;
                if cloud.point_stride != 24 || cloud.data.len() % 24 != 0 {
                    return Err(invalid(format!(
                        "unexpected PointCloud layout (stride {}, {} bytes)",
                        cloud.point_stride,
                        cloud.data.len()
                    )));
                }
                let mut xs = Vec::with_capacity(cloud.data.len() / 8);
                for c in cloud.data.chunks_exact(8) {
                    xs.push(f64::from_le_bytes(c.try_into().expect("8 bytes")));
                }
                out.times.push(m.log_time as f64 * 1e-9);
                out.positions.push(xs);
            }
            "/hooke/energy" => {
                let v: serde_json::Value = serde_json::from_slice(&m.data)
                    .map_err(|e| invalid(format!("bad energy message: {e}")))?;
                if let Some(obj) = v.as_object() {
                    for (k, val) in obj {
                        out.energy.entry(k.clone()).or_default().push(val.as_f64().unwrap_or(f64::NAN));
                    }
                }
            }
            _ => {}
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hooke_core::ClothSpec;
    use hooke_core::mesh::shapes;

    /// A model with every kind of scene entity: loose springs (a rope), a cloth, a soft body
    /// drawn through an embedded surface, a sphere and a plane.
    fn model() -> Model {
        let mut b = hooke_core::ModelBuilder::new();
        b.add_cloth(&ClothSpec { rows: 5, cols: 4, ..Default::default() }).unwrap();
        b.add_rope([0.0, 1.5, 0.0], [1.0, 1.5, 0.0], 3, 1.0, 100.0, 0.1).unwrap();
        let tets = shapes::tet_box([1.0, 1.0, 1.0], [2, 2, 2]).unwrap();
        let surface = shapes::sphere(0.3, 1).unwrap();
        b.add_soft_body(&tets, 1000.0, 1e4, 1.0, Some(&surface)).unwrap();
        b.add_sphere([0.5, 0.6, 0.5], 0.3, 2e3, 2.0, 0.0).unwrap();
        b.add_plane([0.0, -0.5, 0.0], [0.0, 1.0, 0.0], 1e4, 1.0, 0.0).unwrap();
        b.build().unwrap()
    }

    #[test]
    fn scene_updates_are_byte_for_byte_what_prost_writes() {
        let model = model();
        let mut enc = SceneEncoder::new(&model);
        assert_eq!(enc.meshes.len(), 3, "springs, the cloth and the soft body");
        let x0 = model.initial_state().x.clone();
        // the rest pose (with exact zeros, which prost leaves out), a moved one, and odd values
        let moved: Vec<_> = x0
            .iter()
            .enumerate()
            .map(|(i, p)| p * 1.1 + nalgebra::Vector3::repeat(i as f64 * 1e-3))
            .collect();
        let mut odd = x0.clone();
        odd[0] = nalgebra::Vector3::new(-0.0, f64::NAN, 1e300);
        odd[1] = nalgebra::Vector3::new(f64::INFINITY, 0.0, -1e-300);
        let mut buf = Vec::new();
        for (x, t) in [(&x0, 0.0), (&moved, 0.5), (&odd, 1234.567)] {
            let (stamp, _) = timestamp(t);
            enc.encode(&mut buf, &model, x, stamp);
            let mut reference = Vec::new();
            scene_update(&model, x, stamp).encode(&mut reference).unwrap();
            assert_eq!(buf, reference);
            // and twice in a row: the reused buffers start afresh
            enc.encode(&mut buf, &model, x, stamp);
            assert_eq!(buf, reference);
        }
    }

    #[test]
    fn point_clouds_are_byte_for_byte_what_prost_writes() {
        let field = |name: &str, offset| PackedElementField {
            name: name.into(),
            offset,
            r#type: packed_element_field::NumericType::Float64 as i32,
        };
        let mut cloud = Vec::new();
        let mut head = Vec::new();
        for n in [0usize, 1, 5, 1000] {
            let x: Vec<_> =
                (0..n).map(|i| nalgebra::Vector3::new(i as f64, -0.0, 1.0 / (i as f64 + 0.3))).collect();
            for t in [0.0, 1e-4, 4.0e9] {
                let (stamp, _) = timestamp(t);
                fill_cloud(&mut cloud, &x);
                cloud_header(&mut head, n, stamp);
                assert!(head.len() <= CLOUD_ROOM);
                let mut ours = head.clone();
                ours.extend_from_slice(&cloud[CLOUD_ROOM..]);
                let data: Vec<u8> =
                    x.iter().flat_map(|p| [p.x, p.y, p.z]).flat_map(f64::to_le_bytes).collect();
                let reference = encoded(&PointCloud {
                    timestamp: Some(stamp),
                    frame_id: "world".into(),
                    pose: identity_pose(),
                    point_stride: 24,
                    fields: vec![field("x", 0), field("y", 8), field("z", 16)],
                    data: data.into(),
                });
                assert_eq!(ours, reference, "{n} points at {t}");
                let mut back = Vec::new();
                cloud_positions(&cloud, &mut back);
                assert_eq!(back, x);
            }
        }
    }

    #[test]
    fn varint_lengths() {
        for v in [0u64, 1, 127, 128, 16383, 16384, u32::MAX as u64, u64::MAX] {
            let mut buf = Vec::new();
            put_varint(&mut buf, v);
            assert_eq!(varint_len(v), buf.len(), "{v}");
        }
    }
}
