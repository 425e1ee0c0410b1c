//! Live to Foxglove (cargo feature `live`): [`LiveSink`], a [`Sink`] that serves a
//! recording's channels over the Foxglove WebSocket protocol, with the `foxglove` crate's
//! server, and [`Recorder::live`], a recorder writing to it and, if asked, to an MCAP file
//! as well.
//!
//! The writer thread encodes each message once ([`crate::Recorder`]); the same bytes go to
//! the server and to the file (a [`Tee`]), on the same channels (`/hooke/scene`,
//! `/hooke/particles`, `/hooke/energy`, `/tf`) with the same schemas. The server also
//! broadcasts the simulated time (capability `time`), once per frame, so that a viewer's
//! clock follows the simulation. Clients connect with the subprotocol `foxglove.sdk.v1` (or
//! `foxglove.sdk.v1.1`); Foxglove and Lichtblick from 1.22.1 on do.
//!
//! What a live recorder locks: the port is the server's own (the operating system refuses a
//! second server on it: [`LiveSink::start`] fails with [`Error::Io`]), so a live recorder
//! without a file claims nothing; with a file it claims the file as [`Recorder::create`] does,
//! so that no second recorder of the process truncates it.
//!
//! Logging never waits for a client: the server drops the oldest queued messages of a client
//! that reads too slowly (the `foxglove` crate's backlog), and without subscribers a message
//! costs a check.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use foxglove::websocket::Capability;
use foxglove::{Context, FoxgloveError, PartialMetadata, RawChannel, WebSocketServer, WebSocketServerHandle};
use hooke_core::Simulation;

use crate::draw::Draw;
use crate::error::{Error, Result};
use crate::recorder::{Recorder, claim, release};
use crate::sink::{Channel, Compression, McapSink, Metadata, Schema, Sink, Tee};

/// The server's name in its `serverInfo` message.
const SERVER_NAME: &str = "hooke";

/// A Foxglove WebSocket server serving a recording's channels (see the module doc). It is
/// `Send`: start it on any thread and hand it to [`Recorder::live`] (or
/// [`Recorder::with_sink`]), which moves it to the writer thread.
pub struct LiveSink {
    url: String,
    port: u16,
    /// The context the server and the channels share (one per sink: two sinks of a process
    /// never see each other's channels).
    context: Arc<Context>,
    /// `None` once stopped.
    server: Option<WebSocketServerHandle>,
    /// The live channels, by channel index.
    channels: Vec<Arc<RawChannel>>,
    /// The last time broadcast [ns].
    last_time: Option<u64>,
}

/// `ws://host:port`, with an IPv6 host in brackets.
fn url(host: &str, port: u16) -> String {
    if host.contains(':') { format!("ws://[{host}]:{port}") } else { format!("ws://{host}:{port}") }
}

impl LiveSink {
    /// Starts the server on `host`:`port` (port 0: a free one, see [`LiveSink::port`]). A port
    /// in use or a host that cannot be bound is an [`Error::Io`] naming `ws://host:port`.
    pub fn start(host: &str, port: u16) -> Result<Self> {
        let asked = PathBuf::from(url(host, port));
        if host.is_empty() {
            return Err(Error::Argument(
                "the live server's host is empty; give one, e.g. \"127.0.0.1\"".into(),
            ));
        }
        let context = Context::new();
        let server = WebSocketServer::new()
            .name(SERVER_NAME)
            .bind(host, port)
            .capabilities([Capability::Time])
            .context(&context)
            .start_blocking()
            .map_err(|e| foxglove_error(&asked, e))?;
        let port = server.port();
        Ok(Self {
            url: url(host, port),
            port,
            context,
            server: Some(server),
            channels: Vec::new(),
            last_time: None,
        })
    }

    /// The port the server listens on (the one picked when started with port 0).
    pub fn port(&self) -> u16 {
        self.port
    }

