//! Text point clouds: `.xyz`, `.pts`, `.txt`, `.csv`, `.asc`.
//!
//! One point per line, values separated by whitespace, commas or semicolons
//! (a decimal comma is not supported). Empty lines and comments (`#`, `//`)
//! are skipped; so is a `.pts` point-count line (a lone integer).
//!
//! Which column is what:
//! * A **header row** of names, optionally behind `//` as CloudCompare writes
//!   it, is used when every token of the first line is a name and `x`, `y`, `z`
//!   are among them. Known names (any case): `x y z`; `nx ny nz` or
//!   `normal_x …`; `r g b` or `red green blue`; `intensity`, `i`,
//!   `scalar_intensity`, `reflectance`. Other columns are ignored. Named
//!   colours are 0–255, unless every value lies in 0–1 and one is fractional.
//! * **PTS** without a header: `x y z [intensity [r g b]]`.
//! * Otherwise: `x y z`, then groups of three columns, each **colour** if all
//!   its values are integers 0–255 and **normals** otherwise (at most one of
//!   each), then one leftover column is **intensity**; anything after is
//!   ignored. So 4 columns are `x y z i`, 6 `x y z r g b` (or normals), 7
//!   `x y z r g b i`, 9 `x y z r g b nx ny nz`.
//!
//! Every row must have as many values as the first; errors give the line.

use std::path::Path;

use super::ply::bytes;
use super::ply::points::{self, ColorSource, Column, PointLayout};
use super::ply::scalar::{shorten, ScalarType};
use super::{CloudFile, Error, Result};

/// Reads a text point cloud.
pub fn read(path: &Path) -> Result<CloudFile> {
    let bytes = bytes::load(path)?;
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    from_bytes(&bytes, &ext).map_err(|detail| Error::format(path, detail))
}

/// What a column holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    X,
    Y,
    Z,
    Normal(usize),
    Color(usize),
    Intensity,
    Ignored,
}

/// Rows parsed to little-endian `f64`, row-major.
struct Rows {
    values: Vec<u8>,
    columns: usize,
    count: usize,
}

impl Rows {
    fn get(&self, row: usize, col: usize) -> f64 {
        let at = (row * self.columns + col) * 8;
        self.values.get(at..at + 8).map_or(f64::NAN, |b| {
            f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]])
        })
    }

    fn column(&self, col: usize) -> Column {
        Column {
            base: col * 8,
            stride: self.columns * 8,
            ty: ScalarType::F64,
            big_endian: false,
        }
    }

    fn all_bytes(&self, col: usize) -> bool {
        (0..self.count).all(|r| {
            let v = self.get(r, col);
            v.fract() == 0.0 && (0.0..=255.0).contains(&v)
        })
    }

    /// True when every value of `cols` lies in 0–1 and at least one is fractional.
    fn unit_floats(&self, cols: &[usize]) -> bool {
        let values =
            || (0..self.count).flat_map(move |r| cols.iter().map(move |&c| self.get(r, c)));
        values().all(|v| (0.0..=1.0).contains(&v)) && values().any(|v| v.fract() != 0.0)
    }
}

