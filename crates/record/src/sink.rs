//! Where encoded messages go: the [`Sink`] trait and [`McapSink`], the MCAP file sink (with
//! its [`Compression`]).
//!
//! The encoders (modules `messages` and `scene`) produce, per message, a channel (its
//! topic and [`Schema`]), the message's bytes and its log time; a sink only writes them. A
//! sink is opened once with the metadata records, the schemas and the channels, in the order
//! given (an MCAP file's schema and channel ids follow that order), and then receives
//! messages by channel index. A live sink (a Foxglove WebSocket server) implements the same
//! trait and plugs into [`crate::Recorder::with_sink`] without touching the encoders.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// A message schema: its name, encoding (`protobuf`, `jsonschema`) and definition.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Schema {
    /// The schema's name (`foxglove.PointCloud`, `hooke.Energy`).
    pub name: String,
    /// How `data` is written (`protobuf`: a file descriptor set, `jsonschema`).
    pub encoding: String,
    /// The schema itself.
    pub data: Vec<u8>,
}

/// A channel: a topic whose messages follow one schema.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Channel {
    /// The topic (`/hooke/particles`).
    pub topic: String,
    /// Index of its schema in the schemas given to [`Sink::open`].
    pub schema: usize,
    /// How its messages are encoded (`protobuf`, `json`).
    pub message_encoding: String,
}

/// A metadata record: its name and key/value pairs.
pub type Metadata = (String, BTreeMap<String, String>);

/// Where a recording's messages go (see the module doc). Sinks live on the recorder's writer
/// thread, which creates them: they need not be `Send`.
pub trait Sink {
    /// Declares the metadata records, schemas and channels, before any message.
    fn open(&mut self, metadata: &[Metadata], schemas: &[Schema], channels: &[Channel]) -> Result<()>;

    /// Writes one message on channel `channel` (an index into the channels given to
    /// [`Sink::open`]) with sequence number `sequence` at `log_time` [ns].
    fn write(&mut self, channel: usize, sequence: u32, log_time: u64, data: &[u8]) -> Result<()>;

    /// Ends the recording (an MCAP file's summary and footer).
    fn finish(&mut self) -> Result<()>;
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
    /// Parses "zstd", "lz4" or "none" (`None`: no compression); another name is an
    /// [`Error::Argument`].
    pub fn from_name(name: Option<&str>) -> Result<Self> {
        match name {
            Some("zstd") => Ok(Self::Zstd),
            Some("lz4") => Ok(Self::Lz4),
            None | Some("none") => Ok(Self::None),
            Some(other) => Err(Error::Argument(format!(
                "unknown compression {other:?}; expected one of: zstd, lz4, None"
            ))),
        }
    }
}

/// The zstd level of recordings: -1, zstd's first fast level. Positions are float64 whose low
/// mantissa bytes are noise, so higher levels shrink a moving body's frames little at several
/// times the cost; at rest both shrink a frame fifty-fold.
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

/// An MCAP file: chunks of 256 KiB, compressed on the writer thread itself.
pub struct McapSink {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    /// The file's channel ids, by channel index.
    channels: Vec<u16>,
}

impl McapSink {
    /// Creates (or overwrites) `path`. The writer holds compressor contexts that cannot move
    /// between threads: create it on the thread that writes.
    pub fn create(path: &Path, compression: Compression) -> Result<Self> {
        let file = File::create(path).map_err(|e| Error::io(path, e))?;
        let (compression, level) = match compression {
            Compression::Zstd => (Some(mcap::Compression::Zstd), zstd_level_option(ZSTD_LEVEL)),
            Compression::Lz4 => (Some(mcap::Compression::Lz4), LZ4_LEVEL),
            Compression::None => (None, 0),
        };
        let writer = mcap::WriteOptions::new()
            .compression(compression)
            .profile("")
            .library(format!("hooke {}", env!("CARGO_PKG_VERSION")))
            .chunk_size(Some(256 * 1024))
            .compression_level(level)
            // zstd on the writer thread itself: its default, a worker per core, only competes
            // with the simulation's threads for the same cores (a chunk is one job anyway)
            .compression_threads(0)
            .create(BufWriter::new(file))
            .map_err(|e| Error::from_mcap(path, e))?;
        Ok(Self { path: path.to_path_buf(), writer, channels: Vec::new() })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Sink for McapSink {
    fn open(&mut self, metadata: &[Metadata], schemas: &[Schema], channels: &[Channel]) -> Result<()> {
        let path = &self.path;
        let w = &mut self.writer;
        let mcap_err = |e: mcap::McapError| Error::from_mcap(path, e);
        for (name, metadata) in metadata {
            w.write_metadata(&mcap::records::Metadata { name: name.clone(), metadata: metadata.clone() })
                .map_err(mcap_err)?;
        }
        let mut ids = Vec::with_capacity(schemas.len());
        for s in schemas {
            ids.push(w.add_schema(&s.name, &s.encoding, &s.data).map_err(mcap_err)?);
        }
        let none = BTreeMap::new();
        for c in channels {
            let schema = *ids.get(c.schema).ok_or_else(|| {
                Error::invalid(
                    path,
                    format!("channel {} names schema {}, which is not given", c.topic, c.schema),
                )
            })?;
            self.channels
                .push(w.add_channel(schema, &c.topic, &c.message_encoding, &none).map_err(mcap_err)?);
        }
        Ok(())
    }

    fn write(&mut self, channel: usize, sequence: u32, log_time: u64, data: &[u8]) -> Result<()> {
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[channel],
            sequence,
            log_time,
            publish_time: log_time,
        };
        self.writer.write_to_known_channel(&header, data).map_err(|e| Error::from_mcap(&self.path, e))
    }

    fn finish(&mut self) -> Result<()> {
        self.writer.finish().map(|_| ()).map_err(|e| Error::from_mcap(&self.path, e))
    }
}

/// Two sinks fed the same bytes: every call goes to `.0`, then to `.1` (a live server and
/// an MCAP file: each message is encoded once for both). `finish` finishes both even when the
/// first fails, and reports the first error.
pub struct Tee<A, B>(pub A, pub B);

impl<A: Sink, B: Sink> Sink for Tee<A, B> {
    fn open(&mut self, metadata: &[Metadata], schemas: &[Schema], channels: &[Channel]) -> Result<()> {
        self.0.open(metadata, schemas, channels)?;
        self.1.open(metadata, schemas, channels)
    }

    fn write(&mut self, channel: usize, sequence: u32, log_time: u64, data: &[u8]) -> Result<()> {
        self.0.write(channel, sequence, log_time, data)?;
        self.1.write(channel, sequence, log_time, data)
    }

    fn finish(&mut self) -> Result<()> {
        let first = self.0.finish();
        let second = self.1.finish();
        first.and(second)
    }
}
