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

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Vector3;

use super::{Tokens, bad, parse_coord, parse_num, push_f64, read_bytes, tet_mesh, write_bytes};
use crate::error::{Error, Result};
use crate::mesh::TetMesh;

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

/// ASCII 2.2: one record a line.
fn read_v2(path: &Path, text: &str) -> Result<Raw> {
    let mut raw = Raw::default();
    let mut t = Tokens::new(text, false);
    let at = |l: usize| format!("line {l}");
    let err = |l: usize, r: String| bad(path, at(l), r);
    while let Some((l, line)) = t.next_line() {
        let Some(name) = line[0].strip_prefix('$') else {
            return Err(err(l, format!("expected a section such as $Nodes, got {:?}", line[0])));
        };
        let end = format!("$End{name}");
        match name {
            "Nodes" | "Elements" => {
                let (l, head) =
                    t.next_line().ok_or_else(|| err(t.line, format!("file ends inside ${name}")))?;
                if head.len() != 1 {
                    return Err(err(
                        l,
                        format!("expected the number of {}, got {head:?}", name.to_lowercase()),
                    ));
                }
                let n: usize = parse_num(head[0], "count").map_err(|r| err(l, r))?;
                for i in 0..n {
                    let (l, rec) = t.next_line().ok_or_else(|| {
                        err(t.line, format!("file ends after {i} of {n} records of ${name}"))
                    })?;
                    if rec[0].starts_with('$') {
                        return Err(err(l, format!("${name} declares {n} records but has {i}")));
                    }
                    if name == "Nodes" {
                        if rec.len() != 4 {
                            return Err(err(
                                l,
                                format!("a node needs \"tag x y z\", got {} values", rec.len()),
                            ));
                        }
                        let tag: u64 = parse_num(rec[0], "node tag").map_err(|r| err(l, r))?;
                        let mut p = [0.0; 3];
                        for k in 0..3 {
                            p[k] = parse_coord(rec[k + 1], "coordinate")
                                .map_err(|r| err(l, format!("node {tag}: {r}")))?;
                        }
                        raw.nodes.push((tag, Vector3::new(p[0], p[1], p[2]), at(l)));
                    } else {
                        if rec.len() < 3 {
                            return Err(err(
                                l,
                                format!("an element needs \"tag type ntags ...\", got {rec:?}"),
                            ));
                        }
                        let tag: u64 = parse_num(rec[0], "element tag").map_err(|r| err(l, r))?;
                        let ty: i64 = parse_num(rec[1], "element type").map_err(|r| err(l, r))?;
                        let ntags: usize = parse_num(rec[2], "number of tags").map_err(|r| err(l, r))?;
                        let nodes = rec.get(ntags.saturating_add(3)..).unwrap_or(&[]);
                        if !keep_element(path, &at(l), tag, ty)? {
                            continue;
                        }
                        if nodes.len() != 4 {
                            return Err(err(
                                l,
                                format!(
                                    "element {tag} (tet) needs 4 nodes after its {ntags} tags, got {}",
                                    nodes.len()
                                ),
                            ));
                        }
                        let mut ids = [0u64; 4];
                        for k in 0..4 {
                            ids[k] = parse_num(nodes[k], "node tag")
                                .map_err(|r| err(l, format!("element {tag}: {r}")))?;
                        }
                        raw.tets.push((ids, tag, at(l)));
                    }
                }
                let (l, close) =
                    t.next_line().ok_or_else(|| err(t.line, format!("file ends before {end}")))?;
                if close[0] != end {
                    return Err(err(
                        l,
                        format!("${name} declares {n} records; expected {end}, got {:?}", close.join(" ")),
                    ));
                }
                if name == "Nodes" {
                    raw.saw_nodes = true;
                } else {
                    raw.saw_elements = true;
                }
            }
            _ => loop {
                let (_, skip) =
                    t.next_line().ok_or_else(|| err(l, format!("section ${name} has no {end}")))?;
                if skip[0] == end {
                    break;
                }
            },
        }
    }
    Ok(raw)
}

/// A position in the file, reading ASCII tokens or binary values of MSH 4.1.
struct Scanner<'a> {
    b: &'a [u8],
    pos: usize,
    /// `Some(big_endian)` for a binary file.
    binary: Option<bool>,
    size_t: usize,
    path: &'a Path,
}

