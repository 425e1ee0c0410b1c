//! The MSH 4.1 reader (`read_v41`), ASCII or binary through the same `Scanner`: nodes and
//! elements in entity blocks, tets collected by node tag into a `Raw`; other sections skipped.

use nalgebra::Vector3;

use super::scanner::Scanner;
use super::{Raw, element_shape, keep_element};
use crate::error::Result;

/// MSH 4.1, ASCII or binary.
pub(super) fn read_v41(s: &mut Scanner) -> Result<Raw> {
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
