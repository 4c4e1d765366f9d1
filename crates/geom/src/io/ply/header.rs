//! The PLY header: format line, elements and their properties.
//!
//! Parsing is strict about structure (every line is known, every type is a
//! PLY type) and reports the header line of any problem; it knows nothing of
//! what the elements mean.

use crate::io::records::scalar::{shorten, ScalarType};

/// Headers longer than this are not PLY headers (Stanford's, with dozens of
/// `obj_info` lines, take 2 KiB): stop looking for `end_header` there.
pub(crate) const MAX_HEADER_BYTES: usize = 1 << 20;

/// How the body is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Encoding {
    Ascii,
    BinaryLittleEndian,
    BinaryBigEndian,
}

impl Encoding {
    pub(crate) fn name(self) -> &'static str {
        match self {
            Encoding::Ascii => "ascii",
            Encoding::BinaryLittleEndian => "binary_little_endian",
            Encoding::BinaryBigEndian => "binary_big_endian",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Property {
    Scalar {
        name: String,
        ty: ScalarType,
    },
    List {
        name: String,
        count_ty: ScalarType,
        item_ty: ScalarType,
    },
}

impl Property {
    pub(crate) fn name(&self) -> &str {
        match self {
            Property::Scalar { name, .. } | Property::List { name, .. } => name,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Element {
    pub name: String,
    pub count: u64,
    pub properties: Vec<Property>,
}

impl Element {
    /// Bytes per record when no property is a list.
    pub(crate) fn fixed_size(&self) -> Option<usize> {
        self.properties
            .iter()
            .map(|p| match p {
                Property::Scalar { ty, .. } => Some(ty.size()),
                Property::List { .. } => None,
            })
            .sum()
    }

    /// Bytes per record counting scalar properties only (the record once its
    /// lists are cut out), and the offset of each scalar property in it.
    pub(crate) fn scalar_offsets(&self) -> (usize, Vec<Option<usize>>) {
        let mut size = 0;
        let offsets = self
            .properties
            .iter()
            .map(|p| match p {
                Property::Scalar { ty, .. } => {
                    let at = size;
                    size += ty.size();
                    Some(at)
                }
                Property::List { .. } => None,
            })
            .collect();
        (size, offsets)
    }
}

#[derive(Debug, Clone)]
pub(crate) struct Header {
    pub encoding: Encoding,
    pub version: String,
    pub elements: Vec<Element>,
    /// Byte offset of the body (just past the `end_header` line).
    pub body_offset: usize,
    /// Lines the header takes, so ascii body errors can give file line numbers.
    pub lines: usize,
}

/// Parses the header at the start of `bytes`.
pub(crate) fn parse(bytes: &[u8]) -> Result<Header, String> {
    let mut lines = HeaderLines {
        bytes,
        pos: 0,
        line: 0,
    };
    match lines.next_line()? {
        Some("ply") => {}
        _ => return Err("not a PLY file: the first line is not 'ply'".into()),
    }
    let mut encoding = None;
    let mut version = String::new();
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let line_no = lines.line + 1;
        let Some(line) = lines.next_line()? else {
            return Err("PLY header has no end_header line (file ends inside the header)".into());
        };
        let at = |what: String| format!("PLY header line {line_no}: {what}");
        let mut words = line.split_ascii_whitespace();
        match words.next() {
            None | Some("comment") | Some("obj_info") => {}
            Some("format") => {
                let (enc, ver) = parse_format(&mut words).map_err(at)?;
                encoding = Some(enc);
                version = ver;
            }
            Some("element") => elements.push(parse_element(&mut words).map_err(at)?),
            Some("property") => {
                let element = elements
                    .last_mut()
                    .ok_or_else(|| at("property before any element".into()))?;
                element
                    .properties
                    .push(parse_property(&mut words).map_err(at)?);
            }
            Some("end_header") => break,
            Some(other) => return Err(at(format!("unknown header keyword '{}'", shorten(other)))),
        }
    }
    let encoding = encoding.ok_or("PLY header has no format line")?;
    Ok(Header {
        encoding,
        version,
        elements,
        body_offset: lines.pos,
        lines: lines.line,
    })
}

fn parse_format<'a>(
    words: &mut impl Iterator<Item = &'a str>,
) -> Result<(Encoding, String), String> {
    let encoding = match words.next() {
        Some("ascii") => Encoding::Ascii,
        Some("binary_little_endian") => Encoding::BinaryLittleEndian,
        Some("binary_big_endian") => Encoding::BinaryBigEndian,
        other => {
            return Err(format!(
                "unknown format '{}' (expected ascii, binary_little_endian or binary_big_endian)",
                shorten(other.unwrap_or(""))
            ))
        }
    };
    let version = words.next().unwrap_or("1.0").to_string();
    Ok((encoding, version))
}

fn parse_element<'a>(words: &mut impl Iterator<Item = &'a str>) -> Result<Element, String> {
    let name = words.next().ok_or("element without a name")?.to_string();
    let count_text = words
        .next()
        .ok_or_else(|| format!("element '{name}' without a count"))?;
    let count = count_text.parse::<u64>().map_err(|_| {
        format!(
            "element '{name}' count '{}' is not a non-negative integer",
            shorten(count_text)
        )
    })?;
    Ok(Element {
        name,
        count,
        properties: Vec::new(),
    })
}

fn parse_property<'a>(words: &mut impl Iterator<Item = &'a str>) -> Result<Property, String> {
    let ty_name = |w: Option<&str>| -> Result<ScalarType, String> {
        let w = w.ok_or("property line is incomplete")?;
        ScalarType::from_ply_name(w)
            .ok_or_else(|| format!("unknown property type '{}'", shorten(w)))
    };
    let first = words.next();
    if first == Some("list") {
        let count_ty = ty_name(words.next())?;
        let item_ty = ty_name(words.next())?;
        let name = words
            .next()
            .ok_or("list property without a name")?
            .to_string();
        if count_ty.is_float() {
            return Err(format!("list property '{name}' has a float count type"));
        }
        return Ok(Property::List {
            name,
            count_ty,
            item_ty,
        });
    }
    let ty = ty_name(first)?;
    let name = words.next().ok_or("property without a name")?.to_string();
    Ok(Property::Scalar { name, ty })
}

/// Lines of the header, ended by `\n` (an `\r` before it is dropped).
struct HeaderLines<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> HeaderLines<'a> {
    fn next_line(&mut self) -> Result<Option<&'a str>, String> {
        if self.pos >= self.bytes.len() {
            return Ok(None);
        }
        let rest = &self.bytes[self.pos..];
        let (len, ended) = match rest.iter().take(MAX_HEADER_BYTES).position(|&b| b == b'\n') {
            Some(len) => (len, 1),
            // The last line of a file may lack its newline (an empty body).
            None if rest.len() <= MAX_HEADER_BYTES => (rest.len(), 0),
            None => {
                return Err(format!(
                    "PLY header line {} is longer than {MAX_HEADER_BYTES} bytes",
                    self.line + 1
                ))
            }
        };
        self.pos += len + ended;
        self.line += 1;
        if self.pos > MAX_HEADER_BYTES {
            return Err(format!(
                "PLY header is longer than {MAX_HEADER_BYTES} bytes without end_header"
            ));
        }
        let raw = &rest[..len];
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        std::str::from_utf8(raw)
            .map(|s| Some(s.trim()))
            .map_err(|_| format!("PLY header line {} is not text", self.line))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_elements_and_properties() {
        let text = b"ply\r\nformat binary_big_endian 1.0\r\ncomment hi\r\nelement vertex 3\r\nproperty float32 x\r\n\
property list uint8 int vertex_indices\r\nend_header\r\nBODY";
        let h = parse(text).unwrap();
        assert_eq!(h.encoding, Encoding::BinaryBigEndian);
        assert_eq!(h.elements.len(), 1);
        assert_eq!(h.elements[0].count, 3);
        assert_eq!(h.elements[0].fixed_size(), None);
        assert_eq!(h.elements[0].scalar_offsets().0, 4);
        assert_eq!(&text[h.body_offset..], b"BODY");
    }

    #[test]
    fn errors_name_the_line() {
        let err = parse(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty flot x\nend_header\n")
            .unwrap_err();
        assert!(err.contains("line 4") && err.contains("flot"), "{err}");
        let err = parse(b"ply\nformat ascii 1.0\nelement vertex -1\nend_header\n").unwrap_err();
        assert!(err.contains("line 3"), "{err}");
        assert!(parse(b"ply\nformat ascii 1.0\n")
            .unwrap_err()
            .contains("end_header"));
        assert!(parse(b"PK\x03\x04").unwrap_err().contains("not a PLY"));
        assert!(parse(b"").is_err());
        let h = parse(b"ply\nformat ascii 1.0\nelement vertex 0\nend_header").unwrap();
        assert_eq!(h.body_offset, 48);
    }
}
