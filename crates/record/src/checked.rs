//! The checked MCAP reader (what [`crate::read()`] decodes a file with): every length read
//! from the file is bounded by the bytes that remain before it is used, every chunk's CRC (and the data section's) is verified
//! before its records are, and decompression writes into a buffer allocated fallibly for the
//! size the chunk declares. No file, however damaged, makes it allocate without bound, panic
//! or abort: it returns the records it could trust, or an error that says where it stopped.
//!
//! The format (MCAP 0x30): the magic, then records `opcode: u8, length: u64 LE, content`;
//! strings are `u32` length + UTF-8, maps a `u32` byte length + key/value strings. Only what a
//! hooke recording needs is decoded: channels, messages (top level or inside chunks, with
//! `none`, `zstd` or `lz4` compression), metadata, and the data section's end. Other records
//! (indexes, statistics, attachments, the summary) are skipped by their length.
//!
//! Completeness decides what a failure means. A file whose last 8 bytes are the magic was
//! finished by its writer: then a length that runs past the end, a chunk whose CRC does not
//! match or a record that does not parse is corruption, an error. A file without them was cut
//! off (its writer died): the first record that is cut off, runs past the end or fails its
//! check marks the end of the readable part, and [`Data::truncated`] says where.

use std::collections::{BTreeMap, HashMap};
use std::io::Read;

/// The 8-byte magic that starts and ends an MCAP file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

const OP_HEADER: u8 = 0x01;
const OP_FOOTER: u8 = 0x02;
const OP_CHANNEL: u8 = 0x04;
const OP_MESSAGE: u8 = 0x05;
const OP_CHUNK: u8 = 0x06;
const OP_METADATA: u8 = 0x0C;
const OP_DATA_END: u8 = 0x0F;

/// Largest uncompressed chunk accepted [bytes]: far above what any writer makes (mcap's
/// default chunk is under 1 MiB), far below what a corrupt length asks for.
pub const MAX_CHUNK: u64 = 1 << 32;

/// A message: its channel's topic and its data.
#[derive(Debug, Clone, PartialEq)]
pub struct Message {
    /// The topic of its channel.
    pub topic: String,
    /// Log time [ns].
    pub log_time: u64,
    /// The payload.
    pub data: Vec<u8>,
}

/// What [`read`] trusted.
#[derive(Debug, Default)]
pub struct Data {
    /// Messages in file order.
    pub messages: Vec<Message>,
    /// Metadata records by name (a later record of a name replaces an earlier one).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Why reading stopped before the end, for a file whose writer did not finish.
    pub truncated: Option<String>,
}

/// A bounded cursor over a record's bytes; `what` names the record in errors.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
    what: &'a str,
}

impl<'a> Cursor<'a> {
    fn new(bytes: &'a [u8], what: &'a str) -> Self {
        Self { bytes, at: 0, what }
    }
    fn take(&mut self, n: u64) -> Result<&'a [u8], String> {
        let left = (self.bytes.len() - self.at) as u64;
        if n > left {
            return Err(format!("{}: a field of {n} bytes runs past its record ({left} left)", self.what));
        }
        let s = &self.bytes[self.at..self.at + n as usize];
        self.at += n as usize;
        Ok(s)
    }
    fn u16(&mut self) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.take(2)?.try_into().expect("2 bytes")))
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    fn string(&mut self) -> Result<String, String> {
        let n = self.u32()?;
        let what = self.what;
        String::from_utf8(self.take(n.into())?.to_vec()).map_err(|_| format!("{what}: a string is not UTF-8"))
    }
    fn map(&mut self) -> Result<BTreeMap<String, String>, String> {
        let n = self.u32()?;
        let mut inner = Cursor::new(self.take(n.into())?, self.what);
        let mut out = BTreeMap::new();
        while inner.at < inner.bytes.len() {
            let k = inner.string()?;
            out.insert(k, inner.string()?);
        }
        Ok(out)
    }
    fn rest(&mut self) -> &'a [u8] {
        let s = &self.bytes[self.at..];
        self.at = self.bytes.len();
        s
    }
}

/// One record at `offset` of `bytes`: its opcode and content, or why it cannot be trusted
/// (it is cut off: `Err(true)`, with the message).
fn record_at(bytes: &[u8], offset: usize) -> Result<(u8, &[u8], usize), (bool, String)> {
    let left = bytes.len() - offset;
    if left < 9 {
        return Err((
            true,
            format!("the record at byte {offset} is cut off ({left} bytes of its 9-byte header)"),
        ));
    }
    let op = bytes[offset];
    let len = u64::from_le_bytes(bytes[offset + 1..offset + 9].try_into().expect("8 bytes"));
    if len > (left - 9) as u64 {
        return Err((
            true,
            format!(
                "the record at byte {offset} (opcode 0x{op:02x}) claims {len} bytes, {} remain",
                left - 9
            ),
        ));
    }
    let end = offset + 9 + len as usize;
    Ok((op, &bytes[offset + 9..end], end))
}

