//! ASCII bodies: a whitespace tokenizer, and the transcoding of an ascii PLY
//! body into the equivalent binary little-endian body.
//!
//! Transcoding keeps one decoder for all three PLY encodings: the binary path
//! (bounds checks, faces, stations, parallel decode) then reads the result.
//! The tokenizer is shared with the PCD reader.

use super::header::{Element, Header, Property};
use super::scalar::{push_token, read_int, shorten, ScalarType};

/// Whitespace-separated tokens with the line each is on.
pub(crate) struct Tokens<'a> {
    bytes: &'a [u8],
    pos: usize,
    /// Line the scan position is on.
    scan_line: usize,
    /// Line of the last token returned: where an error is.
    line: usize,
}

impl<'a> Tokens<'a> {
    /// Tokens of `bytes`, whose first line is file line `first_line`.
    pub(crate) fn new(bytes: &'a [u8], first_line: usize) -> Self {
        Tokens {
            bytes,
            pos: 0,
            scan_line: first_line,
            line: first_line,
        }
    }

    /// The file line of the last token returned.
    pub(crate) fn line(&self) -> usize {
        self.line
    }

    pub(crate) fn next_token(&mut self) -> Option<&'a [u8]> {
        while let Some(&b) = self.bytes.get(self.pos) {
            if !b.is_ascii_whitespace() {
                break;
            }
            if b == b'\n' {
                self.scan_line += 1;
            }
            self.pos += 1;
        }
        let start = self.pos;
        while let Some(&b) = self.bytes.get(self.pos) {
            if b.is_ascii_whitespace() {
                break;
            }
            self.pos += 1;
        }
        if self.pos == start {
            return None;
        }
        self.line = self.scan_line;
        Some(&self.bytes[start..self.pos])
    }
}

/// The binary little-endian body equivalent to the ascii `body`.
pub(crate) fn transcode(body: &[u8], header: &Header) -> Result<Vec<u8>, String> {
    // Binary is at most a few times the text (a one-character "0" can become
    // an 8-byte double); start at the text size and let it grow.
    let mut out = Vec::with_capacity(body.len());
    let mut tokens = Tokens::new(body, header.lines + 1);
    for element in &header.elements {
        transcode_element(element, &mut tokens, &mut out)?;
    }
    Ok(out)
}

fn transcode_element(
    element: &Element,
    tokens: &mut Tokens<'_>,
    out: &mut Vec<u8>,
) -> Result<(), String> {
    if element.properties.is_empty() {
        // Records without properties hold no tokens; looping over a lying
        // count of them would only burn time.
        return Ok(());
    }
    for record in 0..element.count {
        for property in &element.properties {
            let mut value = |ty: ScalarType, out: &mut Vec<u8>| -> Result<(), String> {
                let token = tokens.next_token().ok_or_else(|| {
                    format!(
                        "PLY ascii body line {}: file ends in element '{}' record {record} of {}",
                        tokens.line(),
                        element.name,
                        element.count
                    )
                })?;
                push_token(out, token, ty).map_err(|e| {
                    format!(
                        "PLY ascii body line {}: element '{}' record {record} property '{}': {e}",
                        tokens.line(),
                        element.name,
                        shorten(property.name())
                    )
                })
            };
            match property {
                Property::Scalar { ty, .. } => value(*ty, out)?,
                Property::List {
                    count_ty, item_ty, ..
                } => {
                    let start = out.len();
                    value(*count_ty, out)?;
                    let len = read_int(out, start, *count_ty, false).unwrap_or(0);
                    if len < 0 {
                        return Err(format!(
                            "PLY ascii body line {}: element '{}' record {record}: negative list length {len}",
                            tokens.line(),
                            element.name
                        ));
                    }
                    for _ in 0..len {
                        value(*item_ty, out)?;
                    }
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_track_lines() {
        let mut t = Tokens::new(b"  a b\n\n c\r\n", 10);
        assert_eq!(t.next_token(), Some(&b"a"[..]));
        assert_eq!(t.next_token(), Some(&b"b"[..]));
        assert_eq!(t.line(), 10);
        assert_eq!(t.next_token(), Some(&b"c"[..]));
        assert_eq!(t.line(), 12);
        assert_eq!(t.next_token(), None);
    }
}
