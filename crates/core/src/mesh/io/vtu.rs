//! VTK XML unstructured grids (`.vtu`), parsed with `roxmltree`.
//!
//! Reading accepts one `Piece` whose `DataArray`s are inline, either `format="ascii"` or
//! `format="binary"` (base64, as meshio writes by default): uncompressed or compressed with
//! `vtkZLibDataCompressor`, with a `UInt32` or `UInt64` `header_type`, in either byte order.
//! `format="appended"` arrays (ParaView's default) are read from an `<AppendedData>` section with
//! `encoding="raw"` or `"base64"`, with the same headers and compression. Tetrahedra (VTK type 10) are kept;
//! cells of lower dimension (vertices, lines, triangles, quads, polygons and their higher-order
//! variants) are skipped; any other cell (a hexahedron, a wedge, a quadratic tet, ...) is an
//! error naming the cell and its type. All points are kept, in file order, so point indices
//! stay those of the file.
//!
//! Writing produces ASCII inline data: `Points` as `Float64`, `connectivity` and `offsets` as
//! `Int64`, `types` as `UInt8` (all 10), which ParaView and meshio read; the text is made by
//! [`super::frame`], which also writes lone points, triangles and point and cell data.

use std::io::Read as _;
use std::path::Path;

use base64::Engine as _;
use nalgebra::Vector3;
use roxmltree::{Document, Node};

use super::frame::{self, Cells};
use super::{bad, read_bytes, tet_mesh, write_bytes};
use crate::error::{Error, Result};
use crate::mesh::TetMesh;

/// VTK cell type of a linear tetrahedron.
const VTK_TETRA: i64 = 10;

/// VTK cell types of dimension below 3 (skipped on reading).
fn lower_dimensional(t: i64) -> bool {
    matches!(t, 1..=9 | 21 | 22 | 23 | 28 | 30 | 34 | 35 | 36 | 37 | 68 | 69 | 70 | 75 | 76 | 77)
}

fn cell_name(t: i64) -> &'static str {
    match t {
        11 => "voxel",
        12 => "hexahedron",
        13 => "wedge",
        14 => "pyramid",
        15 => "pentagonal prism",
        16 => "hexagonal prism",
        24 => "quadratic tetra",
        25 => "quadratic hexahedron",
        26 => "quadratic wedge",
        27 => "quadratic pyramid",
        42 => "polyhedron",
        71 => "Lagrange tetrahedron",
        72 => "Lagrange hexahedron",
        _ => "volume or unknown cell",
    }
}

fn child<'a, 'i>(n: Node<'a, 'i>, name: &str) -> Vec<Node<'a, 'i>> {
    n.children().filter(|c| c.has_tag_name(name)).collect()
}

/// Cuts the `<AppendedData>` element out of the file (its raw bytes need not be text) and
/// returns its payload after the `_` marker, and whether it is base64.
fn split_appended(path: &Path, bytes: &mut Vec<u8>) -> Result<Option<(Vec<u8>, bool)>> {
    const OPEN: &[u8] = b"<AppendedData";
    const CLOSE: &[u8] = b"</AppendedData>";
    let Some(start) = bytes.windows(OPEN.len()).position(|w| w == OPEN) else {
        return Ok(None);
    };
    let line = bytes[..start].iter().filter(|&&b| b == b'\n').count() + 1;
    let err = |r: &str| bad(path, format!("line {line}"), format!("<AppendedData>: {r}"));
    let tag_end = bytes[start..]
        .iter()
        .position(|&b| b == b'>')
        .map(|k| start + k)
        .ok_or_else(|| err("unterminated tag"))?;
    let tag = String::from_utf8_lossy(&bytes[start..tag_end]).into_owned();
    let base64 = if tag.contains("encoding=\"base64\"") {
        true
    } else if tag.contains("encoding=\"raw\"") {
        false
    } else {
        return Err(err("encoding must be \"raw\" or \"base64\""));
    };
    let marker = bytes[tag_end..]
        .iter()
        .position(|&b| b == b'_')
        .map(|k| tag_end + k)
        .ok_or_else(|| err("no '_' before the data"))?;
    let close = bytes
        .windows(CLOSE.len())
        .rposition(|w| w == CLOSE)
        .filter(|&k| k > marker)
        .ok_or_else(|| err("no </AppendedData>"))?;
    let payload = bytes[marker + 1..close].to_vec();
    bytes.drain(start..close + CLOSE.len());
    Ok(Some((payload, base64)))
}

