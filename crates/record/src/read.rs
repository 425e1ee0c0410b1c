//! [`read()`]: a recording back as times, exact positions, energy series and metadata, through
//! the checked reader ([`crate::checked`]).

use std::collections::BTreeMap;
use std::path::Path;

use foxglove::schemas::PointCloud;

use crate::error::{Error, Result};

/// What [`read()`] returns.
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
    /// Why the read stopped early, for a file whose writer died (no summary, a cut-off chunk):
    /// a warning, as data.
    pub truncated: Option<String>,
    /// Messages read per topic.
    pub message_counts: BTreeMap<String, u64>,
}

/// Reads a recording through the checked reader. A file cut off (its writer died) reads up
/// to its last complete chunk that passes its CRC, with `truncated` saying where it stopped;
/// a corrupt file, one that is not MCAP, or one that is not a hooke recording is an
/// [`Error::Invalid`] naming the byte where the reader stopped trusting it.
pub fn read(path: &Path) -> Result<Recording> {
    let invalid = |e: String| Error::invalid(path, e);
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let data = crate::checked::read(&bytes).map_err(invalid)?;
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
