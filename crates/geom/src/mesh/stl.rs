//! STL reader (binary and ASCII), with exact vertex welding.
//!
//! STL stores every triangle with its own three corners, so a shared corner is
//! written once per triangle. Volume, closedness and surface sampling need
//! shared vertices, so corners that are bitwise identical are welded into one
//! vertex (after folding `-0.0` into `0.0`). Nothing is welded by distance: that
//! would change the model.
//!
//! The format is decided by content, not by the first word: many binary files
//! start their 80-byte header with `solid` (SolidWorks, some converters), so a
//! file is binary when `84 + 50·n` equals its length, and ASCII only when it
//! starts with `solid` and looks like text. STL has no unit and no up axis;
//! [`super::read_model`] applies the user's choice or metres, z up.

use std::collections::HashMap;
use std::path::Path;

use super::{Mesh, RawMesh};
use crate::io::{Error, Result};

/// Size of the binary header (80 bytes of free text + a little-endian `u32` count).
const HEADER_LEN: usize = 84;
/// Size of one binary triangle record: normal, three corners, attribute word.
const RECORD_LEN: usize = 50;

/// Reads an STL file (binary or ASCII) in its own units and axes.
pub fn read(path: &Path) -> Result<RawMesh> {
    super::read_with(path, parse)
}

/// Parses STL bytes; `path` only names the file in errors.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<RawMesh> {
    super::refuse_empty(path, bytes, "STL")?;
    if bytes.len() >= HEADER_LEN {
        let n = binary_count(bytes);
        if (HEADER_LEN as u64) + (RECORD_LEN as u64) * u64::from(n) == bytes.len() as u64 {
            return parse_binary(path, bytes);
        }
    }
    if looks_ascii(bytes) {
        return parse_ascii(path, bytes);
    }
    parse_binary(path, bytes)
}

fn binary_count(bytes: &[u8]) -> u32 {
    u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]])
}

/// ASCII STL starts with `solid` and holds only text. Binary headers that start
/// with `solid` are caught because their records hold NUL and high bytes.
fn looks_ascii(bytes: &[u8]) -> bool {
    let start = bytes
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .unwrap_or(bytes.len());
    let rest = &bytes[start..];
    if rest.len() < 5 || !rest[..5].eq_ignore_ascii_case(b"solid") {
        return false;
    }
    let probe = &bytes[..bytes.len().min(1024)];
    probe
        .iter()
        .all(|&b| b == b'\t' || b == b'\n' || b == b'\r' || (0x20..0x7f).contains(&b))
}

fn parse_binary(path: &Path, bytes: &[u8]) -> Result<RawMesh> {
    if bytes.len() < HEADER_LEN {
        return Err(Error::format(
            path,
            format!(
                "STL binary: truncated header: file has {} bytes, a binary STL needs at least {HEADER_LEN} (80-byte header + triangle count)",
                bytes.len()
            ),
        ));
    }
    let n = binary_count(bytes) as usize;
    let needed = HEADER_LEN as u64 + RECORD_LEN as u64 * n as u64;
    if needed > bytes.len() as u64 {
        let whole = (bytes.len() - HEADER_LEN) / RECORD_LEN;
        return Err(Error::format(
            path,
            format!(
                "STL binary: header (byte 80) claims {n} triangles, which need {needed} bytes, but the file has {} bytes \
                 ({whole} whole triangle records): truncated file or a lying triangle count",
                bytes.len()
            ),
        ));
    }
    if needed < bytes.len() as u64 {
        // Trailing bytes after the last record are harmless (some exporters pad);
        // the count is what the writer meant.
        tracing::warn!(
            file = %path.display(),
            extra_bytes = bytes.len() as u64 - needed,
            "STL binary: bytes after the last of {n} triangle records ignored"
        );
    }
    let mut weld = Welder::with_capacity(n);
    let mut triangles = Vec::with_capacity(n);
    for (i, rec) in bytes[HEADER_LEN..HEADER_LEN + n * RECORD_LEN]
        .chunks_exact(RECORD_LEN)
        .enumerate()
    {
        let mut tri = [0u32; 3];
        for (c, slot) in tri.iter_mut().enumerate() {
            // Skip the 12-byte facet normal: it is often wrong and is recomputed from the corners.
            let o = 12 + 12 * c;
            let p = [
                f32_le(&rec[o..]),
                f32_le(&rec[o + 4..]),
                f32_le(&rec[o + 8..]),
            ];
            if !p.iter().all(|v| v.is_finite()) {
                let offset = HEADER_LEN + i * RECORD_LEN + o;
                return Err(Error::format(
                    path,
                    format!("STL binary: triangle {i} corner {c} at byte offset {offset} is not finite: {p:?}"),
                ));
            }
            *slot = weld.index(p);
        }
        triangles.push(tri);
    }
    Ok(RawMesh {
        mesh: Mesh {
            vertices: weld.vertices,
            triangles,
        },
        format: "STL binary".into(),
        declared_unit_m: None,
        declared_up: None,
    })
}

