//! The data rows of a text point cloud, read line by line from a buffered
//! reader: comments, empty lines, a header row and a `.pts` count line are
//! recognised as the module doc of [`super`] describes, every data row is
//! parsed to `f64`. Memory is one line, whatever the file's size.

use std::io::{BufRead, Read};
use std::path::Path;

use super::{roles_from_names, Role};
use crate::io::records::scalar::shorten;
use crate::io::{Error, Result};

/// A line longer than this is no row of numbers (a binary file, or one
/// without line ends): an error instead of an ever-growing buffer.
pub(super) const MAX_LINE_BYTES: usize = 1 << 20;

/// Rows of one pass over a text file.
pub(super) struct RowReader<'a, R> {
    path: &'a Path,
    reader: R,
    pts: bool,
    line: Vec<u8>,
    line_no: usize,
    /// The header row's names, once seen.
    pub header: Option<Vec<String>>,
    /// Values per row; 0 until the first data row.
    pub columns: usize,
    /// Data rows read so far.
    pub rows: u64,
}

impl<'a, R: BufRead> RowReader<'a, R> {
    pub(super) fn new(path: &'a Path, reader: R, pts: bool) -> Self {
        RowReader {
            path,
            reader,
            pts,
            line: Vec::new(),
            line_no: 0,
            header: None,
            columns: 0,
            rows: 0,
        }
    }

    fn bad(&self, detail: String) -> Error {
        Error::format(self.path, detail)
    }

    /// Appends the next data row's values (little-endian `f64`) to `out`;
    /// false at the end of the file.
    pub(super) fn next_row(&mut self, out: &mut Vec<u8>) -> Result<bool> {
        loop {
            self.line.clear();
            let read = Read::take(&mut self.reader, MAX_LINE_BYTES as u64 + 1)
                .read_until(b'\n', &mut self.line)
                .map_err(|e| Error::io(self.path, e))?;
            if read == 0 {
                return Ok(false);
            }
            self.line_no += 1;
            if self.line.last() == Some(&b'\n') {
                self.line.pop();
            } else if read > MAX_LINE_BYTES {
                return Err(self.bad(format!(
                    "line {} is longer than {MAX_LINE_BYTES} bytes: not a text point cloud",
                    self.line_no
                )));
            }
            let line = std::mem::take(&mut self.line);
            let row = self.row(&line, out);
            self.line = line;
            if row? {
                return Ok(true);
            }
        }
    }

    /// Reads one line: true when it was a data row (appended to `out`).
    fn row(&mut self, raw: &[u8], out: &mut Vec<u8>) -> Result<bool> {
        let (comment, content) = strip_comment(raw);
        let mut tokens = split_fields(content);
        let Some(first) = tokens.next() else {
            return Ok(false);
        };
        let count = 1 + tokens.count();
        // A header may follow leading comments, but never a data row.
        if self.rows == 0 && self.header.is_none() {
            if let Some(names) = header_names(split_fields(content)) {
                self.header = Some(names);
                return Ok(false);
            }
        }
        if comment {
            return Ok(false);
        }
        if self.columns == 0
            && count == 1
            && is_integer(first)
            && (self.pts || self.header.is_none())
        {
            // A point count (PTS); the next rows say how many columns there are.
            return Ok(false);
        }
        let line_no = self.line_no;
        if self.columns == 0 {
            if count < 3 {
                return Err(self.bad(format!(
                    "line {line_no}: {count} values, a point needs at least x y z"
                )));
            }
            self.columns = self.header.as_ref().map_or(count, Vec::len);
        }
        if count != self.columns {
            return Err(self.bad(format!(
                "line {line_no}: expected {} values, found {count}",
                self.columns
            )));
        }
        for (k, token) in split_fields(content).enumerate() {
            let value = parse_number(token).ok_or_else(|| {
                self.bad(format!(
                    "line {line_no} column {}: '{}' is not a number",
                    k + 1,
                    shorten(&String::from_utf8_lossy(token))
                ))
            })?;
            out.extend_from_slice(&value.to_le_bytes());
        }
        self.rows += 1;
        Ok(true)
    }
}

/// Whether the line is a comment, and the part of it that may hold names.
fn strip_comment(raw: &[u8]) -> (bool, &[u8]) {
    let line = raw.trim_ascii();
    if let Some(rest) = line.strip_prefix(b"//") {
        return (true, rest);
    }
    if let Some(rest) = line.strip_prefix(b"#") {
        return (true, rest);
    }
    // A trailing "# …" annotates a data row.
    let end = line.iter().position(|&b| b == b'#').unwrap_or(line.len());
    (false, &line[..end])
}

fn split_fields(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|&b| matches!(b, b' ' | b'\t' | b',' | b';' | b'\r'))
        .filter(|t| !t.is_empty())
}

fn is_integer(token: &[u8]) -> bool {
    !token.is_empty() && token.iter().all(u8::is_ascii_digit)
}

fn parse_number(token: &[u8]) -> Option<f64> {
    std::str::from_utf8(token).ok()?.parse::<f64>().ok()
}

/// The names of a header row: every token a non-number, x, y and z among them.
fn header_names<'t>(tokens: impl Iterator<Item = &'t [u8]>) -> Option<Vec<String>> {
    let tokens: Vec<&[u8]> = tokens.collect();
    if tokens.iter().any(|t| parse_number(t).is_some()) {
        return None;
    }
    let names: Vec<String> = tokens
        .iter()
        .map(|t| String::from_utf8_lossy(t).trim_matches('"').to_string())
        .collect();
    let roles = roles_from_names(&names);
    [Role::X, Role::Y, Role::Z]
        .iter()
        .all(|r| roles.contains(r))
        .then_some(names)
}

/// What the values of each column are like, over every row of the file: what
/// the rules for unnamed columns and colour scales decide on.
#[derive(Debug, Clone)]
pub(super) struct ColumnStats {
    /// Every value an integer 0–255.
    all_bytes: Vec<bool>,
    /// Every value in 0–1.
    all_unit: Vec<bool>,
    /// Some value not a whole number.
    any_fraction: Vec<bool>,
}

impl ColumnStats {
    pub(super) fn new(columns: usize) -> Self {
        ColumnStats {
            all_bytes: vec![true; columns],
            all_unit: vec![true; columns],
            any_fraction: vec![false; columns],
        }
    }

    /// Takes in rows of `f64` values as [`RowReader::next_row`] appends them.
    pub(super) fn add(&mut self, values: &[u8]) {
        let columns = self.all_bytes.len();
        for (k, b) in values.chunks_exact(8).enumerate() {
            let v = f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]);
            let c = k % columns;
            self.all_bytes[c] &= v.fract() == 0.0 && (0.0..=255.0).contains(&v);
            self.all_unit[c] &= (0.0..=1.0).contains(&v);
            self.any_fraction[c] |= v.fract() != 0.0;
        }
    }

    pub(super) fn all_bytes(&self, col: usize) -> bool {
        self.all_bytes.get(col).copied().unwrap_or(false)
    }

    /// True when every value of `cols` lies in 0–1 and at least one is fractional.
    pub(super) fn unit_floats(&self, cols: &[usize]) -> bool {
        cols.iter().all(|&c| self.all_unit.get(c) == Some(&true))
            && cols
                .iter()
                .any(|&c| self.any_fraction.get(c) == Some(&true))
    }
}
