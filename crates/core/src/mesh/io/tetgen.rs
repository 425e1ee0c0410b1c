//! TetGen `.node` + `.ele` pairs.
//!
//! The path may name either file (`mesh.node`, `mesh.ele`, `mesh.1.node`, ...); both are read
//! from the same stem. Numbering may start at 0 or 1: the first point number of the `.node` file
//! decides, and points must then be numbered consecutively. Attribute and boundary-marker
//! columns (as declared in each file's first line) are ignored, `#` starts a comment. Only
//! 4-node tets are read (not TetGen's second-order 10-node output).
//!
//! Writing produces both files with TetGen's default numbering from 1, no attributes and no
//! markers: `.node` lines `i x y z`, `.ele` lines `i a b c d`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use super::{Tokens, bad, parse_coord, parse_num, push_f64, read_text, tet_mesh, write_bytes};
use crate::error::Result;
use crate::mesh::TetMesh;

/// The `.node` and `.ele` paths of the pair that `path` names.
///
/// ```
/// use std::path::Path;
/// use hooke_core::mesh::io::tetgen::pair;
/// let (node, ele) = pair(Path::new("out/bunny.1.ele"));
/// assert_eq!((node.to_str(), ele.to_str()), (Some("out/bunny.1.node"), Some("out/bunny.1.ele")));
/// ```
pub fn pair(path: &Path) -> (PathBuf, PathBuf) {
    (path.with_extension("node"), path.with_extension("ele"))
}

/// Reads a TetGen pair.
pub fn read(path: &Path) -> Result<TetMesh> {
    let (node_path, ele_path) = pair(path);
    let node_text = read_text(&node_path)?;
    let ele_text = read_text(&ele_path)?;

    let (vertices, first) = read_node(&node_path, &node_text)?;
    let tets = read_ele(&ele_path, &ele_text, first, vertices.len())?;
    tet_mesh(&ele_path, vertices, tets)
}

fn header(path: &Path, t: &mut Tokens, what: &str, min: usize, max: usize) -> Result<(usize, Vec<usize>)> {
    let (l, words) =
        t.next_line().ok_or_else(|| bad(path, "line 1", format!("empty file: no {what} header")))?;
    if words.len() < min || words.len() > max {
        return Err(bad(
            path,
            format!("line {l}"),
            format!("the header needs {min} to {max} numbers, got {words:?}"),
        ));
    }
    let mut v = Vec::with_capacity(words.len());
    for w in &words {
        v.push(parse_num::<usize>(w, "a header value").map_err(|r| bad(path, format!("line {l}"), r))?);
    }
    Ok((l, v))
}

fn read_node(path: &Path, text: &str) -> Result<(Vec<Vector3<f64>>, usize)> {
    let mut t = Tokens::new(text, true);
    let (l, h) = header(path, &mut t, "node", 1, 4)?;
    let n = h[0];
    let dim = h.get(1).copied().unwrap_or(3);
    let attributes = h.get(2).copied().unwrap_or(0);
    let markers = h.get(3).copied().unwrap_or(0);
    if dim != 3 {
        return Err(bad(path, format!("line {l}"), format!("dimension must be 3, got {dim}")));
    }
    if markers > 1 {
        return Err(bad(
            path,
            format!("line {l}"),
            format!("boundary marker flag must be 0 or 1, got {markers}"),
        ));
    }
    let columns = attributes.saturating_add(4 + markers);
    let mut vertices = Vec::with_capacity(n.min(text.len() / 8));
    let mut first = 0usize;
    for i in 0..n {
        let (l, words) = t.next_line().ok_or_else(|| {
            bad(path, format!("line {}", t.line + 1), format!("file ends after {i} of {n} points"))
        })?;
        let at = format!("line {l}");
        if words.len() != columns {
            return Err(bad(
                path,
                at,
                format!(
                    "a point needs {columns} values (number x y z, {attributes} attributes, {markers} markers), got {}",
                    words.len()
                ),
            ));
        }
        let number: usize = parse_num(words[0], "point number").map_err(|r| bad(path, at.clone(), r))?;
        if i == 0 {
            if number > 1 {
                return Err(bad(path, at, format!("the first point number must be 0 or 1, got {number}")));
            }
            first = number;
        } else if number != first + i {
            return Err(bad(
                path,
                at,
                format!("points must be numbered consecutively: expected {}, got {number}", first + i),
            ));
        }
        let mut p = [0.0; 3];
        for k in 0..3 {
            p[k] = parse_coord(words[k + 1], "coordinate")
                .map_err(|r| bad(path, at.clone(), format!("point {number}: {r}")))?;
        }
        vertices.push(Vector3::new(p[0], p[1], p[2]));
    }
    if let Some((l, words)) = t.next_line() {
        return Err(bad(
            path,
            format!("line {l}"),
            format!("the header declares {n} points but the file goes on: {words:?}"),
        ));
    }
    Ok((vertices, first))
}

