//! PLY surfaces: ASCII and binary (little and big endian) read with `ply-rs-bw`; binary little
//! endian with double coordinates written.
//!
//! The `vertex` element must have scalar `x`, `y`, `z` properties (float or double; integer
//! types are accepted too); the `face` element a list property `vertex_indices` or
//! `vertex_index` of any integer type. Polygons are fan-triangulated. Other elements and
//! properties (normals, colours, edges, ...) are read past and ignored. Errors are located at
//! the line (ASCII) or byte offset (binary) of the element at fault.

use std::io::Cursor;
use std::path::Path;

use nalgebra::Vector3;
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{DefaultElement, ElementDef, Encoding, Property};

use super::{bad, read_bytes, surface, write_bytes};
use crate::error::Result;
use crate::mesh::TriMesh;

/// Reads a PLY surface.
pub fn read(path: &Path) -> Result<TriMesh> {
    let (vertices, triangles) = read_raw(path)?;
    surface(path, vertices, triangles)
}

/// The vertices and triangles of a PLY file, before validation.
pub(crate) fn read_raw(path: &Path) -> Result<super::RawSurface> {
    let bytes = read_bytes(path)?;
    let parser = Parser::<DefaultElement>::new();
    let mut reader = Reader::new(Cursor::new(bytes.as_slice()));
    let header = parser.read_header(&mut reader).map_err(|e| {
        let at = e.line().map_or_else(|| "header".to_string(), |l| format!("line {l}"));
        bad(path, at, format!("bad PLY header: {}", strip_line(&e.to_string())))
    })?;
    let start = reader.get_ref().position() as usize;

    let mut vertices: Vec<Vector3<f64>> = Vec::new();
    // Faces with the location of each, for messages.
    let mut faces: Vec<(Vec<i64>, String)> = Vec::new();
    let mut have_vertex = false;
    let mut have_face = false;

    let mut handle = |def: &ElementDef, i: usize, element: DefaultElement, at: String| -> Result<()> {
        match def.name.as_str() {
            "vertex" => {
                let mut p = [0.0; 3];
                for (k, name) in ["x", "y", "z"].iter().enumerate() {
                    p[k] = match element.get(*name).and_then(scalar) {
                        Some(x) if x.is_finite() => x,
                        Some(x) => {
                            return Err(bad(path, at, format!("vertex {i}: {name} = {x} is not finite")));
                        }
                        None => {
                            return Err(bad(
                                path,
                                "header",
                                format!("element vertex needs a scalar property {name}"),
                            ));
                        }
                    };
                }
                vertices.push(Vector3::new(p[0], p[1], p[2]));
            }
            "face" => {
                let list =
                    element.get("vertex_indices").or_else(|| element.get("vertex_index")).and_then(int_list);
                match list {
                    Some(list) => faces.push((list, at)),
                    None => {
                        return Err(bad(
                            path,
                            "header",
                            "element face needs an integer list property vertex_indices or vertex_index",
                        ));
                    }
                }
            }
            _ => {}
        }
        Ok(())
    };

    match header.encoding {
        Encoding::Ascii => {
            let first_line = bytes[..start].iter().filter(|&&b| b == b'\n').count() + 1;
            let text = std::str::from_utf8(&bytes[start..]).map_err(|_| {
                bad(path, format!("line {first_line}"), "ASCII PLY data is not valid UTF-8 text")
            })?;
            let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
            for def in header.elements.values() {
                have_vertex |= def.name == "vertex";
                have_face |= def.name == "face";
                for i in 0..def.count {
                    let Some((l, line)) = lines.next() else {
                        return Err(bad(
                            path,
                            format!("line {}", first_line + text.lines().count()),
                            format!("file ends after {i} of {} {} elements", def.count, def.name),
                        ));
                    };
                    let at = format!("line {}", first_line + l);
                    let element = parser.read_ascii_element(line, def).map_err(|e| {
                        bad(path, at.clone(), format!("{} {i}: {}", def.name, one_line(&e.to_string())))
                    })?;
                    handle(def, i, element, at)?;
                }
            }
        }
        encoding => {
            let mut cursor = Cursor::new(&bytes[start..]);
            for def in header.elements.values() {
                have_vertex |= def.name == "vertex";
                have_face |= def.name == "face";
                for i in 0..def.count {
                    let offset = start + cursor.position() as usize;
                    let at = format!("byte {offset}");
                    let read = if encoding == Encoding::BinaryLittleEndian {
                        parser.read_little_endian_element(&mut cursor, def)
                    } else {
                        parser.read_big_endian_element(&mut cursor, def)
                    };
                    let element = read.map_err(|e| {
                        let reason = if e.kind() == std::io::ErrorKind::UnexpectedEof {
                            format!("file ends inside {} {i} (of {})", def.name, def.count)
                        } else {
                            format!("{} {i}: {}", def.name, one_line(&e.to_string()))
                        };
                        bad(path, at.clone(), reason)
                    })?;
                    handle(def, i, element, at)?;
                }
            }
        }
    }
    if !have_vertex || !have_face {
        return Err(bad(path, "header", "a PLY surface needs a vertex and a face element"));
    }
    let n = vertices.len() as i64;
    let mut triangles = Vec::with_capacity(faces.len());
    for (f, (list, at)) in faces.iter().enumerate() {
        if list.len() < 3 {
            return Err(bad(
                path,
                at.clone(),
                format!("face {f} has {} vertices, at least 3 are needed", list.len()),
            ));
        }
        if let Some(&k) = list.iter().find(|&&k| k < 0 || k >= n) {
            return Err(bad(
                path,
                at.clone(),
                format!("face {f}: vertex index {k} is out of range (there are {n} vertices)"),
            ));
        }
        for k in 1..list.len() - 1 {
            triangles.push([list[0] as u32, list[k] as u32, list[k + 1] as u32]);
        }
    }
    Ok((vertices, triangles))
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Float(x) => x as f64,
        Property::Double(x) => x,
        Property::Char(x) => x as f64,
        Property::UChar(x) => x as f64,
        Property::Short(x) => x as f64,
        Property::UShort(x) => x as f64,
        Property::Int(x) => x as f64,
        Property::UInt(x) => x as f64,
        _ => return None,
    })
}

fn int_list(p: &Property) -> Option<Vec<i64>> {
    Some(match p {
        Property::ListChar(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUChar(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListShort(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUShort(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListInt(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUInt(v) => v.iter().map(|&x| x as i64).collect(),
        _ => return None,
    })
}

/// ply-rs messages carry tabs and newlines; keep one line.
fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Drops ply-rs's own "Line N: " prefix (the location says it already).
fn strip_line(s: &str) -> String {
    let s = one_line(s);
    match s.strip_prefix("Line ").and_then(|r| r.split_once(": ")) {
        Some((n, rest)) if n.chars().all(|c| c.is_ascii_digit()) => rest.to_string(),
        _ => s,
    }
}

/// Writes a binary little-endian PLY surface with double coordinates and `uint` indices.
pub fn write(mesh: &TriMesh, path: &Path) -> Result<()> {
    write_bytes(path, &super::frame::ply_bytes(&mesh.vertices, &mesh.triangles))
}
