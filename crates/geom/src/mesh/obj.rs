//! Wavefront OBJ reader: positions and faces of every object and group, merged.
//!
//! A small own parser rather than `tobj`: `tobj`'s errors carry no line number,
//! and scan2twin's contract is that every error names the file and the line.
//! Only geometry is read (`v` and `f`); texture coordinates, normals, groups,
//! materials and free-form surfaces are skipped. Polygons are fanned into
//! triangles (they are convex in practice; exporters write them that way).
//! Negative indices count back from the last vertex defined so far, as the
//! format says. OBJ has no unit and no up axis; [`super::read_model`] applies
//! the user's choice or metres, z up.

use std::path::Path;

use super::{Mesh, RawMesh};
use crate::io::{Error, Result};

/// Reads an OBJ file in its own units and axes.
pub fn read(path: &Path) -> Result<RawMesh> {
    super::read_with(path, parse)
}

/// Parses OBJ text; `path` only names the file in errors.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<RawMesh> {
    super::refuse_empty(path, bytes, "OBJ")?;
    // OBJ files are ASCII in practice, but names and comments can hold any
    // encoding; decode lossily so a Latin-1 comment is no error.
    let text = String::from_utf8_lossy(bytes);
    let mut vertices: Vec<[f32; 3]> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    // Faces may (against the spec, but it happens) name vertices defined
    // later, so positive indices are checked once all vertices are known; the
    // line of the first face of each index range is kept for the message.
    let mut max_index: Option<(u32, usize)> = None;
    let mut corners: Vec<u32> = Vec::new();
    let mut lines = text.lines().enumerate();
    while let Some((line_no, line)) = next_statement(&mut lines) {
        let content = line.split('#').next().unwrap_or("");
        let mut words = content.split_ascii_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        let err = |what: String| Error::format(path, format!("OBJ: line {line_no}: {what}"));
        match keyword {
            // A fourth value is the rational weight w (or, with six, a colour):
            // weights other than 1 only matter for free-form geometry, which is skipped.
            "v" => vertices.push(super::coordinates(&mut words, "`v`", &err)?),
            "f" => {
                corners.clear();
                for word in words {
                    let zero_based = face_corner(word, vertices.len(), &err)?;
                    if max_index.is_none_or(|(m, _)| zero_based > m) {
                        max_index = Some((zero_based, line_no));
                    }
                    corners.push(zero_based);
                }
                if corners.len() < 3 {
                    return Err(err(format!(
                        "face has {} corners, expected at least 3",
                        corners.len()
                    )));
                }
                for k in 1..corners.len() - 1 {
                    triangles.push([corners[0], corners[k], corners[k + 1]]);
                }
            }
            other if SKIPPED.contains(&other) => {}
            other => {
                tracing::debug!(file = %path.display(), line = line_no, keyword = other, "OBJ: unknown statement skipped");
            }
        }
    }
    if let Some((m, line_no)) = max_index {
        if m as usize >= vertices.len() {
            return Err(Error::format(
                path,
                format!(
                    "OBJ: line {line_no}: face names vertex {} but the file defines {} vertices",
                    m + 1,
                    vertices.len()
                ),
            ));
        }
    }
    let mut mesh = Mesh {
        vertices,
        triangles,
    };
    mesh.remove_unused_vertices();
    Ok(RawMesh {
        mesh,
        format: "OBJ".into(),
        declared_unit_m: None,
        declared_up: None,
    })
}

/// Geometry scan2twin does not use, and grouping/material statements.
const SKIPPED: [&str; 35] = [
    "vt",
    "vn",
    "vp",
    "o",
    "g",
    "s",
    "usemtl",
    "mtllib",
    "l",
    "p",
    "mg",
    "usemap",
    "maplib",
    "cstype",
    "deg",
    "curv",
    "curv2",
    "surf",
    "parm",
    "trim",
    "hole",
    "scrv",
    "sp",
    "end",
    "bmat",
    "step",
    "con",
    "lod",
    "bevel",
    "c_interp",
    "d_interp",
    "shadow_obj",
    "trace_obj",
    "ctech",
    "stech",
];

/// The next statement and its (1-based) first line: a trailing backslash
/// continues a statement on the next line.
fn next_statement<'t>(
    lines: &mut impl Iterator<Item = (usize, &'t str)>,
) -> Option<(usize, String)> {
    let (i, first) = lines.next()?;
    let mut line = first.to_string();
    while line.ends_with('\\') {
        line.pop();
        match lines.next() {
            Some((_, next)) => {
                line.push(' ');
                line.push_str(next);
            }
            None => break,
        }
    }
    Some((i + 1, line))
}

/// The 0-based vertex index of a face corner `v`, `v/vt`, `v//vn` or
/// `v/vt/vn`; negative indices count back from the `defined` vertices.
fn face_corner(word: &str, defined: usize, err: &dyn Fn(String) -> Error) -> Result<u32> {
    let v = word.split('/').next().unwrap_or("");
    let idx: i64 = v.parse().map_err(|_| {
        err(format!(
            "face corner {word:?}: vertex index {v:?} is not an integer"
        ))
    })?;
    let zero_based = match idx {
        0 => {
            return Err(err(format!(
                "face corner {word:?}: index 0 (OBJ indices start at 1)"
            )))
        }
        i if i > 0 => i - 1,
        i => {
            let back = defined as i64 + i;
            if back < 0 {
                return Err(err(format!(
                    "face corner {word:?}: relative index {i} reaches before the first vertex ({defined} defined so far)"
                )));
            }
            back
        }
    };
    u32::try_from(zero_based).map_err(|_| err(format!("face corner {word:?}: index too large")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quads_objects_and_negative_indices() {
        let text = "# two objects\no a\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n\
                    f 1/1/1 2/1/1 3/1/1 4/1/1\n\
                    o b\nv 0 0 1\nv 1 0 1\nv 1 1 1\nf -3//1 -2//1 -1//1\n";
        let raw = parse(Path::new("q.obj"), text.as_bytes()).unwrap();
        assert_eq!(raw.mesh.triangles, vec![[0, 1, 2], [0, 2, 3], [4, 5, 6]]);
        assert_eq!(raw.mesh.vertices.len(), 7);
    }

    #[test]
    fn unused_vertices_are_dropped() {
        let text = "v 9 9 9\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 2 3 4\n";
        let raw = parse(Path::new("u.obj"), text.as_bytes()).unwrap();
        assert_eq!(
            raw.mesh.vertices,
            vec![[0., 0., 0.], [1., 0., 0.], [0., 1., 0.]]
        );
        assert_eq!(raw.mesh.triangles, vec![[0, 1, 2]]);
    }

    #[test]
    fn errors_name_file_and_line() {
        let e = parse(Path::new("bad.obj"), b"v 0 0 0\nv 1 0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("bad.obj") && e.contains("line 2"), "{e}");
        let e = parse(
            Path::new("bad.obj"),
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("line 4") && e.contains("vertex 7"), "{e}");
        let e = parse(Path::new("bad.obj"), b"v 0 0 0\nf 1 -5 1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("-5"), "{e}");
        let e = parse(Path::new("bad.obj"), b"v 0 0 0\nf 0 1 1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("index 0"), "{e}");
    }
}