/// Decompresses a chunk's records into a buffer of exactly `size` bytes, allocated fallibly.
fn decompress(compression: &str, data: &[u8], size: u64, offset: usize) -> Result<Vec<u8>, String> {
    if size > MAX_CHUNK {
        return Err(format!(
            "the chunk at byte {offset} declares {size} uncompressed bytes (more than {MAX_CHUNK})"
        ));
    }
    if compression.is_empty() {
        if data.len() as u64 != size {
            return Err(format!(
                "the chunk at byte {offset} holds {} bytes but declares {size} uncompressed",
                data.len()
            ));
        }
        return Ok(data.to_vec());
    }
    let mut out = Vec::new();
    out.try_reserve_exact(size as usize).map_err(|_| {
        format!(
            "the chunk at byte {offset} declares {size} uncompressed bytes, more than this machine can hold"
        )
    })?;
    let fail =
        |e: std::io::Error| format!("the {compression} chunk at byte {offset} does not decompress: {e}");
    match compression {
        "zstd" => {
            let mut d = zstd::bulk::Decompressor::new().map_err(fail)?;
            d.decompress_to_buffer(data, &mut out).map_err(fail)?;
        }
        "lz4" => {
            let d = lz4::Decoder::new(data).map_err(fail)?;
            // one byte more than declared, to notice a chunk that holds more
            d.take(size + 1).read_to_end(&mut out).map_err(fail)?;
        }
        other => return Err(format!("the chunk at byte {offset} uses an unknown compression {other:?}")),
    }
    if out.len() as u64 != size {
        return Err(format!(
            "the chunk at byte {offset} decompresses to {} bytes but declares {size}",
            out.len()
        ));
    }
    Ok(out)
}

/// Channels by id, and what the records decoded so far hold.
#[derive(Default)]
struct Reader {
    topics: HashMap<u16, String>,
    data: Data,
}

impl Reader {
    /// Decodes one record that may stand at the top level or inside a chunk.
    fn record(&mut self, op: u8, content: &[u8], offset: usize) -> Result<(), String> {
        let what = format!("the record at byte {offset}");
        let mut c = Cursor::new(content, &what);
        match op {
            OP_CHANNEL => {
                let id = c.u16()?;
                let _schema = c.u16()?;
                let topic = c.string()?;
                self.topics.insert(id, topic);
            }
            OP_MESSAGE => {
                let channel = c.u16()?;
                let _sequence = c.u32()?;
                let log_time = c.u64()?;
                let _publish_time = c.u64()?;
                let data = c.rest().to_vec();
                let topic = self
                    .topics
                    .get(&channel)
                    .ok_or_else(|| {
                        format!("{what}: a message on channel {channel}, which no channel record defined")
                    })?
                    .clone();
                self.data.messages.push(Message { topic, log_time, data });
            }
            OP_METADATA => {
                let name = c.string()?;
                let map = c.map()?;
                self.data.metadata.insert(name, map);
            }
            _ => {}
        }
        Ok(())
    }

    /// A chunk: its header, CRC-checked records, each decoded; all or nothing.
    fn chunk(&mut self, content: &[u8], offset: usize) -> Result<(), String> {
        let what = format!("the chunk at byte {offset}");
        let mut c = Cursor::new(content, &what);
        let _start = c.u64()?;
        let _end = c.u64()?;
        let size = c.u64()?;
        let crc = c.u32()?;
        let compression = c.string()?;
        let n = c.u64()?;
        let compressed = c.take(n)?;
        let records = decompress(&compression, compressed, size, offset)?;
        if crc != 0 && crc32fast::hash(&records) != crc {
            return Err(format!("{what} fails its CRC check (corrupt)"));
        }
        // decode into a copy, so that a chunk that fails midway adds nothing
        let before = (self.topics.clone(), self.data.messages.len(), self.data.metadata.clone());
        let mut at = 0;
        let result = (|| {
            while at < records.len() {
                let (op, inner, next) = record_at(&records, at).map_err(|(_, e)| format!("{what}: {e}"))?;
                self.record(op, inner, offset)?;
                at = next;
            }
            Ok(())
        })();
        if result.is_err() {
            self.topics = before.0;
            self.data.messages.truncate(before.1);
            self.data.metadata = before.2;
        }
        result
    }
}

/// Reads the records of an MCAP file held in `bytes` (see the module doc for what a failure
/// means). `Err` is the reason the file cannot be trusted, naming the byte offset.
pub fn read(bytes: &[u8]) -> Result<Data, String> {
    if bytes.len() < 8 || &bytes[..8] != MAGIC {
        return Err("not an MCAP file (bad magic)".into());
    }
    let complete = bytes.len() >= 16 && &bytes[bytes.len() - 8..] == MAGIC;
    let mut r = Reader::default();
    let mut at = 8;
    let stop = |r: &mut Reader, why: String| -> Result<(), String> {
        if complete {
            Err(why)
        } else {
            r.data.truncated = Some(format!(
                "truncated: the file ends mid-record, its writer did not finish ({why}); read up to the last \
                 complete chunk"
            ));
            Ok(())
        }
    };
    loop {
        if !complete && at == bytes.len() {
            stop(&mut r, format!("the file ends at byte {at}, before its data section's end"))?;
            break;
        }
        let (op, content, next) = match record_at(bytes, at) {
            Ok(x) => x,
            Err((_, why)) => {
                stop(&mut r, why)?;
                break;
            }
        };
        let done = match op {
            OP_HEADER => Ok(false),
            OP_CHUNK => r.chunk(content, at).map(|_| false),
            OP_DATA_END => {
                let mut c = Cursor::new(content, "the data end record");
                match c.u32() {
                    Ok(crc) if crc != 0 && crc32fast::hash(&bytes[..at]) != crc => {
                        Err(format!("the data section (bytes 0 to {at}) fails its CRC check (corrupt)"))
                    }
                    Ok(_) => Ok(true),
                    Err(e) => Err(e),
                }
            }
            OP_FOOTER => Ok(true),
            _ => r.record(op, content, at).map(|_| false),
        };
        match done {
            Ok(true) => break,
            Ok(false) => at = next,
            Err(why) => {
                stop(&mut r, why)?;
                break;
            }
        }
    }
    Ok(r.data)
}