/// How binary data is laid out, from the `VTKFile` attributes.
struct Layout {
    /// The `<AppendedData>` payload and whether it is base64.
    appended: Option<(Vec<u8>, bool)>,
    big_endian: bool,
    header_u64: bool,
    zlib: bool,
}

/// Reads a `.vtu` tet mesh.
pub fn read(path: &Path) -> Result<TetMesh> {
    let mut bytes = read_bytes(path)?;
    let appended = split_appended(path, &mut bytes)?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let line = e.as_bytes()[..e.utf8_error().valid_up_to()].iter().filter(|&&b| b == b'\n').count() + 1;
        bad(path, format!("line {line}"), "is not valid UTF-8 text")
    })?;
    let doc = Document::parse(&text).map_err(|e| {
        let p = e.pos();
        bad(path, format!("line {} column {}", p.row, p.col), format!("malformed XML: {e}"))
    })?;
    let line_of = |n: Node| format!("line {}", doc.text_pos_at(n.range().start).row);
    let root = doc.root_element();
    if !root.has_tag_name("VTKFile") || root.attribute("type") != Some("UnstructuredGrid") {
        return Err(bad(path, line_of(root), "expected <VTKFile type=\"UnstructuredGrid\">"));
    }
    let layout = Layout {
        big_endian: root.attribute("byte_order") == Some("BigEndian"),
        header_u64: match root.attribute("header_type") {
            None | Some("UInt32") => false,
            Some("UInt64") => true,
            Some(other) => {
                return Err(bad(
                    path,
                    line_of(root),
                    format!("header_type {other:?} is not UInt32 or UInt64"),
                ));
            }
        },
        appended,
        zlib: match root.attribute("compressor") {
            None | Some("") => false,
            Some("vtkZLibDataCompressor") => true,
            Some(other) => {
                return Err(bad(
                    path,
                    line_of(root),
                    format!("compressor {other:?} is not supported (only vtkZLibDataCompressor)"),
                ));
            }
        },
    };
    let grid = child(root, "UnstructuredGrid");
    let [grid] = grid.as_slice() else {
        return Err(bad(path, line_of(root), "expected one <UnstructuredGrid>"));
    };
    let pieces = child(*grid, "Piece");
    let [piece] = pieces.as_slice() else {
        return Err(bad(path, line_of(*grid), format!("expected one <Piece>, found {}", pieces.len())));
    };
    let piece = *piece;
    let count = |name: &str| -> Result<usize> {
        let v = piece
            .attribute(name)
            .ok_or_else(|| bad(path, line_of(piece), format!("<Piece> has no {name}")))?;
        v.trim().parse().map_err(|_| {
            bad(path, line_of(piece), format!("{name} must be a non-negative integer, got {v:?}"))
        })
    };
    let n_points = count("NumberOfPoints")?;
    let n_cells = count("NumberOfCells")?;

    let points_el = child(piece, "Points");
    let array = points_el.first().and_then(|p| child(*p, "DataArray").into_iter().next());
    let Some(array) = array else {
        return Err(bad(path, line_of(piece), "<Piece> has no <Points><DataArray>"));
    };
    let coords = decode(path, &layout, array, &line_of(array))?.floats();
    if coords.len() % 3 != 0 || coords.len() / 3 != n_points {
        return Err(bad(
            path,
            line_of(array),
            format!(
                "Points hold {} values, NumberOfPoints = {n_points} needs {}",
                coords.len(),
                3 * n_points as u128
            ),
        ));
    }
    let mut vertices = Vec::with_capacity(n_points);
    for (i, p) in coords.chunks_exact(3).enumerate() {
        if !p.iter().all(|c| c.is_finite()) {
            return Err(bad(path, line_of(array), format!("point {i} is not finite: {p:?}")));
        }
        vertices.push(Vector3::new(p[0], p[1], p[2]));
    }

    let cells_el = child(piece, "Cells");
    let Some(cells_el) = cells_el.first() else {
        return Err(bad(path, line_of(piece), "<Piece> has no <Cells>"));
    };
    let named = |name: &str| -> Result<(Vec<i64>, String)> {
        let a = child(*cells_el, "DataArray").into_iter().find(|a| a.attribute("Name") == Some(name));
        let Some(a) = a else {
            return Err(bad(path, line_of(*cells_el), format!("<Cells> has no DataArray Name=\"{name}\"")));
        };
        let at = line_of(a);
        let v = decode(path, &layout, a, &at)?
            .ints()
            .map_err(|r| bad(path, at.clone(), format!("{name}: {r}")))?;
        Ok((v, at))
    };
    let (connectivity, conn_at) = named("connectivity")?;
    let (offsets, off_at) = named("offsets")?;
    let (types, types_at) = named("types")?;
    if offsets.len() != n_cells {
        return Err(bad(path, off_at, format!("{} offsets, NumberOfCells = {n_cells}", offsets.len())));
    }
    if types.len() != n_cells {
        return Err(bad(path, types_at, format!("{} types, NumberOfCells = {n_cells}", types.len())));
    }
    let mut tets = Vec::with_capacity(n_cells);
    let mut start = 0i64;
    for (c, (&end, &ty)) in offsets.iter().zip(&types).enumerate() {
        if end < start || end as u64 > connectivity.len() as u64 {
            return Err(bad(
                path,
                off_at,
                format!(
                    "cell {c}: offset {end} is not between {start} and the connectivity length {}",
                    connectivity.len()
                ),
            ));
        }
        let ids = &connectivity[start as usize..end as usize];
        start = end;
        if let Some(&k) = ids.iter().find(|&&k| k < 0 || k as u64 >= n_points as u64) {
            return Err(bad(
                path,
                conn_at,
                format!("cell {c}: point index {k} is out of range (there are {n_points} points)"),
            ));
        }
        if ty == VTK_TETRA {
            let [a, b, cc, d] = ids else {
                return Err(bad(
                    path,
                    format!("cell {c}"),
                    format!("a tetrahedron (type 10) needs 4 points, got {}", ids.len()),
                ));
            };
            tets.push([*a as u32, *b as u32, *cc as u32, *d as u32]);
        } else if !lower_dimensional(ty) {
            return Err(bad(
                path,
                format!("cell {c}"),
                format!(
                    "VTK cell type {ty} ({}) is not supported; only tetrahedra (type 10) are read",
                    cell_name(ty)
                ),
            ));
        }
    }
    if tets.is_empty() {
        return Err(bad(path, types_at, "no tetrahedra (VTK cell type 10)"));
    }
    tet_mesh(path, vertices, tets)
}

