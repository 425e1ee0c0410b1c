//! Gmsh `.msh` tet meshes: ASCII and binary 2.2, ASCII 4.1 and binary 4.1 read; ASCII 4.1 ([`write()`]) and
//! ASCII 2.2 ([`write_v22`]) written.
//!
//! Reading keeps the 4-node tetrahedra (element type 4). Lower-dimensional elements (points,
//! lines, triangles, quads of physical curves and surfaces) are skipped; any other volume element
//! (hexahedron, prism, pyramid, second-order tet, ...) is an error naming it, rather than a mesh
//! silently missing part of its volume. A tet listed more than once (MSH 2.2 writes an element
//! once per physical group) is kept once. Only nodes used by a tet are kept, numbered in
//! increasing node-tag order. `$Entities`, `$PhysicalNames` and all other sections are skipped.
//!
//! Errors are located at the line (ASCII) or byte offset (binary) of the value at fault.
//!
//! The reader is written here rather than taken from `mshio` 0.4: that crate reads 4.1 only and
//! panics on some malformed headers (unsupported data sizes) and on empty sections in debug
//! builds.
//!
//! Map of the module:
//! - this file: [`read`] (the `$MeshFormat` header, then the reader of its version), the element
//!   types hooke knows (`element_shape`, `keep_element`), and `build`, which turns what a reader
//!   collected (`Raw`: nodes and tets by tag) into a validated [`TetMesh`].
//! - `scanner`: `Scanner`, a position in the file that reads ASCII tokens or binary values and
//!   locates errors at a line or byte offset.
//! - `v2`: MSH 2.2, ASCII (`read_v2`, one record a line) and binary (`read_v2_binary`).
//! - `v41`: MSH 4.1, ASCII or binary (`read_v41`).
//! - `writer`: [`write()`] (ASCII 4.1) and [`write_v22`] (ASCII 2.2).

mod scanner;
mod v2;
mod v41;
mod writer;

use std::path::Path;

use nalgebra::Vector3;

use super::{bad, read_bytes, tet_mesh};
use crate::error::Result;
use crate::mesh::TetMesh;
use scanner::Scanner;
use v2::{read_v2, read_v2_binary};
use v41::read_v41;

pub use writer::{write, write_v22};

/// Nodes per element and dimension of the Gmsh element types hooke knows.
fn element_shape(t: i64) -> Option<(usize, u8)> {
    Some(match t {
        1 => (2, 1),
        2 => (3, 2),
        3 => (4, 2),
        4 => (4, 3),
        5 => (8, 3),
        6 => (6, 3),
        7 => (5, 3),
        8 => (3, 1),
        9 => (6, 2),
        10 => (9, 2),
        11 => (10, 3),
        12 => (27, 3),
        13 => (18, 3),
        14 => (14, 3),
        15 => (1, 0),
        16 => (8, 2),
        17 => (20, 3),
        18 => (15, 3),
        19 => (13, 3),
        20 => (9, 2),
        21 => (10, 2),
        22 => (12, 2),
        23 | 24 => (15, 2),
        25 => (21, 2),
        26 => (4, 1),
        27 => (5, 1),
        28 => (6, 1),
        29 => (20, 3),
        30 => (35, 3),
        31 => (56, 3),
        92 => (64, 3),
        93 => (125, 3),
        _ => return None,
    })
}

/// What a reader collected: nodes by tag, and tets by node tag with where each was read.
#[derive(Default)]
struct Raw {
    nodes: Vec<(u64, Vector3<f64>, String)>,
    tets: Vec<([u64; 4], u64, String)>,
    saw_nodes: bool,
    saw_elements: bool,
}

