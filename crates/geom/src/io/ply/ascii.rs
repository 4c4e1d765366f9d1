//! ASCII bodies: the transcoding of an ascii PLY body into the equivalent
//! binary little-endian body (tokens come from [`crate::io::records::Tokens`]).
//!
//! Transcoding keeps one decoder for all three PLY encodings: the binary path
//! (bounds checks, faces, stations, parallel decode) then reads the result.

use super::header::{Element, Header, Property};
use crate::io::records::scalar::{push_token, read_int, shorten, ScalarType};
use crate::io::records::Tokens;

/// The binary little-endian body equivalent to the ascii `body`.
pub(crate) fn transcode(body: &[u8], header: &Header) -> Result<Vec<u8>, String> {
    // Binary is at most a few times the text (a one-character "0" can become
    // an 8-byte double); start at the text size and let it grow.
    let mut out = Vec::with_capacity(body.len());
    let mut tokens = Tokens::new(body, header.lines + 1);
    for element in &header.elements {
        transcode_records(element, 0..element.count, &mut tokens, &mut out)?;
    }
    Ok(out)
}

/// Appends the binary form of `records` of `element` (the next ones in `tokens`).
pub(crate) fn transcode_records<R: std::io::Read>(
    element: &Element,
    records: std::ops::Range<u64>,
    tokens: &mut Tokens<R>,
    out: &mut Vec<u8>,
) -> Result<(), String> {
    if element.properties.is_empty() {
        // Records without properties hold no tokens; looping over a lying
        // count of them would only burn time.
        return Ok(());
    }
    for record in records {
        for property in &element.properties {
            let mut value = |ty: ScalarType, out: &mut Vec<u8>| -> Result<(), String> {
                let Some(token) = tokens.next_token() else {
                    return Err(format!(
                        "PLY ascii body line {}: file ends in element '{}' record {record} of {}",
                        tokens.line(),
                        element.name,
                        element.count
                    ));
                };
                let pushed = push_token(out, token, ty);
                pushed.map_err(|e| {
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