    /// `ws://host:port`, what a client connects to.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// Whether the server still runs.
    pub fn is_running(&self) -> bool {
        self.server.is_some()
    }

    /// The number of clients connected now.
    pub fn client_count(&self) -> usize {
        self.server.as_ref().map_or(0, WebSocketServerHandle::client_count)
    }

    /// Closes the channels, closes the clients' connections and stops the server, waiting for
    /// its connection tasks (idempotent; [`Sink::finish`] and dropping the sink stop it too).
    /// The listening socket is dropped by the server's runtime moments later: a new server
    /// on the same port may have to retry for a few milliseconds.
    pub fn stop(&mut self) {
        for c in self.channels.drain(..) {
            c.close();
        }
        if let Some(server) = self.server.take() {
            server.stop().wait_blocking();
        }
    }
}

/// A `foxglove` error as this crate's: a failed bind keeps its errno.
fn foxglove_error(target: &Path, e: FoxgloveError) -> Error {
    match e {
        FoxgloveError::Bind(io) | FoxgloveError::IoError(io) => Error::io(target, io),
        other => Error::invalid(target, other.to_string()),
    }
}

impl Sink for LiveSink {
    /// Advertises the channels (metadata records have no place in the protocol: a file keeps them).
    fn open(&mut self, _metadata: &[Metadata], schemas: &[Schema], channels: &[Channel]) -> Result<()> {
        let target = PathBuf::from(&self.url);
        if self.server.is_none() {
            return Err(Error::invalid(&target, "the live server is stopped"));
        }
        for c in channels {
            let s = schemas.get(c.schema).ok_or_else(|| {
                Error::invalid(
                    &target,
                    format!("channel {} names schema {}, which is not given", c.topic, c.schema),
                )
            })?;
            let raw = self
                .context
                .channel_builder(c.topic.as_str())
                .message_encoding(c.message_encoding.as_str())
                .schema(foxglove::Schema::new(s.name.as_str(), s.encoding.as_str(), s.data.clone()))
                .build_raw()
                .map_err(|e| foxglove_error(&target, e))?;
            self.channels.push(raw);
        }
        Ok(())
    }

    fn write(&mut self, channel: usize, _sequence: u32, log_time: u64, data: &[u8]) -> Result<()> {
        let Some(server) = &self.server else {
            return Err(Error::invalid(Path::new(&self.url), "the live server is stopped"));
        };
        if self.last_time != Some(log_time) {
            server.broadcast_time(log_time);
            self.last_time = Some(log_time);
        }
        let Some(raw) = self.channels.get(channel) else {
            return Err(Error::invalid(Path::new(&self.url), format!("no channel {channel} was opened")));
        };
        raw.log_with_meta(data, PartialMetadata { log_time: Some(log_time) });
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        self.stop();
        Ok(())
    }
}

impl Drop for LiveSink {
    fn drop(&mut self) {
        self.stop();
    }
}

impl Recorder {
    /// A recorder streaming `sim`'s frames to `live` and, if `file` names one, to that MCAP
    /// file too (the same bytes, encoded once). With a file it claims the file as
    /// [`Recorder::create`] does and its errors name the file; without one they name the
    /// server's URL. Finishing the recorder stops the server.
    pub fn live(
        sim: &Simulation,
        draw: Draw,
        live: LiveSink,
        file: Option<(&Path, Compression)>,
    ) -> Result<Self> {
        match file {
            None => {
                let target = PathBuf::from(live.url());
                Self::with_sink(&target, sim, draw, move || Ok(live))
            }
            Some((path, compression)) => {
                let key = claim(path)?;
                let owned = path.to_path_buf();
                // the MCAP writer is created on the writer thread (its compressor contexts stay there)
                let make = move || Ok(Tee(live, McapSink::create(&owned, compression)?));
                Self::start(path, sim, draw, Some(key.clone()), make).inspect_err(|_| release(&key))
            }
        }
    }
}
