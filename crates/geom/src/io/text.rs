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
//!
//! The file is read line by line (`rows`), never whole: [`read_chunks`] hands
//! out the points a block at a time and [`read`] collects those chunks. Where
//! the rules above look at every value of a column (unnamed groups of three,
//! colour scales), a first pass over the file gathers those column facts and a
//! second one decodes: twice the parsing, but memory stays one block.

mod rows;

use std::io::BufReader;
use std::path::Path;

use self::rows::{ColumnStats, RowReader};
use super::chunk::{collect, ChunkedFile, PointChunk, DEFAULT_CHUNK_POINTS};
use super::records::points::{ColorSource, Column, PointLayout};
use super::records::scalar::ScalarType;
use super::records::RecordChunker;
use super::{CloudFile, Error, Result};

/// Reads a text point cloud (a collect over [`read_chunks`]).
pub fn read(path: &Path) -> Result<CloudFile> {
    collect(|_, on_chunk| read_chunks(path, 0, on_chunk))
}

/// Reads a text point cloud in chunks of at most `chunk_points` (0: the
/// default), line by line in bounded memory (see [`crate::io::chunks`]).
pub fn read_chunks(
    path: &Path,
    chunk_points: usize,
    on_chunk: &mut dyn FnMut(PointChunk) -> Result<()>,
) -> Result<ChunkedFile> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let pts = ext == "pts";
    let mut rows = open_rows(path, pts)?;
    let mut block = Vec::new();
    // The first data row settles the header and the number of columns.
    if !rows.next_row(&mut block)? {
        return Err(Error::format(path, "text point cloud has no data rows"));
    }
    let (columns, header) = (rows.columns, rows.header.clone());
    let stats = if needs_stats(header.as_deref(), columns, pts) {
        let stats = column_stats(&mut rows, &block, columns)?;
        // Second pass: from the start again, now that the columns are known.
        rows = open_rows(path, pts)?;
        block.clear();
        rows.next_row(&mut block)?;
        Some(stats)
    } else {
        None
    };
    let roles = match &header {
        Some(names) => roles_from_names(names),
        None if pts && matches!(columns, 4 | 7) => pts_roles(columns),
        None => roles_from_values(columns, stats.as_ref().unwrap_or(&ColumnStats::new(0))),
    };
    let layout = layout(columns, &roles, stats.as_ref()).map_err(|d| Error::format(path, d))?;
    let chunk_points = match chunk_points {
        0 => DEFAULT_CHUNK_POINTS,
        n => n,
    };
    let mut chunker = RecordChunker::new(path, chunk_points, Vec::new(), on_chunk);
    push_rows(&mut rows, block, &mut chunker, &layout)?;
    let format = format!(
        "{} text, {columns} columns{}",
        ext.to_ascii_uppercase(),
        if header.is_some() { ", header row" } else { "" }
    );
    let fields = match header {
        Some(names) => names,
        None => roles.iter().map(|r| role_name(*r).to_string()).collect(),
    };
    Ok(ChunkedFile {
        format,
        fields,
        records: rows.rows,
        stations: Vec::new(),
    })
}

/// The rows of a text file, from its start.
type FileRows<'a> = RowReader<'a, BufReader<std::fs::File>>;

fn open_rows(path: &Path, pts: bool) -> Result<FileRows<'_>> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    Ok(RowReader::new(
        path,
        BufReader::with_capacity(1 << 16, file),
        pts,
    ))
}

/// The statistics of every column: of the `first` row, then of every row
/// left in `rows` (a whole pass over the file).
fn column_stats(rows: &mut FileRows<'_>, first: &[u8], columns: usize) -> Result<ColumnStats> {
    let mut stats = ColumnStats::new(columns);
    stats.add(first);
    let mut row = Vec::with_capacity(columns * 8);
    while rows.next_row(&mut row)? {
        stats.add(&row);
        row.clear();
    }
    Ok(stats)
}

/// Hands the rows to `chunker` a block at a time: `block` already holds the
/// first row (transcoded), the rest come from `rows`.
fn push_rows(
    rows: &mut FileRows<'_>,
    mut block: Vec<u8>,
    chunker: &mut RecordChunker<'_>,
    layout: &PointLayout,
) -> Result<()> {
    let block_rows = chunker.block_records();
    let mut n = 1;
    loop {
        while n < block_rows && rows.next_row(&mut block)? {
            n += 1;
        }
        chunker.push_block(&block, n, layout)?;
        if n < block_rows {
            return Ok(());
        }
        block.clear();
        n = 0;
    }
}

/// About how many points a text file holds, for progress: the file size over
/// the mean length of the lines in its first 64 KiB (cheap: one small read).
/// Comments and a header row count as lines, so it is an estimate, not a count.
pub(crate) fn estimated_points(path: &Path) -> Option<u64> {
    let len = std::fs::metadata(path).ok()?.len();
    let head = super::records::bytes::head(path, 1 << 16).ok()?;
    let lines = head.iter().filter(|&&b| b == b'\n').count() as u64;
    if head.len() as u64 == len {
        // The whole file: its lines, plus a last one without a line end.
        return Some(lines + u64::from(head.last() != Some(&b'\n')));
    }
    (lines > 0).then(|| len * lines / head.len() as u64)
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

/// Whether the roles or the colour scale depend on the values of whole
/// columns (see the module doc), so a first pass must gather [`ColumnStats`].
fn needs_stats(header: Option<&[String]>, columns: usize, pts: bool) -> bool {
    match header {
        Some(names) => roles_from_names(names)
            .iter()
            .any(|r| matches!(r, Role::Color(_))),
        None if pts && matches!(columns, 4 | 7) => columns == 7,
        None => columns >= 6,
    }
}

/// Row `col` of rows of `columns` little-endian `f64`.
fn column(columns: usize, col: usize) -> Column {
    Column {
        base: col * 8,
        stride: columns * 8,
        ty: ScalarType::F64,
        big_endian: false,
    }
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
fn roles_from_values(columns: usize, stats: &ColumnStats) -> Vec<Role> {
    let mut roles = vec![Role::X, Role::Y, Role::Z];
    let (mut have_color, mut have_normal, mut have_intensity) = (false, false, false);
    let mut col = 3;
    while col < columns {
        let group = col + 3 <= columns;
        let bytes = group && (col..col + 3).all(|c| stats.all_bytes(c));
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

fn layout(
    columns: usize,
    roles: &[Role],
    stats: Option<&ColumnStats>,
) -> std::result::Result<PointLayout, String> {
    let find = |role: Role| {
        roles
            .iter()
            .position(|r| *r == role)
            .map(|c| column(columns, c))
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
        // Colour columns always come with stats (see `needs_stats`).
        let unit = stats.is_some_and(|s| s.unit_floats(&cols));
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
mod tests;
