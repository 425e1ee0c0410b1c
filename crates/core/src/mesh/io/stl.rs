//! STL surfaces, ASCII and binary, parsed by `stl_io`.
//!
//! STL stores each triangle's three corners by value. Corners with exactly equal coordinates
//! (`-0.0` equals `0.0`) are merged into one vertex; vertices are numbered in order of first
//! appearance, so the result is deterministic. Facet normals are ignored.
//!
//! A file is binary when its size is exactly `84 + 50 n` bytes for the triangle count `n` stored
//! at byte 80, even if its header starts with `solid` (many exporters do that); it is ASCII when
//! it starts with `solid` otherwise. A binary file whose size does not match its count is
//! reported as truncated or as having trailing bytes. An ASCII file may hold several
//! `solid ... endsolid` blocks; their facets are merged into one surface.

use std::collections::HashMap;
use std::io::Cursor;
use std::path::Path;

use nalgebra::Vector3;

use super::{bad, read_bytes, surface};
use crate::error::Result;
use crate::mesh::TriMesh;

const HEADER: usize = 84;
const RECORD: usize = 50;

/// Reads an STL surface.
pub fn read(path: &Path) -> Result<TriMesh> {
    let (vertices, triangles) = read_raw(path)?;
    surface(path, vertices, triangles)
}

/// The vertices (coincident corners merged) and triangles of an STL file, before validation.
pub(crate) fn read_raw(path: &Path) -> Result<super::RawSurface> {
    let bytes = read_bytes(path)?;
    let declared = (bytes.len() >= HEADER)
        .then(|| u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize);
    let binary_fits = declared
        .is_some_and(|n| n.checked_mul(RECORD).and_then(|b| b.checked_add(HEADER)) == Some(bytes.len()));
    let text_start = bytes.trim_ascii_start();
    let ascii = !binary_fits
        && text_start.starts_with(b"solid")
        && text_start.get(5).is_none_or(|b| b.is_ascii_whitespace());
    if !binary_fits && !ascii {
        return Err(match declared {
            None => {
                bad(path, "header", format!("file has {} bytes, a binary STL needs at least 84", bytes.len()))
            }
            Some(n) => {
                let expected = HEADER as u128 + RECORD as u128 * n as u128;
                let got = bytes.len();
                if (got as u128) < expected {
                    let complete = (got - HEADER) / RECORD;
                    bad(
                        path,
                        format!("byte {}", HEADER + complete * RECORD),
                        format!(
                            "truncated: the header says {n} triangles ({expected} bytes), the file has {got} bytes \
                             ({complete} complete triangles)"
                        ),
                    )
                } else {
                    bad(
                        path,
                        format!("byte {expected}"),
                        format!(
                            "the header says {n} triangles ({expected} bytes) but the file has {got} bytes; \
                             not ASCII either (does not start with \"solid\")"
                        ),
                    )
                }
            }
        });
    }
    // Pieces to hand to stl_io, each with the line it starts on: the whole file if binary, one
    // per `solid ... endsolid` block if ASCII (stl_io stops at the first endsolid).
    let mut pieces: Vec<(Vec<u8>, usize)> = Vec::new();
    if binary_fits {
        let mut data = bytes;
        // stl_io sniffs "solid " to choose ASCII; the header is free text, so blank it.
        data[..80].fill(0);
        pieces.push((data, 1));
    } else {
        // (byte offset of "solid", its line number)
        let mut starts: Vec<(usize, usize)> = Vec::new();
        let mut offset = 0;
        for (i, l) in bytes.split(|&b| b == b'\n').enumerate() {
            let trimmed = l.trim_ascii_start();
            if trimmed.starts_with(b"solid") && trimmed.get(5).is_none_or(|b| b.is_ascii_whitespace()) {
                starts.push((offset + (l.len() - trimmed.len()), i + 1));
            }
            offset += l.len() + 1;
        }
        for (k, &(at, line)) in starts.iter().enumerate() {
            let end = starts.get(k + 1).map_or(bytes.len(), |s| s.0);
            let mut chunk = bytes[at..end].to_vec();
            if chunk.get(5) != Some(&b' ') {
                // stl_io wants "solid " with a space; "solid\n" is common.
                chunk.insert(5, b' ');
            }
            pieces.push((chunk, line));
        }
    }
    let mut vertices: Vec<Vector3<f64>> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut index: HashMap<[u32; 3], u32> = HashMap::new();
    // Where facet `t` of the file is, for messages.
    let place = |piece: &(Vec<u8>, usize), local: usize, t: usize| -> String {
        if binary_fits {
            return format!("byte {} (triangle {t})", HEADER + t * RECORD);
        }
        // stl_io skips blank lines; a facet is 7 lines after the solid line.
        let skip = 1 + 7 * local;
        let line =
            piece.0.split(|&b| b == b'\n').enumerate().filter(|(_, l)| !l.trim_ascii().is_empty()).nth(skip);
        match line {
            Some((i, _)) => format!("facet {t} (line {})", piece.1 + i),
            None => format!("facet {t} (end of file)"),
        }
    };
    for piece in &pieces {
        let mut cursor = Cursor::new(piece.0.as_slice());
        let reader = stl_io::create_stl_reader(&mut cursor)
            .map_err(|e| bad(path, format!("line {}", piece.1), e.to_string()))?;
        for (local, tri) in reader.enumerate() {
            let t = triangles.len();
            let tri = tri.map_err(|e| bad(path, place(piece, local, t), e.to_string()))?;
            let mut ids = [0u32; 3];
            for (k, corner) in tri.vertices.iter().enumerate() {
                let c = corner.0;
                if !c.iter().all(|x| x.is_finite()) {
                    return Err(bad(
                        path,
                        place(piece, local, t),
                        format!("corner {k} is not finite: {c:?}"),
                    ));
                }
                // +0.0 turns -0.0 into 0.0 so that both merge.
                let key = c.map(|x| (x + 0.0).to_bits());
                let next = vertices.len() as u32;
                ids[k] = *index.entry(key).or_insert_with(|| {
                    vertices.push(Vector3::new(c[0] as f64, c[1] as f64, c[2] as f64));
                    next
                });
            }
            triangles.push(ids);
        }
    }
    Ok((vertices, triangles))
}