impl Scanner<'_> {
    fn location(&self, pos: usize) -> String {
        if self.binary.is_some() {
            format!("byte {pos}")
        } else {
            format!("line {}", self.b[..pos.min(self.b.len())].iter().filter(|&&c| c == b'\n').count() + 1)
        }
    }

    fn err_at(&self, pos: usize, reason: impl Into<String>) -> Error {
        bad(self.path, self.location(pos), reason)
    }

    fn err_here(&self, reason: impl Into<String>) -> Error {
        self.err_at(self.pos.saturating_sub(1), reason)
    }

    /// An error on the line just read by [`Self::line_text`].
    fn err_line_before(&self, reason: impl Into<String>) -> Error {
        let line =
            self.b[..self.pos.saturating_sub(1).min(self.b.len())].iter().filter(|&&c| c == b'\n').count()
                + 1;
        bad(self.path, format!("line {line}"), reason)
    }

    /// The position of the next value (past whitespace in ASCII).
    fn mark(&mut self) -> usize {
        if self.binary.is_none() {
            self.skip_ws();
        }
        self.pos
    }

    fn skip_ws(&mut self) {
        while self.pos < self.b.len() && self.b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
    }

    /// The rest of the current line (lossy text), moving past its newline.
    fn line_text(&mut self) -> String {
        let start = self.pos;
        let end = self.b[start..].iter().position(|&c| c == b'\n').map_or(self.b.len(), |k| start + k);
        self.pos = (end + 1).min(self.b.len()).max(end);
        String::from_utf8_lossy(&self.b[start..end]).into_owned()
    }

    fn take(&mut self, n: usize) -> Result<&[u8]> {
        if self.b.len() - self.pos < n {
            return Err(self.err_at(self.pos, "file ends inside a binary value"));
        }
        let out = &self.b[self.pos..self.pos + n];
        self.pos += n;
        Ok(out)
    }

    fn token(&mut self, what: &str) -> Result<(&str, usize)> {
        self.skip_ws();
        let start = self.pos;
        while self.pos < self.b.len() && !self.b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        if start == self.pos {
            return Err(self.err_at(start, format!("file ends where {what} was expected")));
        }
        let text = std::str::from_utf8(&self.b[start..self.pos]).unwrap_or("\u{fffd}");
        if text.starts_with('$') {
            return Err(self.err_at(start, format!("expected {what}, found {text} (wrong count?)")));
        }
        Ok((text, start))
    }

    fn ascii<T: std::str::FromStr>(&mut self, what: &str) -> Result<T> {
        let (text, at) = self.token(what)?;
        let text = text.to_string();
        parse_num::<T>(&text, what).map_err(|r| self.err_at(at, r))
    }

    fn bin<const N: usize>(&mut self) -> Result<[u8; N]> {
        let big = self.binary == Some(true);
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N)?);
        if big {
            a.reverse();
        }
        Ok(a)
    }

    /// A `size_t` value.
    fn size(&mut self, what: &str) -> Result<u64> {
        match self.binary {
            None => self.ascii::<u64>(what),
            Some(_) if self.size_t == 4 => Ok(u32::from_le_bytes(self.bin::<4>()?) as u64),
            Some(_) => Ok(u64::from_le_bytes(self.bin::<8>()?)),
        }
    }

    /// A `size_t` count, checked against the bytes left so that a bogus count cannot allocate.
    fn count(&mut self, what: &str, bytes_each: usize) -> Result<usize> {
        let at = self.mark();
        let n = self.size(what)?;
        let left = (self.b.len() - self.pos) as u64;
        if n.saturating_mul(bytes_each as u64) > left {
            return Err(self.err_at(at, format!("{what} {n} is more than the rest of the file can hold")));
        }
        Ok(n as usize)
    }

    fn int(&mut self, what: &str) -> Result<i64> {
        match self.binary {
            None => self.ascii::<i64>(what),
            Some(_) => Ok(i32::from_le_bytes(self.bin::<4>()?) as i64),
        }
    }

    fn float(&mut self, what: &str) -> Result<f64> {
        let at = self.mark();
        let x = match self.binary {
            None => self.ascii::<f64>(what)?,
            Some(_) => f64::from_le_bytes(self.bin::<8>()?),
        };
        if x.is_finite() { Ok(x) } else { Err(self.err_at(at, format!("{what} is not finite ({x})"))) }
    }

    /// Skips whitespace and reads a `$Tag` line.
    /// The next section's header: its position and its name (after the `$`); `None` at the
    /// end of the file.
    fn section(&mut self) -> Result<Option<(usize, String)>> {
        self.skip_ws();
        if self.pos >= self.b.len() {
            return Ok(None);
        }
        let at = self.pos;
        let line = self.line_text();
        let line = line.trim_end();
        match line.strip_prefix('$') {
            Some(name) => Ok(Some((at, name.to_string()))),
            None => {
                Err(self.err_at(at, format!("expected a section such as $Nodes, got {:?}", shorten(line))))
            }
        }
    }

    /// The binary header's integer 1: `true` when it reads as big endian.
    fn endianness(&mut self) -> Result<bool> {
        let at = self.pos;
        let one = self.take(4)?;
        let one = [one[0], one[1], one[2], one[3]];
        if i32::from_le_bytes(one) == 1 {
            Ok(false)
        } else if i32::from_be_bytes(one) == 1 {
            Ok(true)
        } else {
            Err(bad(self.path, format!("byte {at}"), "the binary endianness check value is not 1"))
        }
    }

    /// A count written as a text line inside a binary MSH 2.2 file, checked against the bytes
    /// left (`bytes_each` at least per record).
    fn text_count(&mut self, what: &str, bytes_each: usize) -> Result<usize> {
        self.skip_ws();
        let at = self.pos;
        let line = self.line_text();
        let n: u64 = parse_num(line.trim(), what).map_err(|r| self.err_at(at, r))?;
        if n.saturating_mul(bytes_each as u64) > (self.b.len() - self.pos) as u64 {
            return Err(self.err_at(at, format!("{what} {n} is more than the rest of the file can hold")));
        }
        Ok(n as usize)
    }

    fn expect_tag(&mut self, tag: &str) -> Result<()> {
        self.skip_ws();
        let at = self.pos;
        let line = self.line_text();
        if line.trim_end() != tag {
            return Err(self.err_at(at, format!("expected {tag}, got {:?} (wrong count?)", shorten(&line))));
        }
        Ok(())
    }
}

