//! Wavefront OBJ surfaces, parsed by `tobj`.
//!
//! Reading keeps `v` positions and `f` faces only: materials, normals, texture coordinates,
//! points and lines are ignored. A polygon `a b c d ...` becomes the fan `(a b c) (a c d) ...`.
//! All objects and groups are merged into one surface. `tobj` renumbers each object's vertices
//! to the ones it uses, so a vertex shared by two objects comes back once per object; such copies
//! (the same position bits, in different objects) are merged again, which restores the file's
//! connectivity. Vertices used by no face are dropped; the others are numbered in order of first
//! use by a face, object by object (not in `v` line order).
//!
//! `tobj` reports the kind of a syntax error but not its line, so on error the file is scanned
//! again to find the first line of that kind that is at fault.
//!
//! Writing prints `v x y z` (shortest round-trip decimals) and 1-based `f a b c` lines.

use std::collections::HashMap;
use std::io::Cursor;
use std::path::Path;

use nalgebra::Vector3;

use super::{bad, push_f64, read_text, surface, write_bytes};
use crate::error::Result;
use crate::mesh::TriMesh;

/// Reads an OBJ surface.
pub fn read(path: &Path) -> Result<TriMesh> {
    let text = read_text(path)?;
    // Other crates may turn on tobj's optional features, which add fields: keep the default.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        single_index: false,
        triangulate: false,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let loaded = tobj::load_obj_buf(&mut Cursor::new(text.as_bytes()), &options, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    });
    let models = match loaded {
        Ok((models, _materials_ignored)) => models,
        Err(e) => return Err(locate(path, &text, e)),
    };
    let mut vertices: Vec<Vector3<f64>> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    // Position bits -> (merged index, model that first had it).
    let mut seen: HashMap<[u64; 3], (u32, usize)> = HashMap::new();
    for (m, model) in models.iter().enumerate() {
        let mesh = &model.mesh;
        let mut local = Vec::with_capacity(mesh.positions.len() / 3);
        for p in mesh.positions.chunks_exact(3) {
            let v = Vector3::new(p[0], p[1], p[2]);
            let key = [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()];
            let index = match seen.get(&key) {
                Some(&(i, owner)) if owner != m => i,
                _ => {
                    let i = u32::try_from(vertices.len())
                        .map_err(|_| bad(path, "vertices", "more than 2^32 vertices"))?;
                    vertices.push(v);
                    seen.entry(key).or_insert((i, m));
                    i
                }
            };
            local.push(index);
        }
        let arities: Vec<u32> = if mesh.face_arities.is_empty() {
            vec![3; mesh.indices.len() / 3]
        } else {
            mesh.face_arities.clone()
        };
        let mut start = 0usize;
        for &n in &arities {
            let Some(face) = mesh.indices.get(start..start + n as usize) else {
                return Err(bad(
                    path,
                    format!("object {:?}", model.name),
                    "face list shorter than its arities",
                ));
            };
            start += n as usize;
            if n < 3 {
                return Err(bad(
                    path,
                    format!("object {:?}", model.name),
                    format!("a face with {n} vertices"),
                ));
            }
            let corner = |k: usize| local.get(face[k] as usize).copied().unwrap_or(u32::MAX);
            for k in 1..face.len() - 1 {
                triangles.push([corner(0), corner(k), corner(k + 1)]);
            }
        }
    }
    surface(path, vertices, triangles)
}

/// Finds the line at fault for a `tobj` error.
fn locate(path: &Path, text: &str, e: tobj::LoadError) -> crate::error::Error {
    use tobj::LoadError as L;
    let mut positions = 0usize;
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let key = words.next();
        let words: Vec<&str> = words.collect();
        let at = format!("line {}", i + 1);
        match (key, &e) {
            (Some("v"), L::PositionParseError | L::ColorParseError | L::ScalingByZeroError) => {
                let numbers = words.iter().filter(|w| w.parse::<f64>().is_ok()).count();
                if numbers != words.len() || !matches!(words.len(), 3 | 4 | 6) {
                    return bad(
                        path,
                        at,
                        format!("a vertex needs 3 numbers (optionally w or r g b), got {words:?}"),
                    );
                }
                if words.len() == 4 && words[3].parse::<f64>() == Ok(0.0) {
                    return bad(path, at, "vertex weight w is 0");
                }
            }
            (Some("vt"), L::TexcoordParseError)
                if words.iter().take(2).any(|w| w.parse::<f64>().is_err()) || words.len() < 2 =>
            {
                return bad(path, at, format!("a texture coordinate needs 2 numbers, got {words:?}"));
            }
            (Some("vn"), L::NormalParseError)
                if words.iter().take(3).any(|w| w.parse::<f64>().is_err()) || words.len() < 3 =>
            {
                return bad(path, at, format!("a normal needs 3 numbers, got {words:?}"));
            }
            (Some("f" | "l"), L::FaceParseError | L::FaceVertexOutOfBounds | L::InvalidPolygon) => {
                for w in &words {
                    let v = w.split('/').next().unwrap_or("");
                    match v.parse::<i64>() {
                        Err(_) => return bad(path, at, format!("face vertex {w:?} is not an index")),
                        Ok(k) => {
                            let resolved = if k < 0 { (positions as i64).saturating_add(k) } else { k - 1 };
                            if k == 0 || resolved < 0 || resolved >= positions as i64 {
                                return bad(
                                    path,
                                    at,
                                    format!(
                                        "face vertex index {k} is out of range ({positions} vertices so far)"
                                    ),
                                );
                            }
                        }
                    }
                    if w.split('/').count() > 3 {
                        return bad(path, at, format!("face vertex {w:?} has more than 3 indices"));
                    }
                }
            }
            _ => {}
        }
        if key == Some("v") {
            positions += 1;
        }
    }
    bad(path, "file", format!("OBJ parse error: {e}"))
}

/// Writes an OBJ surface.
pub fn write(mesh: &TriMesh, path: &Path) -> Result<()> {
    let mut out = String::with_capacity(40 * mesh.vertices.len() + 24 * mesh.triangles.len() + 32);
    out.push_str("# written by hooke\n");
    for v in &mesh.vertices {
        out.push('v');
        for c in v.iter() {
            out.push(' ');
            push_f64(&mut out, *c);
        }
        out.push('\n');
    }
    for t in &mesh.triangles {
        out.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
    }
    write_bytes(path, out.as_bytes())
}
