//! `Scanner`: a position in a Gmsh file's bytes, reading ASCII tokens or binary values (of
//! either endianness, with `size_t` of 4 or 8 bytes), section headers and counts checked against
//! the bytes left, each error located at the line (ASCII) or byte offset (binary) of the value.

use std::path::Path;

use super::shorten;
use crate::error::{Error, Result};
use crate::mesh::io::{bad, parse_num};

/// A position in the file, reading ASCII tokens or binary values of MSH 4.1.
pub(super) struct Scanner<'a> {
    pub(super) b: &'a [u8],
    pub(super) pos: usize,
    /// `Some(big_endian)` for a binary file.
    pub(super) binary: Option<bool>,
    pub(super) size_t: usize,
    pub(super) path: &'a Path,
}

impl Scanner<'_> {
    pub(super) fn location(&self, pos: usize) -> String {
        if self.binary.is_some() {
            format!("byte {pos}")
        } else {
            format!("line {}", self.b[..pos.min(self.b.len())].iter().filter(|&&c| c == b'\n').count() + 1)
        }
    }

    pub(super) fn err_at(&self, pos: usize, reason: impl Into<String>) -> Error {
        bad(self.path, self.location(pos), reason)
    }

    pub(super) fn err_here(&self, reason: impl Into<String>) -> Error {
        self.err_at(self.pos.saturating_sub(1), reason)
    }

    /// An error on the line just read by [`Self::line_text`].
    pub(super) fn err_line_before(&self, reason: impl Into<String>) -> Error {
        let line =
            self.b[..self.pos.saturating_sub(1).min(self.b.len())].iter().filter(|&&c| c == b'\n').count()
                + 1;
        bad(self.path, format!("line {line}"), reason)
    }

    /// The position of the next value (past whitespace in ASCII).
    pub(super) fn mark(&mut self) -> usize {
        if self.binary.is_none() {
            self.skip_ws();
        }
        self.pos
    }

    pub(super) fn skip_ws(&mut self) {
        while self.pos < self.b.len() && self.b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
    }

    /// The rest of the current line (lossy text), moving past its newline.
    pub(super) fn line_text(&mut self) -> String {
        let start = self.pos;
        let end = self.b[start..].iter().position(|&c| c == b'\n').map_or(self.b.len(), |k| start + k);
        self.pos = (end + 1).min(self.b.len()).max(end);
        String::from_utf8_lossy(&self.b[start..end]).into_owned()
    }

    pub(super) fn take(&mut self, n: usize) -> Result<&[u8]> {
        if self.b.len() - self.pos < n {
            return Err(self.err_at(self.pos, "file ends inside a binary value"));
        }
        let out = &self.b[self.pos..self.pos + n];
        self.pos += n;
        Ok(out)
    }

    pub(super) fn token(&mut self, what: &str) -> Result<(&str, usize)> {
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

    pub(super) fn ascii<T: std::str::FromStr>(&mut self, what: &str) -> Result<T> {
        let (text, at) = self.token(what)?;
        let text = text.to_string();
        parse_num::<T>(&text, what).map_err(|r| self.err_at(at, r))
    }

    pub(super) fn bin<const N: usize>(&mut self) -> Result<[u8; N]> {
        let big = self.binary == Some(true);
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N)?);
        if big {
            a.reverse();
        }
        Ok(a)
    }

    /// A `size_t` value.
    pub(super) fn size(&mut self, what: &str) -> Result<u64> {
        match self.binary {
            None => self.ascii::<u64>(what),
            Some(_) if self.size_t == 4 => Ok(u32::from_le_bytes(self.bin::<4>()?) as u64),
            Some(_) => Ok(u64::from_le_bytes(self.bin::<8>()?)),
        }
    }

    /// A `size_t` count, checked against the bytes left so that a bogus count cannot allocate.
    pub(super) fn count(&mut self, what: &str, bytes_each: usize) -> Result<usize> {
        let at = self.mark();
        let n = self.size(what)?;
        let left = (self.b.len() - self.pos) as u64;
        if n.saturating_mul(bytes_each as u64) > left {
            return Err(self.err_at(at, format!("{what} {n} is more than the rest of the file can hold")));
        }
        Ok(n as usize)
    }

    pub(super) fn int(&mut self, what: &str) -> Result<i64> {
        match self.binary {
            None => self.ascii::<i64>(what),
            Some(_) => Ok(i32::from_le_bytes(self.bin::<4>()?) as i64),
        }
    }

    pub(super) fn float(&mut self, what: &str) -> Result<f64> {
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
    pub(super) fn section(&mut self) -> Result<Option<(usize, String)>> {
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
    pub(super) fn endianness(&mut self) -> Result<bool> {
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
    pub(super) fn text_count(&mut self, what: &str, bytes_each: usize) -> Result<usize> {
        self.skip_ws();
        let at = self.pos;
        let line = self.line_text();
        let n: u64 = parse_num(line.trim(), what).map_err(|r| self.err_at(at, r))?;
        if n.saturating_mul(bytes_each as u64) > (self.b.len() - self.pos) as u64 {
            return Err(self.err_at(at, format!("{what} {n} is more than the rest of the file can hold")));
        }
        Ok(n as usize)
    }

    pub(super) fn expect_tag(&mut self, tag: &str) -> Result<()> {
        self.skip_ws();
        let at = self.pos;
        let line = self.line_text();
        if line.trim_end() != tag {
            return Err(self.err_at(at, format!("expected {tag}, got {:?} (wrong count?)", shorten(&line))));
        }
        Ok(())
    }
}
