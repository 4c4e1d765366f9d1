//! The PCD header: `VERSION FIELDS SIZE TYPE COUNT WIDTH HEIGHT VIEWPOINT POINTS DATA`.
//!
//! Checks that the per-field lists agree and reports the header line of any
//! problem; what the fields mean is left to the reader.

use crate::io::records::scalar::{shorten, ScalarType};

/// A PCD header longer than this is not one (real ones are a few hundred bytes).
pub(crate) const MAX_HEADER_BYTES: usize = 1 << 16;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Data {
    Ascii,
    Binary,
    BinaryCompressed,
}

impl Data {
    pub(crate) fn name(self) -> &'static str {
        match self {
            Data::Ascii => "ascii",
            Data::Binary => "binary",
            Data::BinaryCompressed => "binary_compressed",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Field {
    pub name: String,
    pub ty: ScalarType,
    /// Values per point (e.g. 33 for an FPFH histogram).
    pub count: usize,
}

impl Field {
    pub(crate) fn bytes(&self) -> usize {
        self.ty.size() * self.count
    }
}

#[derive(Debug, Clone)]
pub(crate) struct Header {
    pub version: String,
    pub fields: Vec<Field>,
    pub width: u64,
    pub height: u64,
    /// `tx ty tz qw qx qy qz`, when the file has the line.
    pub viewpoint: Option<[f64; 7]>,
    pub points: u64,
    pub data: Data,
    /// Byte offset just past the `DATA` line.
    pub data_offset: usize,
    /// Lines the header takes (for ascii line numbers).
    pub lines: usize,
}

impl Header {
    /// Bytes per point in the interleaved layout.
    pub(crate) fn point_step(&self) -> usize {
        self.fields.iter().map(Field::bytes).sum()
    }
}

/// The values of the per-field header lines, before they are checked against each other.
#[derive(Default)]
struct Lists {
    names: Vec<String>,
    sizes: Vec<usize>,
    types: Vec<String>,
    counts: Option<Vec<usize>>,
}

pub(crate) fn parse(bytes: &[u8]) -> Result<Header, String> {
    let mut lists = Lists::default();
    let (mut version, mut width, mut height, mut points, mut viewpoint) =
        (String::new(), None, 1u64, None, None);
    let mut pos = 0usize;
    let mut line_no = 0usize;
    let data = loop {
        let Some(len) = bytes[pos..]
            .iter()
            .take(MAX_HEADER_BYTES)
            .position(|&b| b == b'\n')
        else {
            return Err("PCD header has no DATA line".into());
        };
        let raw = &bytes[pos..pos + len];
        pos += len + 1;
        line_no += 1;
        if pos > MAX_HEADER_BYTES {
            return Err(format!(
                "PCD header is longer than {MAX_HEADER_BYTES} bytes without a DATA line"
            ));
        }
        let at = |what: String| format!("PCD header line {line_no}: {what}");
        let line = std::str::from_utf8(raw)
            .map_err(|_| at("is not text".into()))?
            .trim();
        let mut words = line.split_ascii_whitespace();
        let Some(key) = words.next() else { continue };
        if key.starts_with('#') {
            continue;
        }
        let rest: Vec<&str> = words.collect();
        match key.to_ascii_uppercase().as_str() {
            "VERSION" => version = rest.first().unwrap_or(&"").to_string(),
            "FIELDS" | "COLUMNS" => lists.names = rest.iter().map(|s| s.to_string()).collect(),
            "SIZE" => lists.sizes = numbers(&rest, "SIZE").map_err(at)?,
            "TYPE" => lists.types = rest.iter().map(|s| s.to_ascii_uppercase()).collect(),
            "COUNT" => lists.counts = Some(numbers(&rest, "COUNT").map_err(at)?),
            "WIDTH" => width = Some(single(&rest, "WIDTH").map_err(at)?),
            "HEIGHT" => height = single(&rest, "HEIGHT").map_err(at)?,
            "POINTS" => points = Some(single(&rest, "POINTS").map_err(at)?),
            "VIEWPOINT" => viewpoint = Some(parse_viewpoint(&rest).map_err(at)?),
            "DATA" => break parse_data(&rest).map_err(at)?,
            other => return Err(at(format!("unknown header keyword '{}'", shorten(other)))),
        }
    };
    let fields = check_fields(lists)?;
    let width = width
        .or(points)
        .ok_or("PCD header has neither WIDTH nor POINTS")?;
    let points = match points {
        Some(p) => p,
        None => width
            .checked_mul(height)
            .ok_or("PCD header: WIDTH × HEIGHT overflows")?,
    };
    Ok(Header {
        version,
        fields,
        width,
        height,
        viewpoint,
        points,
        data,
        data_offset: pos,
        lines: line_no,
    })
}

fn numbers<T: std::str::FromStr>(words: &[&str], key: &str) -> Result<Vec<T>, String> {
    words
        .iter()
        .map(|w| {
            w.parse::<T>()
                .map_err(|_| format!("{key} value '{}' is not a non-negative integer", shorten(w)))
        })
        .collect()
}

fn single(words: &[&str], key: &str) -> Result<u64, String> {
    match numbers::<u64>(words, key)?.as_slice() {
        [v] => Ok(*v),
        _ => Err(format!("{key} needs exactly one value")),
    }
}

fn parse_viewpoint(words: &[&str]) -> Result<[f64; 7], String> {
    let values: Vec<f64> = words
        .iter()
        .map(|w| {
            w.parse::<f64>()
                .map_err(|_| format!("VIEWPOINT value '{}' is not a number", shorten(w)))
        })
        .collect::<Result<_, _>>()?;
    <[f64; 7]>::try_from(values.as_slice())
        .ok()
        .filter(|v| v.iter().all(|x| x.is_finite()))
        .ok_or_else(|| "VIEWPOINT needs 7 finite numbers: tx ty tz qw qx qy qz".to_string())
}

fn parse_data(words: &[&str]) -> Result<Data, String> {
    match words.first().map(|w| w.to_ascii_lowercase()).as_deref() {
        Some("ascii") => Ok(Data::Ascii),
        Some("binary") => Ok(Data::Binary),
        Some("binary_compressed") => Ok(Data::BinaryCompressed),
        other => Err(format!(
            "unknown DATA '{}' (expected ascii, binary or binary_compressed)",
            shorten(other.unwrap_or(""))
        )),
    }
}

fn check_fields(lists: Lists) -> Result<Vec<Field>, String> {
    let n = lists.names.len();
    if n == 0 {
        return Err("PCD header has no FIELDS".into());
    }
    let counts = lists.counts.unwrap_or_else(|| vec![1; n]);
    if lists.sizes.len() != n || lists.types.len() != n || counts.len() != n {
        return Err(format!(
            "PCD header: {n} FIELDS but {} SIZE, {} TYPE and {} COUNT values",
            lists.sizes.len(),
            lists.types.len(),
            counts.len()
        ));
    }
    (0..n)
        .map(|k| {
            let (name, size, ty) = (&lists.names[k], lists.sizes[k], &lists.types[k]);
            let ty = ScalarType::from_pcd(ty, size).ok_or_else(|| {
                format!(
                    "PCD header: field '{}' has TYPE {ty} with SIZE {size}",
                    shorten(name)
                )
            })?;
            if counts[k] == 0 || counts[k] > 1 << 20 {
                return Err(format!(
                    "PCD header: field '{}' has COUNT {}",
                    shorten(name),
                    counts[k]
                ));
            }
            Ok(Field {
                name: name.clone(),
                ty,
                count: counts[k],
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_pcl_header() {
        let text =
            b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb fpfh\nSIZE 4 4 4 4 4\nTYPE F F F F F\n\
COUNT 1 1 1 1 33\nWIDTH 640\nHEIGHT 480\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 307200\nDATA binary\nrest";
        let h = parse(text).unwrap();
        assert_eq!(h.fields.len(), 5);
        assert_eq!(h.point_step(), 16 + 132);
        assert_eq!((h.width, h.height, h.points), (640, 480, 307200));
        assert_eq!(h.data, Data::Binary);
        assert_eq!(&text[h.data_offset..], b"rest");
    }

    #[test]
    fn mismatched_lists_and_bad_lines_are_errors() {
        let err = parse(b"FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n").unwrap_err();
        assert!(err.contains("3 FIELDS but 2 SIZE"), "{err}");
        let err = parse(b"FIELDS x\nSIZE 4\nTYPE F\nWIDTH one\nDATA ascii\n").unwrap_err();
        assert!(err.contains("line 4"), "{err}");
        let err = parse(b"FIELDS x\nSIZE 3\nTYPE F\nWIDTH 1\nDATA ascii\n").unwrap_err();
        assert!(err.contains("SIZE 3"), "{err}");
        assert!(parse(b"FIELDS x\n").unwrap_err().contains("no DATA"));
    }
}