/// Reads a Gmsh mesh (ASCII or binary 2.2, ASCII or binary 4.1).
pub fn read(path: &Path) -> Result<TetMesh> {
    let bytes = read_bytes(path)?;
    let mut s = Scanner { b: &bytes, pos: 0, binary: None, size_t: 8, path };
    s.skip_ws();
    let first = s.line_text();
    if first.trim() != "$MeshFormat" {
        return Err(s.err_here(format!("expected $MeshFormat, got {:?}", shorten(&first))));
    }
    let format_line = s.line_text();
    let words: Vec<&str> = format_line.split_whitespace().collect();
    if words.len() != 3 {
        return Err(s.err_line_before(format!(
            "expected \"version file-type data-size\", got {:?}",
            shorten(&format_line)
        )));
    }
    let version = words[0];
    let file_type = words[1];
    if file_type != "0" && file_type != "1" {
        return Err(
            s.err_line_before(format!("file type must be 0 (ASCII) or 1 (binary), got {file_type:?}"))
        );
    }
    let binary = file_type == "1";
    let raw = if version.starts_with("2.") {
        if binary {
            if words[2] != "8" {
                return Err(s.err_line_before(format!("data size must be 8, got {:?}", words[2])));
            }
            s.binary = Some(s.endianness()?);
            s.expect_tag("$EndMeshFormat")?;
            return build(path, read_v2_binary(&mut s)?);
        }
        let text = std::str::from_utf8(&bytes)
            .map_err(|_| bad(path, "file", "an ASCII MSH file must be UTF-8 text"))?;
        read_v2(path, text)?
    } else if version == "4.1" {
        s.size_t = match words[2] {
            "4" => 4,
            "8" => 8,
            other => return Err(s.err_line_before(format!("data size must be 4 or 8, got {other:?}"))),
        };
        if binary {
            s.binary = Some(s.endianness()?);
        }
        s.expect_tag("$EndMeshFormat")?;
        read_v41(&mut s)?
    } else {
        return Err(s.err_line_before(format!("MSH version {version:?} is not supported (2.2 and 4.1 are)")));
    };
    build(path, raw)
}

/// Turns node tags into compact indices and validates.
fn build(path: &Path, raw: Raw) -> Result<TetMesh> {
    if !raw.saw_nodes {
        return Err(bad(path, "file", "no $Nodes section"));
    }
    if !raw.saw_elements {
        return Err(bad(path, "file", "no $Elements section"));
    }
    if raw.tets.is_empty() {
        return Err(bad(path, "$Elements", "no 4-node tetrahedra (element type 4)"));
    }
    // MSH 2.2 repeats an element once per physical group it belongs to: keep the first copy.
    let mut raw = raw;
    let mut seen = std::collections::HashSet::with_capacity(raw.tets.len());
    raw.tets.retain(|(t, _, _)| {
        let mut key = *t;
        key.sort_unstable();
        seen.insert(key)
    });
    let mut nodes = raw.nodes;
    nodes.sort_by_key(|n| n.0);
    if let Some(w) = nodes.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(bad(path, w[1].2.clone(), format!("node tag {} is defined twice", w[1].0)));
    }
    let mut used: Vec<u64> = raw.tets.iter().flat_map(|t| t.0).collect();
    used.sort_unstable();
    used.dedup();
    let mut vertices = Vec::with_capacity(used.len());
    for &tag in &used {
        match nodes.binary_search_by_key(&tag, |n| n.0) {
            Ok(k) => vertices.push(nodes[k].1),
            Err(_) => {
                let (_, elem, at) =
                    raw.tets.iter().find(|t| t.0.contains(&tag)).expect("tag comes from a tet");
                return Err(bad(
                    path,
                    at.clone(),
                    format!("element {elem} uses node {tag}, which $Nodes does not define"),
                ));
            }
        }
    }
    let tets = raw
        .tets
        .iter()
        .map(|(t, _, _)| t.map(|tag| used.binary_search(&tag).map_or(u32::MAX, |k| k as u32)))
        .collect();
    tet_mesh(path, vertices, tets)
}

fn shorten(s: &str) -> String {
    let s = s.trim_end();
    if s.chars().count() > 60 {
        format!("{}...", s.chars().take(60).collect::<String>())
    } else {
        s.to_string()
    }
}

/// Checks an element type and dimension; `Ok(true)` for a tet to keep, `Ok(false)` to skip.
fn keep_element(path: &Path, at: &str, tag: u64, ty: i64) -> Result<bool> {
    match element_shape(ty) {
        Some((_, d)) if d < 3 => Ok(false),
        Some(_) if ty == 4 => Ok(true),
        Some((n, _)) => Err(bad(
            path,
            at,
            format!(
                "element {tag} has type {ty} ({n}-node volume element); only 4-node tetrahedra (type 4) are supported"
            ),
        )),
        None => Err(bad(path, at, format!("element {tag} has unknown element type {ty}"))),
    }
}
