//! MSH 2.2 readers: ASCII (`read_v2`, one record a line) and binary (`read_v2_binary`: counts as
//! text lines, records as 4-byte integers and 8-byte doubles), both collecting nodes and tets by
//! tag into a `Raw` for [`super::read`] to build.

use std::path::Path;

use nalgebra::Vector3;

use super::scanner::Scanner;
use super::{Raw, element_shape, keep_element};
use crate::error::Result;
use crate::mesh::io::{Tokens, bad, parse_coord, parse_num};

/// ASCII 2.2: one record a line.
pub(super) fn read_v2(path: &Path, text: &str) -> Result<Raw> {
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

/// Binary MSH 2.2: the counts as text lines, the records as 4-byte integers and 8-byte
/// doubles (nodes: tag, x, y, z; elements in blocks of one type: type, count, number of tags,
/// then per element its tag, its tags and its nodes).
pub(super) fn read_v2_binary(s: &mut Scanner) -> Result<Raw> {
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