fn f32_le(b: &[u8]) -> f32 {
    f32::from_le_bytes([b[0], b[1], b[2], b[3]])
}

fn parse_ascii(path: &Path, bytes: &[u8]) -> Result<RawMesh> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        Error::format(
            path,
            format!(
                "STL ASCII: invalid UTF-8 at byte offset {}",
                e.valid_up_to()
            ),
        )
    })?;
    let mut weld = Welder::with_capacity(bytes.len() / 256);
    let mut triangles = Vec::with_capacity(bytes.len() / 256);
    // Corners of the facet being read and the line its `facet` keyword was on.
    let mut facet: Option<(usize, Vec<u32>)> = None;
    let mut solids = 0usize;
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let mut words = line.split_ascii_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        let err = |what: String| Error::format(path, format!("STL ASCII: line {line_no}: {what}"));
        match keyword.to_ascii_lowercase().as_str() {
            "solid" => solids += 1,
            "facet" => {
                if facet.is_some() {
                    return Err(err("`facet` before the previous facet's `endfacet`".into()));
                }
                facet = Some((line_no, Vec::with_capacity(3)));
            }
            "vertex" => {
                let Some((_, corners)) = facet.as_mut() else {
                    return Err(err("`vertex` outside a facet".into()));
                };
                corners.push(weld.index(super::coordinates(&mut words, "vertex", &err)?));
            }
            "endfacet" => {
                let Some((start, corners)) = facet.take() else {
                    return Err(err("`endfacet` without `facet`".into()));
                };
                end_facet(start, &corners, &mut triangles, &err)?;
            }
            "outer" | "endloop" | "endsolid" => {}
            other => return Err(err(format!("unexpected keyword {other:?}"))),
        }
    }
    if let Some((start, _)) = facet {
        return Err(Error::format(
            path,
            format!("STL ASCII: facet from line {start} has no `endfacet` (truncated file?)"),
        ));
    }
    let format = if solids > 1 {
        format!("STL ASCII ({solids} solids)")
    } else {
        "STL ASCII".to_string()
    };
    Ok(RawMesh {
        mesh: Mesh {
            vertices: weld.vertices,
            triangles,
        },
        format,
        declared_unit_m: None,
        declared_up: None,
    })
}

/// The triangles of a facet that began on line `start`: at least three
/// corners; a few exporters write planar polygons as one facet, so more are
/// fanned into triangles.
fn end_facet(
    start: usize,
    corners: &[u32],
    triangles: &mut Vec<[u32; 3]>,
    err: &dyn Fn(String) -> Error,
) -> Result<()> {
    if corners.len() < 3 {
        return Err(err(format!(
            "facet from line {start} has {} vertices, expected 3",
            corners.len()
        )));
    }
    for k in 1..corners.len() - 1 {
        triangles.push([corners[0], corners[k], corners[k + 1]]);
    }
    Ok(())
}

/// Welds corners that are bitwise identical into one vertex.
struct Welder {
    vertices: Vec<[f32; 3]>,
    index_of: HashMap<[u32; 3], u32>,
}

impl Welder {
    fn with_capacity(n_triangles: usize) -> Self {
        // A closed mesh has about half as many vertices as triangles.
        let cap = (n_triangles / 2 + 16).min(1 << 24);
        Welder {
            vertices: Vec::with_capacity(cap),
            index_of: HashMap::with_capacity(cap),
        }
    }