fn read_ele(path: &Path, text: &str, first: usize, n: usize) -> Result<Vec<[u32; 4]>> {
    let mut t = Tokens::new(text, true);
    let (l, h) = header(path, &mut t, "element", 1, 3)?;
    let m = h[0];
    let per = h.get(1).copied().unwrap_or(4);
    let region = h.get(2).copied().unwrap_or(0);
    if per != 4 {
        return Err(bad(
            path,
            format!("line {l}"),
            format!("only 4 nodes per tet are supported, the header says {per}"),
        ));
    }
    if region > 1 {
        return Err(bad(
            path,
            format!("line {l}"),
            format!("region attribute flag must be 0 or 1, got {region}"),
        ));
    }
    let columns = 5 + region;
    let mut tets = Vec::with_capacity(m.min(text.len() / 10));
    let mut first_tet = 0usize;
    for i in 0..m {
        let (l, words) = t.next_line().ok_or_else(|| {
            bad(path, format!("line {}", t.line + 1), format!("file ends after {i} of {m} tets"))
        })?;
        let at = format!("line {l}");
        if words.len() != columns {
            return Err(bad(path, at, format!("a tet needs {columns} values, got {}", words.len())));
        }
        let number: usize = parse_num(words[0], "tet number").map_err(|r| bad(path, at.clone(), r))?;
        if i == 0 {
            if number > 1 {
                return Err(bad(path, at, format!("the first tet number must be 0 or 1, got {number}")));
            }
            first_tet = number;
        } else if number != first_tet + i {
            return Err(bad(
                path,
                at,
                format!("tets must be numbered consecutively: expected {}, got {number}", first_tet + i),
            ));
        }
        let mut tet = [0u32; 4];
        for k in 0..4 {
            let v: usize = parse_num(words[k + 1], "node number")
                .map_err(|r| bad(path, at.clone(), format!("tet {number}: {r}")))?;
            if v < first || v - first >= n {
                return Err(bad(
                    path,
                    at,
                    format!(
                        "tet {number}: node {v} is out of range (the .node file has {first}..={})",
                        first as i64 + n as i64 - 1
                    ),
                ));
            }
            tet[k] = (v - first) as u32;
        }
        tets.push(tet);
    }
    if let Some((l, words)) = t.next_line() {
        return Err(bad(
            path,
            format!("line {l}"),
            format!("the header declares {m} tets but the file goes on: {words:?}"),
        ));
    }
    Ok(tets)
}

/// Writes both files of a TetGen pair, numbered from 1.
pub fn write(mesh: &TetMesh, path: &Path) -> Result<()> {
    let (node_path, ele_path) = pair(path);
    let mut node = String::with_capacity(64 * mesh.vertices.len() + 64);
    let _ = writeln!(node, "# written by hooke\n{} 3 0 0", mesh.vertices.len());
    for (i, p) in mesh.vertices.iter().enumerate() {
        let _ = write!(node, "{}", i + 1);
        for c in p.iter() {
            node.push(' ');
            push_f64(&mut node, *c);
        }
        node.push('\n');
    }
    let mut ele = String::with_capacity(48 * mesh.tets.len() + 64);
    let _ = writeln!(ele, "# written by hooke\n{} 4 0", mesh.tets.len());
    for (e, t) in mesh.tets.iter().enumerate() {
        let _ = writeln!(ele, "{} {} {} {} {}", e + 1, t[0] + 1, t[1] + 1, t[2] + 1, t[3] + 1);
    }
    write_bytes(&node_path, node.as_bytes())?;
    write_bytes(&ele_path, ele.as_bytes())
}