fn from_bytes(bytes: &[u8], ext: &str) -> std::result::Result<CloudFile, String> {
    let pts = ext == "pts";
    let mut lines = bytes
        .split(|&b| b == b'\n')
        .enumerate()
        .map(|(k, l)| (k + 1, l));
    let mut header: Option<Vec<String>> = None;
    let mut rows = Rows {
        values: Vec::with_capacity(bytes.len().min(1 << 26)),
        columns: 0,
        count: 0,
    };
    for (line_no, raw) in &mut lines {
        let (comment, content) = strip_comment(raw);
        let tokens: Vec<&[u8]> = split_fields(content).collect();
        if tokens.is_empty() {
            continue;
        }
        // A header may follow leading comments, but never a data row.
        if rows.count == 0 && header.is_none() {
            if let Some(names) = header_names(&tokens) {
                header = Some(names);
                continue;
            }
        }
        if comment {
            continue;
        }
        if rows.columns == 0
            && tokens.len() == 1
            && is_integer(tokens[0])
            && (pts || header.is_none())
        {
            // A point count (PTS); the next rows say how many columns there are.
            continue;
        }
        push_row(&mut rows, &tokens, line_no, header.as_ref().map(Vec::len))?;
    }
    if rows.count == 0 {
        return Err("text point cloud has no data rows".into());
    }
    let roles = match &header {
        Some(names) => roles_from_names(names),
        None if pts && matches!(rows.columns, 4 | 7) => pts_roles(rows.columns),
        None => roles_from_values(&rows),
    };
    let layout = layout(&rows, &roles)?;
    let decoded = points::decode(&rows.values, rows.count, &layout);
    let format = format!(
        "{} text, {} columns{}",
        ext.to_ascii_uppercase(),
        rows.columns,
        if header.is_some() { ", header row" } else { "" }
    );
    let fields = match header {
        Some(names) => names,
        None => roles.iter().map(|r| role_name(*r).to_string()).collect(),
    };
    Ok(CloudFile {
        cloud: decoded.cloud,
        format,
        fields,
        records: rows.count as u64,
    })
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
fn header_names(tokens: &[&[u8]]) -> Option<Vec<String>> {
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

fn push_row(
    rows: &mut Rows,
    tokens: &[&[u8]],
    line_no: usize,
    header_len: Option<usize>,
) -> std::result::Result<(), String> {
    if rows.columns == 0 {
        if tokens.len() < 3 {
            return Err(format!(
                "line {line_no}: {} values, a point needs at least x y z",
                tokens.len()
            ));
        }
        rows.columns = header_len.unwrap_or(tokens.len());
    }
    if tokens.len() != rows.columns {
        return Err(format!(
            "line {line_no}: expected {} values, found {}",
            rows.columns,
            tokens.len()
        ));
    }
    for (k, token) in tokens.iter().enumerate() {
        let value = parse_number(token).ok_or_else(|| {
            format!(
                "line {line_no} column {}: '{}' is not a number",
                k + 1,
                shorten(&String::from_utf8_lossy(token))
            )
        })?;
        rows.values.extend_from_slice(&value.to_le_bytes());
    }
    rows.count += 1;
    Ok(())
}

fn roles_from_names(names: &[String]) -> Vec<Role> {
    let mut taken = Vec::new();
    names
        .iter()
        .map(|name| {
            let role = match name.to_ascii_lowercase().as_str() {
                "x" => Role::X,
                "y" => Role::Y,
                "z" => Role::Z,
                "nx" | "normal_x" => Role::Normal(0),
                "ny" | "normal_y" => Role::Normal(1),
                "nz" | "normal_z" => Role::Normal(2),
                "r" | "red" => Role::Color(0),
                "g" | "green" => Role::Color(1),
                "b" | "blue" => Role::Color(2),
                "intensity" | "i" | "scalar_intensity" | "reflectance" => Role::Intensity,
                _ => Role::Ignored,
            };
            // A repeated name keeps its first column.
            if role != Role::Ignored && taken.contains(&role) {
                return Role::Ignored;
            }
            taken.push(role);
            role
        })
        .collect()
}

fn pts_roles(columns: usize) -> Vec<Role> {
    let mut roles = vec![Role::X, Role::Y, Role::Z, Role::Intensity];
    if columns == 7 {
        roles.extend([Role::Color(0), Role::Color(1), Role::Color(2)]);
    }
    roles
}

/// The positional rule of the module doc.
fn roles_from_values(rows: &Rows) -> Vec<Role> {
    let mut roles = vec![Role::X, Role::Y, Role::Z];
    let (mut have_color, mut have_normal, mut have_intensity) = (false, false, false);
    let mut col = 3;
    while col < rows.columns {
        let group = col + 3 <= rows.columns;
        let bytes = group && (col..col + 3).all(|c| rows.all_bytes(c));
        if group && bytes && !have_color {
            roles.extend([Role::Color(0), Role::Color(1), Role::Color(2)]);
            have_color = true;
            col += 3;
        } else if group && !bytes && !have_normal {
            roles.extend([Role::Normal(0), Role::Normal(1), Role::Normal(2)]);
            have_normal = true;
            col += 3;
        } else if !have_intensity {
            roles.push(Role::Intensity);
            have_intensity = true;
            col += 1;
        } else {
            roles.push(Role::Ignored);
            col += 1;
        }
    }
    roles
}

fn layout(rows: &Rows, roles: &[Role]) -> std::result::Result<PointLayout, String> {
    let find = |role: Role| {
        roles
            .iter()
            .position(|r| *r == role)
            .map(|c| rows.column(c))
    };
    let position = [find(Role::X), find(Role::Y), find(Role::Z)];
    let [Some(x), Some(y), Some(z)] = position else {
        return Err("text point cloud: no x, y and z columns".into());
    };
    let triple = |f: fn(usize) -> Role| Some([find(f(0))?, find(f(1))?, find(f(2))?]);
    let color = triple(Role::Color).map(|rgb| {
        let cols: Vec<usize> = roles
            .iter()
            .enumerate()
            .filter(|(_, r)| matches!(r, Role::Color(_)))
            .map(|(c, _)| c)
            .collect();
        let unit = rows.unit_floats(&cols);
        ColorSource::Channels {
            rgb,
            float_is_unit: unit,
        }
    });
    Ok(PointLayout {
        position: [x, y, z],
        normal: triple(Role::Normal),
        color,
        intensity: find(Role::Intensity),
    })
}

fn role_name(role: Role) -> &'static str {
    match role {
        Role::X => "x",
        Role::Y => "y",
        Role::Z => "z",
        Role::Normal(k) => ["nx", "ny", "nz"][k.min(2)],
        Role::Color(k) => ["red", "green", "blue"][k.min(2)],
        Role::Intensity => "intensity",
        Role::Ignored => "ignored",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_str(text: &str, ext: &str) -> std::result::Result<CloudFile, String> {
        from_bytes(text.as_bytes(), ext)
    }

    #[test]
    fn plain_xyz_with_comments_and_separators() {
        let f = read_str(
            "# a comment\n// another\n1 2 3\n4,5,6\n\n7;8;9 # trailing note\r\n",
            "xyz",
        )
        .unwrap();
        assert_eq!(
            f.cloud.points,
            vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]
        );
        assert_eq!(f.records, 3);
        assert_eq!(f.fields, ["x", "y", "z"]);
    }

    #[test]
    fn six_columns_are_colour_or_normals_by_their_values() {
        let colour = read_str("0 0 0 255 0 10\n1 1 1 0 128 7\n", "txt")
            .unwrap()
            .cloud;
        assert_eq!(colour.colors, Some(vec![[255, 0, 10], [0, 128, 7]]));
        assert!(colour.normals.is_none());
        let normal = read_str("0 0 0 0 0 1\n1 1 1 0.6 0.8 0\n", "txt")
            .unwrap()
            .cloud;
        assert_eq!(normal.normals, Some(vec![[0.0, 0.0, 1.0], [0.6, 0.8, 0.0]]));
        let seven = read_str("0 0 0 1 2 3 0.5\n", "asc").unwrap();
        assert_eq!(
            seven.fields,
            ["x", "y", "z", "red", "green", "blue", "intensity"]
        );
        assert_eq!(seven.cloud.intensity, Some(vec![0.5]));
        let four = read_str("0 0 0 -12\n", "xyz").unwrap().cloud;
        assert_eq!(four.intensity, Some(vec![-12.0]));
    }

    #[test]
    fn pts_has_a_count_line_and_intensity_before_colour() {
        let f = read_str("2\n1 2 3 -100 10 20 30\n4 5 6 200 40 50 60\n", "pts").unwrap();
        assert_eq!(f.cloud.intensity, Some(vec![-100.0, 200.0]));
        assert_eq!(f.cloud.colors, Some(vec![[10, 20, 30], [40, 50, 60]]));
    }

    #[test]
    fn csv_header_names_the_columns() {
        let f = read_str(
            "Intensity,X,Y,Z,Red,Green,Blue,label\n5,1,2,3,0.5,1,0,9\n",
            "csv",
        )
        .unwrap();
        assert_eq!(f.cloud.points, vec![[1.0, 2.0, 3.0]]);
        assert_eq!(f.cloud.intensity, Some(vec![5.0]));
        assert_eq!(
            f.cloud.colors,
            Some(vec![[128, 255, 0]]),
            "unit floats are scaled"
        );
        assert_eq!(f.fields[7], "label");
        let cc = read_str("//X,Y,Z,Nx,Ny,Nz\n1,2,3,0,0,1\n", "txt")
            .unwrap()
            .cloud;
        assert_eq!(cc.normals, Some(vec![[0.0, 0.0, 1.0]]));
    }

    #[test]
    fn far_coordinates_keep_millimetres() {
        let f = read_str(
            "512345.1234 5401234.5678 250.001\n512355.0 5401244.0 251.0\n",
            "xyz",
        )
        .unwrap();
        let w = f.cloud.world(0);
        assert!(f.cloud.origin != [0.0; 3]);
        assert!((w[0] - 512345.1234).abs() < 1e-4 && (w[1] - 5401234.5678).abs() < 1e-4);
    }

    #[test]
    fn errors_give_the_line() {
        let err = read_str("1 2 3\n4 5\n", "xyz").unwrap_err();
        assert!(
            err.contains("line 2") && err.contains("expected 3"),
            "{err}"
        );
        let err = read_str("1 2 3\n4 5 abc\n", "xyz").unwrap_err();
        assert!(
            err.contains("line 2 column 3") && err.contains("abc"),
            "{err}"
        );
        assert!(read_str("# nothing\n", "xyz")
            .unwrap_err()
            .contains("no data rows"));
        assert!(read_str("1 2\n", "xyz").unwrap_err().contains("line 1"));
        let nan = read_str("1 2 3\nnan 0 0\n", "xyz").unwrap();
        assert_eq!((nan.records, nan.cloud.len()), (2, 1));
    }
}