/// Binary MSH 2.2: the counts as text lines, the records as 4-byte integers and 8-byte
/// doubles (nodes: tag, x, y, z; elements in blocks of one type: type, count, number of tags,
/// then per element its tag, its tags and its nodes).
fn read_v2_binary(s: &mut Scanner) -> Result<Raw> {
    let mut raw = Raw::default();
    let path = s.path;
    while let Some((at, name)) = s.section()? {
        let end = format!("$End{name}");
        match name.as_str() {
            "Nodes" => {
                let n = s.text_count("number of nodes", 28)?;
                for _ in 0..n {
                    let tag_at = s.pos;
                    let tag = s.int("node tag")?;
                    if tag < 1 {
                        return Err(s.err_at(tag_at, format!("node tag must be positive, got {tag}")));
                    }
                    let mut p = [0.0; 3];
                    for c in &mut p {
                        *c = s.float("coordinate")?;
                    }
                    raw.nodes.push((tag as u64, Vector3::new(p[0], p[1], p[2]), s.location(tag_at)));
                }
                s.expect_tag(&end)?;
                raw.saw_nodes = true;
            }
            "Elements" => {
                let n = s.text_count("number of elements", 12)?;
                let mut done = 0usize;
                while done < n {
                    let head_at = s.pos;
                    let ty = s.int("element type")?;
                    let follow = s.int("number of elements that follow")?;
                    let ntags = s.int("number of tags")?;
                    let Some((nodes, _)) = element_shape(ty) else {
                        return Err(s.err_at(head_at, format!("unknown element type {ty}")));
                    };
                    if follow < 1 || follow as usize > n - done || ntags < 0 {
                        return Err(s.err_at(
                            head_at,
                            format!(
                                "element block of {follow} elements with {ntags} tags does not fit the {} elements left",
                                n - done
                            ),
                        ));
                    }
                    let each = 4 * (1 + ntags as usize + nodes);
                    if (follow as usize).saturating_mul(each) > s.b.len() - s.pos {
                        return Err(s.err_at(head_at, "element block runs past the end of the file"));
                    }
                    for _ in 0..follow {
                        let el_at = s.pos;
                        let tag = s.int("element tag")?.max(0) as u64;
                        for _ in 0..ntags {
                            s.int("element tag value")?;
                        }
                        let mut ids = [0u64; 4];
                        for k in 0..nodes {
                            let node_at = s.pos;
                            let v = s.int("node tag")?;
                            if v < 1 {
                                return Err(s.err_at(
                                    node_at,
                                    format!("element {tag}: node tag {v} is not positive"),
                                ));
                            }
                            if let Some(id) = ids.get_mut(k) {
                                *id = v as u64;
                            }
                        }
                        let location = s.location(el_at);
                        if keep_element(path, &location, tag, ty)? {
                            raw.tets.push((ids, tag, location));
                        }
                    }
                    done += follow as usize;
                }
                s.expect_tag(&end)?;
                raw.saw_elements = true;
            }
            _ => {
                // other sections (names, binary data): skip to their closing line
                let close = format!("\n{end}");
                let rest = &s.b[s.pos..];
                match rest.windows(close.len()).position(|w| w == close.as_bytes()) {
                    Some(k) => {
                        s.pos += k + 1;
                        s.line_text();
                    }
                    None => return Err(s.err_at(at, format!("section ${name} has no {end}"))),
                }
            }
        }
    }
    Ok(raw)
}

