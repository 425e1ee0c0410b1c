//! The writer thread's side of a [`crate::Recorder`]: [`FrameWriter`] turns each [`Frame`]
//! into its messages (scene, point cloud, energy, `/tf`) and hands them to a [`Sink`].

use std::sync::Arc;
use std::sync::mpsc::Sender;

use foxglove::Encode;
use foxglove::schemas::{FrameTransforms, PointCloud, SceneUpdate};
use hooke_core::Model;

use crate::draw::Draw;
use crate::error::Result;
use crate::messages::{
    CLOUD_ROOM, ENERGY_SCHEMA, TOPICS, cloud_header, cloud_positions, frame_transforms, timestamp,
};
use crate::scene::SceneEncoder;
use crate::sink::{Channel, Metadata, Schema, Sink};

/// Channel indices, in [`TOPICS`] order.
const PARTICLES: usize = 0;
const SCENE: usize = 1;
const ENERGY: usize = 2;
const TF: usize = 3;

/// One frame for the writer thread.
pub(crate) struct Frame {
    /// Simulated time [s].
    pub(crate) t: f64,
    /// The positions as the point cloud's `data`, after [`CLOUD_ROOM`] bytes for the
    /// message's other fields ([`crate::messages::fill_cloud`]): the only copy of the state a
    /// frame makes on the simulation's thread, into a buffer the writer handed back, and the
    /// writer sends the message from this buffer without copying the positions again.
    pub(crate) cloud: Vec<u8>,
    /// The energy message; `None` for a scene-only frame (which writes no point cloud).
    pub(crate) energy: Option<String>,
    /// Whether the frame carries a scene update.
    pub(crate) scene: bool,
}

/// A Foxglove schema as a [`Schema`].
fn foxglove_schema(s: Option<foxglove::Schema>) -> Schema {
    let s = s.expect("foxglove schemas are known");
    Schema { name: s.name, encoding: s.encoding, data: s.data.into_owned() }
}

/// The schemas (point cloud, scene update, transforms, energy) and the channels (in
/// [`TOPICS`] order) of a recording.
fn schemas_and_channels() -> (Vec<Schema>, Vec<Channel>) {
    let schemas = vec![
        foxglove_schema(PointCloud::get_schema()),
        foxglove_schema(SceneUpdate::get_schema()),
        foxglove_schema(FrameTransforms::get_schema()),
        Schema {
            name: "hooke.Energy".into(),
            encoding: "jsonschema".into(),
            data: ENERGY_SCHEMA.as_bytes().to_vec(),
        },
    ];
    let pb = PointCloud::get_message_encoding();
    let channel = |topic: &str, schema, encoding: &str| Channel {
        topic: topic.into(),
        schema,
        message_encoding: encoding.into(),
    };
    let channels = vec![
        channel(TOPICS[PARTICLES], 0, &pb),
        channel(TOPICS[SCENE], 1, &pb),
        channel(TOPICS[ENERGY], 3, "json"),
        channel(TOPICS[TF], 2, &pb),
    ];
    (schemas, channels)
}

/// Encodes frames into messages and writes them to its sink.
pub(crate) struct FrameWriter<S: Sink> {
    sink: S,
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

impl<S: Sink> FrameWriter<S> {
    /// Opens `sink` with `metadata` and the recording's schemas and channels.
    pub(crate) fn new(
        mut sink: S,
        metadata: &[Metadata],
        model: Arc<Model>,
        draw: &Draw,
        spare_tx: Sender<Vec<u8>>,
    ) -> Result<Self> {
        let (schemas, channels) = schemas_and_channels();
        sink.open(metadata, &schemas, &channels)?;
        let scene = SceneEncoder::new(&model, draw);
        Ok(Self { sink, sequence: 0, model, scene, buf: Vec::new(), spare_tx, positions: Vec::new() })
    }

    /// Writes a frame's messages: its scene update (if it has one), then (unless it is
    /// scene-only) the point cloud, the energy and the transforms.
    pub(crate) fn frame(&mut self, mut f: Frame) -> Result<()> {
        let (stamp, ns) = timestamp(f.t);
        if f.scene {
            cloud_positions(&f.cloud, &mut self.positions);
            self.scene.encode(&mut self.buf, &self.model, &self.positions, stamp);
            self.sink.write(SCENE, self.sequence, ns, &self.buf)?;
        }
        let Some(energy) = &f.energy else {
            let _ = self.spare_tx.send(f.cloud);
            return Ok(());
        };
        // the message's other fields go in front of the positions, in the room left for them
        cloud_header(&mut self.buf, (f.cloud.len() - CLOUD_ROOM) / 24, stamp);
        let start = CLOUD_ROOM.checked_sub(self.buf.len()).expect("CLOUD_ROOM holds the cloud's header");
        f.cloud[start..CLOUD_ROOM].copy_from_slice(&self.buf);
        self.sink.write(PARTICLES, self.sequence, ns, &f.cloud[start..])?;
        self.sink.write(ENERGY, self.sequence, ns, energy.as_bytes())?;
        self.buf.clear();
        frame_transforms(stamp).encode(&mut self.buf).expect("encoding into a Vec cannot fail");
        self.sink.write(TF, self.sequence, ns, &self.buf)?;
        self.sequence += 1;
        // the recorder may be gone (finishing): then the buffer is simply dropped
        let _ = self.spare_tx.send(f.cloud);
        Ok(())
    }

    /// Ends the recording.
    pub(crate) fn finish(mut self) -> Result<()> {
        self.sink.finish()
    }
}