/// Values of a `DataArray`.
enum Values {
    Floats(Vec<f64>),
    Ints(Vec<i64>),
}

impl Values {
    fn floats(self) -> Vec<f64> {
        match self {
            Values::Floats(v) => v,
            Values::Ints(v) => v.into_iter().map(|x| x as f64).collect(),
        }
    }

    fn ints(self) -> std::result::Result<Vec<i64>, String> {
        match self {
            Values::Ints(v) => Ok(v),
            Values::Floats(_) => Err("must have an integer type".into()),
        }
    }
}

/// Decodes one inline `DataArray`.
fn decode(path: &Path, layout: &Layout, array: Node, at: &str) -> Result<Values> {
    let err = |r: String| -> Error {
        let name = array.attribute("Name").map(|n| format!("DataArray {n:?}: ")).unwrap_or_default();
        bad(path, at, format!("{name}{r}"))
    };
    let ty = array.attribute("type").ok_or_else(|| err("has no type".into()))?;
    let (size, float) = match ty {
        "Int8" | "UInt8" => (1, false),
        "Int16" | "UInt16" => (2, false),
        "Int32" | "UInt32" => (4, false),
        "Int64" | "UInt64" => (8, false),
        "Float32" => (4, true),
        "Float64" => (8, true),
        other => return Err(err(format!("type {other:?} is not supported"))),
    };
    let text = array.text().unwrap_or("");
    match array.attribute("format").unwrap_or("ascii") {
        "ascii" => {
            let words = text.split_whitespace();
            if float {
                words
                    .enumerate()
                    .map(|(i, w)| {
                        w.parse::<f64>().map_err(|_| err(format!("value {i} is not a number: {w:?}")))
                    })
                    .collect::<Result<_>>()
                    .map(Values::Floats)
            } else {
                words
                    .enumerate()
                    .map(|(i, w)| {
                        w.parse::<i64>().map_err(|_| err(format!("value {i} is not an integer: {w:?}")))
                    })
                    .collect::<Result<_>>()
                    .map(Values::Ints)
            }
        }
        "binary" => {
            let raw = base64_segments(text).map_err(&err)?;
            values(layout, &raw, ty, size, float).map_err(err)
        }
        "appended" => {
            let Some((payload, base64)) = &layout.appended else {
                return Err(err("format=\"appended\" but the file has no <AppendedData>".into()));
            };
            let offset = array.attribute("offset").unwrap_or("");
            let offset: usize = offset
                .trim()
                .parse()
                .map_err(|_| err(format!("offset {offset:?} is not a non-negative integer")))?;
            let tail = payload.get(offset..).ok_or_else(|| {
                err(format!("offset {offset} is past the appended data ({} bytes)", payload.len()))
            })?;
            let raw = if *base64 {
                base64_segments(&String::from_utf8_lossy(tail)).map_err(&err)?
            } else {
                tail.to_vec()
            };
            values(layout, &raw, ty, size, float).map_err(err)
        }
        other => Err(err(format!("format {other:?} is not supported (ascii, binary or appended)"))),
    }
}