/// MSH 4.1, ASCII or binary.
fn read_v41(s: &mut Scanner) -> Result<Raw> {
    let mut raw = Raw::default();
    let path = s.path;
    // The smallest number of bytes (binary) or characters (ASCII) a value takes, for count checks.
    let min = |s: &Scanner, bytes: usize| if s.binary.is_some() { bytes } else { 2 };
    while let Some((at, name)) = s.section()? {
        let end = format!("$End{name}");
        match name.as_str() {
            "Nodes" => {
                let blocks = s.count("number of node blocks", min(s, 16))?;
                let total_at = s.mark();
                let total = s.size("number of nodes")?;
                s.size("minimum node tag")?;
                s.size("maximum node tag")?;
                let mut seen = 0u64;
                for _ in 0..blocks {
                    let block_at = s.mark();
                    let dim = s.int("entity dimension")?;
                    s.int("entity tag")?;
                    let parametric = s.int("parametric flag")?;
                    let per_node = 3 + if parametric == 1 { dim.clamp(0, 3) as usize } else { 0 };
                    if parametric != 0 && parametric != 1 {
                        return Err(
                            s.err_at(block_at, format!("parametric flag must be 0 or 1, got {parametric}"))
                        );
                    }
                    let n = s.count("number of nodes in block", min(s, s.size_t + 8 * per_node))?;
                    let first = raw.nodes.len();
                    for _ in 0..n {
                        let tag_at = s.mark();
                        let tag = s.size("node tag")?;
                        raw.nodes.push((tag, Vector3::zeros(), s.location(tag_at)));
                    }
                    for k in 0..n {
                        let mut p = [0.0; 3];
                        for c in &mut p {
                            *c = s.float("node coordinate")?;
                        }
                        for _ in 3..per_node {
                            s.float("parametric coordinate")?;
                        }
                        raw.nodes[first + k].1 = Vector3::new(p[0], p[1], p[2]);
                    }
                    seen += n as u64;
                }
                if seen != total {
                    return Err(s.err_at(
                        total_at,
                        format!("$Nodes declares {total} nodes but its blocks hold {seen}"),
                    ));
                }
                raw.saw_nodes = true;
            }
            "Elements" => {
                let blocks = s.count("number of element blocks", min(s, 16))?;
                let total_at = s.mark();
                let total = s.size("number of elements")?;
                s.size("minimum element tag")?;
                s.size("maximum element tag")?;
                let mut seen = 0u64;
                for _ in 0..blocks {
                    let block_at = s.mark();
                    s.int("entity dimension")?;
                    s.int("entity tag")?;
                    let ty = s.int("element type")?;
                    let Some((per, _)) = element_shape(ty) else {
                        return Err(s.err_at(block_at, format!("unknown element type {ty}")));
                    };
                    let n = s.count("number of elements in block", min(s, s.size_t * (1 + per)))?;
                    for _ in 0..n {
                        let el_at = s.mark();
                        let tag = s.size("element tag")?;
                        let mut ids = [0u64; 4];
                        for k in 0..per {
                            let v = s.size("node tag")?;
                            if let Some(slot) = ids.get_mut(k) {
                                *slot = v;
                            }
                        }
                        let loc = s.location(el_at);
                        if keep_element(path, &loc, tag, ty)? {
                            raw.tets.push((ids, tag, loc));
                        }
                    }
                    seen += n as u64;
                }
                if seen != total {
                    return Err(s.err_at(
                        total_at,
                        format!("$Elements declares {total} elements but its blocks hold {seen}"),
                    ));
                }
                raw.saw_elements = true;
            }
            _ => {
                // Skip to the end tag (found by bytes, so that binary payloads are skipped too).
                let Some(k) = s.b[s.pos..].windows(end.len()).position(|w| w == end.as_bytes()) else {
                    return Err(s.err_at(at, format!("section ${name} has no {end}")));
                };
                s.pos += k;
            }
        }
        s.expect_tag(&end)?;
    }
    Ok(raw)
}

