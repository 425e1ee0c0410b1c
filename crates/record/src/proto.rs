//! Hand-written protobuf: the few wire-format pieces the per-frame encoders write themselves
//! (varints, length-delimited keys, repeated `Point3`, packed `fixed32`), byte for byte as
//! prost writes them, so that a frame's points go from the positions to the message in one
//! pass. Everything else is encoded through prost ([`encoded`]).

use foxglove::Encode;
use nalgebra::Vector3;

/// Appends `v` as a protobuf varint.
pub(crate) fn put_varint(buf: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        buf.push((v as u8) | 0x80);
        v >>= 7;
    }
    buf.push(v as u8);
}

/// Wire type 2 (length-delimited) key of field `field`.
pub(crate) const fn len_key(field: u64) -> u64 {
    (field << 3) | 2
}

/// Bytes of `v` as a protobuf varint.
pub(crate) fn varint_len(v: u64) -> usize {
    (64 - (v | 1).leading_zeros() as usize).div_ceil(7)
}

/// Appends the key and the length of a length-delimited field (its bytes come next).
pub(crate) fn put_len_field(buf: &mut Vec<u8>, field: u64, len: usize) {
    put_varint(buf, len_key(field));
    put_varint(buf, len as u64);
}

/// Encoded size of a `Point3` message (prost leaves out zero coordinates).
fn point_len(p: &Vector3<f64>) -> usize {
    9 * ((p.x != 0.0) as usize + (p.y != 0.0) as usize + (p.z != 0.0) as usize)
}

/// Encoded size of `points` as the repeated `Point3` field (one key and length per point).
pub(crate) fn points_field_len(points: &[Vector3<f64>]) -> usize {
    points.iter().map(|p| 2 + point_len(p)).sum()
}

/// Appends `points` as the repeated `Point3` field `field`, byte for byte as prost does.
pub(crate) fn put_points(buf: &mut Vec<u8>, field: u64, points: &[Vector3<f64>]) {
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
pub(crate) fn indices_field(field: u64, indices: &[u32]) -> Vec<u8> {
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

/// `m` encoded by prost.
pub(crate) fn encoded<M: Encode>(m: &M) -> Vec<u8> {
    let mut buf = Vec::new();
    m.encode(&mut buf).expect("encoding into a Vec cannot fail");
    buf
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn varint_lengths() {
        for v in [0u64, 1, 127, 128, 16383, 16384, u32::MAX as u64, u64::MAX] {
            let mut buf = Vec::new();
            put_varint(&mut buf, v);
            assert_eq!(varint_len(v), buf.len(), "{v}");
        }
    }
}