    fn index(&mut self, p: [f32; 3]) -> u32 {
        // `+ 0.0` turns -0.0 into 0.0 so the two spellings of zero weld together.
        let p = p.map(|c| c + 0.0);
        let key = p.map(f32::to_bits);
        let next = self.vertices.len() as u32;
        let vertices = &mut self.vertices;
        *self.index_of.entry(key).or_insert_with(|| {
            vertices.push(p);
            next
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn binary(header: &[u8], tris: &[[[f32; 3]; 3]], claimed: u32) -> Vec<u8> {
        let mut b = vec![b' '; 80];
        b[..header.len()].copy_from_slice(header);
        b.extend_from_slice(&claimed.to_le_bytes());
        for t in tris {
            b.extend_from_slice(&[0u8; 12]);
            for c in t {
                for v in c {
                    b.extend_from_slice(&v.to_le_bytes());
                }
            }
            b.extend_from_slice(&[0u8; 2]);
        }
        b
    }

    const TET: [[[f32; 3]; 3]; 4] = [
        [[0., 0., 0.], [0., 1., 0.], [1., 0., 0.]],
        [[0., 0., 0.], [1., 0., 0.], [0., 0., 1.]],
        [[0., 0., 0.], [0., 0., 1.], [0., 1., 0.]],
        [[1., 0., 0.], [0., 1., 0.], [0., 0., 1.]],
    ];

    #[test]
    fn binary_welds_shared_corners() {
        let b = binary(b"tet", &TET, 4);
        let raw = parse(Path::new("tet.stl"), &b).unwrap();
        assert_eq!(raw.format, "STL binary");
        assert_eq!(raw.mesh.triangles.len(), 4);
        assert_eq!(raw.mesh.vertices.len(), 4);
    }

    #[test]
    fn binary_header_starting_with_solid_is_binary() {
        let b = binary(b"solid exported by a CAD tool", &TET, 4);
        let raw = parse(Path::new("tet.stl"), &b).unwrap();
        assert_eq!(raw.format, "STL binary");
        assert_eq!(raw.mesh.triangles.len(), 4);
    }

    #[test]
    fn negative_zero_welds_with_zero() {
        let mut tris = TET;
        tris[3][0] = [1., -0., -0.];
        let raw = parse(Path::new("t.stl"), &binary(b"", &tris, 4)).unwrap();
        assert_eq!(raw.mesh.vertices.len(), 4);
    }

    #[test]
    fn lying_count_is_an_error_naming_file_and_count() {
        let b = binary(b"", &TET, 1000);
        let e = parse(Path::new("liar.stl"), &b).unwrap_err().to_string();
        assert!(
            e.contains("liar.stl") && e.contains("1000 triangles"),
            "{e}"
        );
    }

    #[test]
    fn truncated_binary_is_an_error() {
        let b = binary(b"", &TET, 4);
        let e = parse(Path::new("cut.stl"), &b[..b.len() - 7])
            .unwrap_err()
            .to_string();
        assert!(e.contains("cut.stl") && e.contains("truncated"), "{e}");
        let e = parse(Path::new("tiny.stl"), &b[..40])
            .unwrap_err()
            .to_string();
        assert!(e.contains("tiny.stl") && e.contains("header"), "{e}");
    }

    #[test]
    fn empty_is_an_error() {
        let e = parse(Path::new("empty.stl"), b"").unwrap_err().to_string();
        assert!(e.contains("empty.stl") && e.contains("empty"), "{e}");
    }

    #[test]
    fn non_finite_corner_names_byte_offset() {
        let mut tris = TET;
        tris[1][2] = [f32::NAN, 0., 0.];
        let e = parse(Path::new("nan.stl"), &binary(b"", &tris, 4))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("triangle 1 corner 2") && e.contains("byte offset 170"),
            "{e}"
        );
    }

    #[test]
    fn ascii_reads_and_welds() {
        let text = "solid tet\n\
            facet normal 0 0 -1\n outer loop\n  vertex 0 0 0\n  vertex 0 1 0\n  vertex 1 0 0\n endloop\nendfacet\n\
            facet normal 0 -1 0\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 0 0 1\n endloop\nendfacet\n\
            endsolid tet\n";
        let raw = parse(Path::new("a.stl"), text.as_bytes()).unwrap();
        assert_eq!(raw.format, "STL ASCII");
        assert_eq!(raw.mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(raw.mesh.vertices.len(), 4);
    }

    #[test]
    fn ascii_error_names_the_line() {
        let text = "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 zero\n";
        let e = parse(Path::new("bad.stl"), text.as_bytes())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("bad.stl") && e.contains("line 4") && e.contains("\"zero\""),
            "{e}"
        );
        let text = "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n";
        let e = parse(Path::new("cut.stl"), text.as_bytes())
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("endfacet"), "{e}");
    }
}