fn push_node_line(out: &mut String, p: &Vector3<f64>) {
    for (k, c) in p.iter().enumerate() {
        if k > 0 {
            out.push(' ');
        }
        push_f64(out, *c);
    }
    out.push('\n');
}

/// Writes Gmsh ASCII 4.1: one volume entity holding all nodes and tets, node tags `1..=n`.
pub fn write(mesh: &TetMesh, path: &Path) -> Result<()> {
    let n = mesh.vertices.len();
    let m = mesh.tets.len();
    let mut out = String::with_capacity(64 * n + 48 * m + 256);
    out.push_str("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Entities\n");
    if let Some((lo, hi)) = mesh.bounds() {
        out.push_str("0 0 0 1\n1");
        for c in lo.iter().chain(hi.iter()) {
            out.push(' ');
            push_f64(&mut out, *c);
        }
        out.push_str(" 0 0\n");
    } else {
        out.push_str("0 0 0 0\n");
    }
    out.push_str("$EndEntities\n$Nodes\n");
    if n == 0 {
        out.push_str("0 0 0 0\n");
    } else {
        let _ = writeln!(out, "1 {n} 1 {n}\n3 1 0 {n}");
        for i in 1..=n {
            let _ = writeln!(out, "{i}");
        }
        for p in &mesh.vertices {
            push_node_line(&mut out, p);
        }
    }
    out.push_str("$EndNodes\n$Elements\n");
    if m == 0 {
        out.push_str("0 0 0 0\n");
    } else {
        let _ = writeln!(out, "1 {m} 1 {m}\n3 1 4 {m}");
        for (e, t) in mesh.tets.iter().enumerate() {
            let _ = writeln!(out, "{} {} {} {} {}", e + 1, t[0] + 1, t[1] + 1, t[2] + 1, t[3] + 1);
        }
    }
    out.push_str("$EndElements\n");
    write_bytes(path, out.as_bytes())
}

/// Writes Gmsh ASCII 2.2: node tags `1..=n`, tets with two tags (physical 1, elementary 1).
///
/// ```
/// use hooke_core::mesh::{io, TetMesh};
/// use nalgebra::Vector3;
/// let tets = TetMesh::try_new(vec![Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()], vec![[0, 1, 2, 3]])
///     .unwrap();
/// let path = std::env::temp_dir().join(format!("hooke-doc-v22-{}.msh", std::process::id()));
/// io::msh::write_v22(&tets, &path).unwrap();
/// assert!(std::fs::read_to_string(&path).unwrap().starts_with("$MeshFormat\n2.2 0 8\n"));
/// assert_eq!(io::load_tets(&path).unwrap(), tets);
/// ```
pub fn write_v22(mesh: &TetMesh, path: &Path) -> Result<()> {
    let mut out = String::with_capacity(64 * mesh.vertices.len() + 48 * mesh.tets.len() + 128);
    let _ = write!(out, "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n{}\n", mesh.vertices.len());
    for (i, p) in mesh.vertices.iter().enumerate() {
        let _ = write!(out, "{} ", i + 1);
        push_node_line(&mut out, p);
    }
    let _ = write!(out, "$EndNodes\n$Elements\n{}\n", mesh.tets.len());
    for (e, t) in mesh.tets.iter().enumerate() {
        let _ = writeln!(out, "{} 4 2 1 1 {} {} {} {}", e + 1, t[0] + 1, t[1] + 1, t[2] + 1, t[3] + 1);
    }
    out.push_str("$EndElements\n");
    write_bytes(path, out.as_bytes())
}
