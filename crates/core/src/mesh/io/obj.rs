//! Wavefront OBJ surfaces.
//!
//! Reading keeps `v` positions and `f` faces only: materials, normals, texture coordinates,
//! groups, points and lines are ignored. Vertices keep the file's order and numbering (all of
//! them, used by a face or not), so per-vertex data elsewhere still lines up. A polygon
//! `a b c d ...` becomes the fan `(a b c) (a c d) ...`; `v/vt/vn` and negative (relative)
//! indices are understood. Errors name the line. (The `tobj` crate renumbers vertices per
//! object, which loses the file's order, so the few lines of OBJ that matter are parsed here.)
//!
//! Writing prints `v x y z` (shortest round-trip decimals) and 1-based `f a b c` lines.

use std::path::Path;

use nalgebra::Vector3;

use super::{Tokens, bad, parse_coord, parse_num, read_text, surface, write_bytes};
use crate::error::Result;
use crate::mesh::TriMesh;

/// Reads an OBJ surface.
pub fn read(path: &Path) -> Result<TriMesh> {
    let (vertices, triangles) = read_raw(path)?;
    surface(path, vertices, triangles)
}

/// The vertices and triangles of an OBJ file, before validation.
pub(crate) fn read_raw(path: &Path) -> Result<super::RawSurface> {
    let text = read_text(path)?;
    let mut vertices: Vec<Vector3<f64>> = Vec::new();
    let mut faces: Vec<(usize, Vec<i64>)> = Vec::new();
    let mut lines = Tokens::new(&text, true);
    while let Some((line, tokens)) = lines.next_line() {
        let at = |reason: String| bad(path, format!("line {line}"), reason);
        match tokens[0] {
            "v" => {
                if tokens.len() < 4 {
                    return Err(at(format!("a vertex needs x y z, got {} values", tokens.len() - 1)));
                }
                let mut p = [0.0; 3];
                for (k, c) in p.iter_mut().enumerate() {
                    *c = parse_coord(tokens[k + 1], ["x", "y", "z"][k]).map_err(at)?;
                }
                vertices.push(Vector3::from(p));
            }
            "f" => {
                if tokens.len() < 4 {
                    return Err(at(format!("a face needs at least 3 vertices, got {}", tokens.len() - 1)));
                }
                let mut face = Vec::with_capacity(tokens.len() - 1);
                for t in &tokens[1..] {
                    // v, v/vt, v/vt/vn or v//vn: the position index is the first field
                    let first = t.split('/').next().unwrap_or("");
                    let k: i64 = parse_num(first, "a face's vertex index").map_err(at)?;
                    if k == 0 {
                        return Err(at("vertex indices start at 1 (or count back from -1), got 0".into()));
                    }
                    face.push(k);
                }
                faces.push((line, face));
            }
            _ => {} // normals, texture coordinates, groups, materials, lines, points
        }
    }
    let n = vertices.len() as i64;
    let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(faces.len());
    for (line, face) in faces {
        // a negative index counts back from the last vertex defined before the face; the
        // faces are resolved at the end, so only positive indices are allowed to look ahead
        let resolve = |k: i64| -> Result<u32> {
            let i = if k > 0 { k - 1 } else { n + k };
            if i < 0 || i >= n {
                return Err(bad(
                    path,
                    format!("line {line}"),
                    format!("vertex index {k} is out of range (the file has {n} vertices)"),
                ));
            }
            Ok(i as u32)
        };
        let idx: Vec<u32> = face.iter().map(|&k| resolve(k)).collect::<Result<_>>()?;
        for k in 1..idx.len() - 1 {
            triangles.push([idx[0], idx[k], idx[k + 1]]);
        }
    }
    if triangles.is_empty() {
        return Err(bad(path, "file", "has no faces"));
    }
    Ok((vertices, triangles))
}

/// Writes an OBJ surface (the text of [`super::frame`]).
pub fn write(mesh: &TriMesh, path: &Path) -> Result<()> {
    write_bytes(path, super::frame::obj_text(&mesh.vertices, &[], &mesh.triangles).as_bytes())
}