/// Values of a binary array: `raw` is the VTK header and the (possibly compressed) data.
fn values(
    layout: &Layout,
    raw: &[u8],
    ty: &str,
    size: usize,
    float: bool,
) -> std::result::Result<Values, String> {
    let data = unpack(layout, raw)?;
    if data.len() % size != 0 {
        return Err(format!("{} bytes is not a whole number of {ty} values", data.len()));
    }
    let word = |c: &[u8]| -> [u8; 8] {
        let mut b = [0u8; 8];
        if layout.big_endian {
            for (k, &x) in c.iter().rev().enumerate() {
                b[k] = x;
            }
        } else {
            b[..c.len()].copy_from_slice(c);
        }
        b
    };
    let chunks = data.chunks_exact(size);
    if float {
        return Ok(Values::Floats(if size == 4 {
            chunks.map(|c| f32::from_bits(u64::from_le_bytes(word(c)) as u32) as f64).collect()
        } else {
            chunks.map(|c| f64::from_le_bytes(word(c))).collect()
        }));
    }
    let signed = ty.starts_with("Int");
    let mut out = Vec::with_capacity(data.len() / size);
    for (i, c) in chunks.enumerate() {
        let u = u64::from_le_bytes(word(c));
        let v = if signed {
            let shift = 64 - 8 * size as u32;
            ((u << shift) as i64) >> shift
        } else {
            i64::try_from(u).map_err(|_| format!("value {i} = {u} is too large"))?
        };
        out.push(v);
    }
    Ok(Values::Ints(out))
}

/// Decodes base64 text that may be several padded base64 strings one after the other (VTK and
/// meshio encode the header and the data separately).
fn base64_segments(text: &str) -> std::result::Result<Vec<u8>, String> {
    let clean: Vec<u8> = text.bytes().filter(|b| !b.is_ascii_whitespace()).collect();
    let mut out = Vec::with_capacity(clean.len() / 4 * 3);
    let mut start = 0;
    for k in 0..clean.len() {
        let ends = clean[k] == b'=' && clean.get(k + 1).is_none_or(|&b| b != b'=');
        if ends || k + 1 == clean.len() {
            base64::engine::general_purpose::STANDARD
                .decode_vec(&clean[start..=k], &mut out)
                .map_err(|e| format!("bad base64 at character {start}: {e}"))?;
            start = k + 1;
        }
    }
    Ok(out)
}

