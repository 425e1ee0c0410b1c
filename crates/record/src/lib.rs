//! hooke-record: recording hooke simulations to MCAP with Foxglove schemas, and reading them
//! back exactly. Pure Rust; the Python bindings (`hooke._native`) only convert.
//!
//! Channels:
//! - `/hooke/particles`: `foxglove.PointCloud` with float64 `x`, `y`, `z`: the exact positions.
//! - `/hooke/scene`: `foxglove.SceneUpdate`: what [`Draw`] names (by default body surfaces as
//!   triangle lists and the springs no surface draws as a line list) and the obstacles,
//!   coloured by body; at most [`SCENE_RATE`] updates per simulated second, and always the
//!   first frame.
//! - `/hooke/energy`: JSON `{t, kinetic, spring, gravity, contact, total, contacts, iterations, residual}`.
//! - `/tf`: `foxglove.FrameTransforms` from the z-up frame `map` to hooke's y-up `world`.
//!
//! The metadata records `hooke` and `hooke.topology` come first (module `metadata`).
//!
//! Modules, each using only those listed before it:
//! - [`error`]: [`Error`], the one error type.
//! - [`draw`]: [`Draw`], the scene's parts by name.
//! - [`sink`]: the [`Sink`] trait, [`McapSink`] and [`Compression`].
//! - `proto`: the hand-written protobuf pieces of the per-frame encoders.
//! - `messages`: point cloud, energy and `/tf` messages, the topics and timestamps.
//! - `scene`: the scene update encoder.
//! - `metadata`: the opening metadata records.
//! - `writer`: the writer thread's frame writer (encoders to a sink).
//! - [`recorder`]: [`Recorder`], the simulation's side.
//! - `checked`: the checked MCAP reader (CRCs, bounds, truncation).
//! - [`read`](mod@read): [`read()`] and [`Recording`].
//! - `live` (cargo feature `live`): [`LiveSink`], the Foxglove WebSocket server, and
//!   `Recorder::live`.

pub mod draw;
pub mod error;
pub mod sink;

mod checked;
mod messages;
mod metadata;
mod proto;
mod scene;
mod writer;

pub mod read;
pub mod recorder;

#[cfg(feature = "live")]
pub mod live;

pub use draw::Draw;
pub use error::{Error, Result};
#[cfg(feature = "live")]
pub use live::LiveSink;
pub use read::{Recording, read};
pub use recorder::{Recorder, SCENE_RATE};
pub use sink::{Channel, Compression, McapSink, Metadata, Schema, Sink, Tee};
