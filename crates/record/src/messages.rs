//! The per-frame messages other than the scene, and the channels they go on:
//! - `/hooke/particles`: `foxglove.PointCloud` with float64 `x`, `y`, `z`, the exact positions;
//!   a frame's positions are copied once, on the simulation's thread, into a buffer with room
//!   in front for the message's other fields ([`fill_cloud`], [`cloud_header`]).
//! - `/hooke/energy`: JSON ([`ENERGY_SCHEMA`]), built by [`energy_json`].
//! - `/tf`: `foxglove.FrameTransforms` from the z-up frame `map` to hooke's y-up `world`
//!   ([`frame_transforms`]).
//!
//! Times are nanoseconds of simulated time ([`timestamp`]).

use foxglove::Encode;
use foxglove::schemas::{
    FrameTransform, FrameTransforms, PackedElementField, PointCloud, Pose, Quaternion, Timestamp, Vector3,
    packed_element_field,
};
use hooke_core::{Energy, StepStats};

use crate::proto::put_len_field;

/// The topics, in the order of their channels: particles, scene, energy, transforms.
pub(crate) const TOPICS: [&str; 4] = ["/hooke/particles", "/hooke/scene", "/hooke/energy", "/tf"];

/// The JSON schema of the energy channel.
pub(crate) const ENERGY_SCHEMA: &str = r#"{"type":"object","title":"hooke.Energy","properties":{"t":{"type":"number"},"kinetic":{"type":"number"},"spring":{"type":"number"},"gravity":{"type":"number"},"contact":{"type":"number"},"total":{"type":"number"},"contacts":{"type":"integer"},"iterations":{"type":"integer"},"residual":{"type":"number"}}}"#;

/// Field number of `PointCloud.data` (the last field of foxglove's `PointCloud`).
const CLOUD_DATA_FIELD: u64 = 6;

/// Bytes kept in front of the positions in a frame's buffer for the point cloud's other
/// fields (which take about 110: [`cloud_header`]).
pub(crate) const CLOUD_ROOM: usize = 192;

/// The protobuf timestamp of simulated time `t` [s] and the same in nanoseconds (the MCAP
/// log time); a negative time is clamped to 0.
pub(crate) fn timestamp(t: f64) -> (Timestamp, u64) {
    let ns = (t.max(0.0) * 1e9).round() as u64;
    (Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32), ns)
}

/// The identity pose (every message draws in `world` as it is).
pub(crate) fn identity_pose() -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3 { x: 0.0, y: 0.0, z: 0.0 }),
        orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
    })
}

/// Writes positions `x` into `buf` as the `data` of a point cloud message, after
/// [`CLOUD_ROOM`] bytes. A buffer handed back by the writer already has the size, so nothing
/// is allocated or zeroed: one pass over `x`.
pub(crate) fn fill_cloud(buf: &mut Vec<u8>, x: &[nalgebra::Vector3<f64>]) {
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
pub(crate) fn cloud_positions(cloud: &[u8], out: &mut Vec<nalgebra::Vector3<f64>>) {
    let f = |b: &[u8]| f64::from_le_bytes(b.try_into().expect("8 bytes"));
    out.clear();
    out.extend(
        cloud[CLOUD_ROOM..]
            .chunks_exact(24)
            .map(|c| nalgebra::Vector3::new(f(&c[..8]), f(&c[8..16]), f(&c[16..]))),
    );
}

/// A float64 field of the point cloud at byte `offset` of a point.
fn float64_field(name: &str, offset: u32) -> PackedElementField {
    PackedElementField {
        name: name.into(),
        offset,
        r#type: packed_element_field::NumericType::Float64 as i32,
    }
}

/// Encodes the fields of the `/hooke/particles` message of `n` points at `stamp` that come
/// before the positions into `head` (cleared first): the other fields through prost, then the
/// key and length of `data`. These bytes followed by the positions are those of encoding the
/// whole `PointCloud` (prost writes fields in field-number order and `data` is the last; a
/// test checks them against prost and the protobuf library's encoding).
pub(crate) fn cloud_header(head: &mut Vec<u8>, n: usize, stamp: Timestamp) {
    head.clear();
    let header = PointCloud {
        timestamp: Some(stamp),
        frame_id: "world".into(),
        pose: identity_pose(),
        point_stride: 24,
        fields: vec![float64_field("x", 0), float64_field("y", 8), float64_field("z", 16)],
        data: Default::default(),
    };
    header.encode(head).expect("encoding into a Vec cannot fail");
    if n > 0 {
        // prost leaves an empty `bytes` field out
        put_len_field(head, CLOUD_DATA_FIELD, 24 * n);
    }
}

/// The `/tf` message at `stamp`: +90 degrees about x from `map` to `world`, so that hooke's
/// y-up world shows upright in the z-up 3D panel.
pub(crate) fn frame_transforms(stamp: Timestamp) -> FrameTransforms {
    FrameTransforms {
        transforms: vec![FrameTransform {
            timestamp: Some(stamp),
            parent_frame_id: "map".into(),
            child_frame_id: "world".into(),
            translation: Some(Vector3 { x: 0.0, y: 0.0, z: 0.0 }),
            rotation: Some(Quaternion {
                x: std::f64::consts::FRAC_1_SQRT_2,
                y: 0.0,
                z: 0.0,
                w: std::f64::consts::FRAC_1_SQRT_2,
            }),
        }],
    }
}

/// The `/hooke/energy` message of a state at time `t` with energies `e`, `contacts` contacts,
/// after the step `s`.
pub(crate) fn energy_json(t: f64, e: &Energy, contacts: u32, s: &StepStats) -> String {
    serde_json::json!({
        "t": t, "kinetic": e.kinetic, "spring": e.spring, "gravity": e.gravity, "contact": e.contact,
        "total": e.total(), "contacts": contacts, "iterations": s.iterations, "residual": s.residual,
    })
    .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::proto::encoded;

    #[test]
    fn point_clouds_are_byte_for_byte_what_prost_writes() {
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
                    fields: vec![float64_field("x", 0), float64_field("y", 8), float64_field("z", 16)],
                    data: data.into(),
                });
                assert_eq!(ours, reference, "{n} points at {t}");
                let mut back = Vec::new();
                cloud_positions(&cloud, &mut back);
                assert_eq!(back, x);
            }
        }
    }
}