/// Strips the VTK binary header and decompresses if needed.
fn unpack(layout: &Layout, raw: &[u8]) -> std::result::Result<Vec<u8>, String> {
    let h = if layout.header_u64 { 8 } else { 4 };
    let word = |k: usize| -> std::result::Result<u64, String> {
        let c = raw.get(k * h..(k + 1) * h).ok_or("binary data ends inside its header")?;
        let mut b = [0u8; 8];
        if layout.big_endian {
            for (i, &x) in c.iter().rev().enumerate() {
                b[i] = x;
            }
        } else {
            b[..h].copy_from_slice(c);
        }
        Ok(u64::from_le_bytes(b))
    };
    if !layout.zlib {
        let n = word(0)?;
        let data = &raw[h..];
        if n > data.len() as u64 {
            return Err(format!("the header says {n} bytes, the data has {}", data.len()));
        }
        return Ok(data[..n as usize].to_vec());
    }
    let blocks = word(0)?;
    let block_size = word(1)?;
    let last_size = word(2)?;
    if blocks > (raw.len() / h) as u64 {
        return Err(format!("the header declares {blocks} compressed blocks, more than the data can hold"));
    }
    let blocks = blocks as usize;
    let mut offset = (3 + blocks) * h;
    if offset > raw.len() {
        return Err("binary data ends inside its header".into());
    }
    let mut out = Vec::new();
    for b in 0..blocks {
        let size = word(3 + b)? as usize;
        let chunk = raw
            .get(offset..offset.saturating_add(size))
            .ok_or(format!("compressed block {b} is truncated"))?;
        offset += size;
        let expected = if b + 1 == blocks && last_size != 0 { last_size } else { block_size };
        let before = out.len();
        flate2::read::ZlibDecoder::new(chunk)
            .take(expected.saturating_add(1))
            .read_to_end(&mut out)
            .map_err(|e| format!("compressed block {b}: {e}"))?;
        if (out.len() - before) as u64 != expected {
            return Err(format!(
                "compressed block {b} holds {} bytes, the header says {expected}",
                out.len() - before
            ));
        }
    }
    Ok(out)
}

/// Writes an ASCII `.vtu` of the tets (the writer of [`super::frame`], with no data).
pub fn write(mesh: &TetMesh, path: &Path) -> Result<()> {
    let cells = Cells { tets: &mesh.tets, ..Cells::default() };
    write_bytes(path, frame::vtu_text(&mesh.vertices, &cells, &[]).as_bytes())
}

#[cfg(test)]
mod tests {
    use std::io::Write as _;

    use base64::Engine as _;

    use super::{Layout, base64_segments, unpack};

    fn b64(bytes: &[u8]) -> String {
        base64::engine::general_purpose::STANDARD.encode(bytes)
    }

    #[test]
    fn zlib_blocks_with_a_big_endian_uint64_header() {
        let data: Vec<u8> = (0..100u8).collect();
        let block = 40usize;
        let compressed: Vec<Vec<u8>> = data
            .chunks(block)
            .map(|c| {
                let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
                e.write_all(c).unwrap();
                e.finish().unwrap()
            })
            .collect();
        let mut header = Vec::new();
        for v in [3u64, block as u64, 20].into_iter().chain(compressed.iter().map(|c| c.len() as u64)) {
            header.extend_from_slice(&v.to_be_bytes());
        }
        let text = format!("\n  {}{}\n", b64(&header), b64(&compressed.concat()));
        let raw = base64_segments(&text).unwrap();
        let layout = Layout { appended: None, big_endian: true, header_u64: true, zlib: true };
        assert_eq!(unpack(&layout, &raw).unwrap(), data);
        // A block that holds less than its header says is an error, not a panic.
        let mut short = raw.clone();
        short.truncate(raw.len() - 3);
        assert!(unpack(&layout, &short).is_err());
    }

    #[test]
    fn uncompressed_header_and_data_encoded_together_or_apart() {
        let data = [1u8, 2, 3, 4, 5, 6, 7];
        let header = (data.len() as u32).to_le_bytes();
        let layout = Layout { appended: None, big_endian: false, header_u64: false, zlib: false };
        let together = b64(&[&header[..], &data[..]].concat());
        let apart = format!("{}{}", b64(&header), b64(&data));
        for text in [together, apart] {
            assert_eq!(unpack(&layout, &base64_segments(&text).unwrap()).unwrap(), data, "{text}");
        }
        assert!(base64_segments("AAAA*AAA").is_err());
        assert!(unpack(&layout, &[9, 0, 0, 0, 1]).is_err());
    }
}
