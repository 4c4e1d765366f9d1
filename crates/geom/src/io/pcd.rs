//! PCD (Point Cloud Library): `DATA ascii`, `binary` and `binary_compressed`.
//!
//! Fields are mapped by name: `x y z`; `normal_x normal_y normal_z`; `rgb` or
//! `rgba` (a float or uint whose 32 bits pack `0xAARRGGBB`) or separate 8-bit
//! `r g b`; `intensity`. A field with `COUNT` > 1 contributes its first value
//! if it is one of those, and every other field is skipped. Organised clouds
//! (`HEIGHT` > 1) keep their NaN placeholders out: only finite points are
//! returned, `records` counts them all. `VIEWPOINT tx ty tz qw qx qy qz`
//! becomes one sensor origin covering every point.
//!
//! The header lives in `header`, the LZF decompressor in `lzf`, the body
//! reading (in chunks, bounded memory) in `stream`; decoding is the shared
//! column decoder of [`super::ply`].

mod header;
mod lzf;
mod stream;

use std::path::Path;

use self::header::{Field, Header};
use super::chunk::{collect, ChunkedFile, PointChunk};
use super::records::points::{ColorSource, Column, PointLayout};
use super::{CloudFile, Result};

/// Reads a PCD file (a collect over [`read_chunks`]: one decoder for both).
pub fn read(path: &Path) -> Result<CloudFile> {
    collect(|reserve, on_chunk| stream::read(path, 0, reserve, on_chunk))
}

/// Reads a PCD file chunk by chunk (see [`crate::io::chunks`]): `ascii` and
/// `binary` bodies stream in bounded memory; a `binary_compressed` body is one
/// LZF block by the format, so it is decompressed whole and then handed out.
pub fn read_chunks(
    path: &Path,
    chunk_points: usize,
    on_chunk: &mut dyn FnMut(PointChunk) -> Result<()>,
) -> Result<ChunkedFile> {
    stream::read(path, chunk_points, &mut |_| {}, on_chunk)
}

/// The `POINTS` a PCD header claims (for progress), `None` if unreadable.
pub(crate) fn claimed_points(path: &Path) -> Option<u64> {
    let head = super::records::bytes::head(path, header::MAX_HEADER_BYTES + 1).ok()?;
    header::parse(&head).ok().map(|h| h.points)
}

/// How the decoded records are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Layout {
    /// One point after another (ascii, binary).
    Interleaved,
    /// All values of the first field, then the second… (binary_compressed):
    /// `FieldMajor { count, first }` is record `first` onwards of a block of
    /// `count` records per field.
    FieldMajor { count: usize, first: usize },
}

fn format_name(header: &Header) -> String {
    let mut name = format!("PCD {} {}", header.version, header.data.name());
    if header.height > 1 {
        name.push_str(&format!(" organized {}x{}", header.width, header.height));
    }
    name
}

/// Where the first value of each field lives in the decoded records.
fn field_columns(fields: &[Field], layout: Layout) -> Vec<Column> {
    let step: usize = fields.iter().map(Field::bytes).sum();
    let mut before = 0usize;
    fields
        .iter()
        .map(|f| {
            let (base, stride) = match layout {
                Layout::Interleaved => (before, step),
                Layout::FieldMajor { count, first } => {
                    (before * count + first * f.bytes(), f.bytes())
                }
            };
            before += f.bytes();
            Column {
                base,
                stride,
                ty: f.ty,
                big_endian: false,
            }
        })
        .collect()
}

fn point_layout(fields: &[Field], layout: Layout) -> std::result::Result<PointLayout, String> {
    let columns = &field_columns(fields, layout);
    let find = |names: &[&str]| {
        fields
            .iter()
            .zip(columns)
            .find(|(f, _)| names.iter().any(|n| n.eq_ignore_ascii_case(&f.name)))
            .map(|(_, c)| *c)
    };
    let triple = |names: [&[&str]; 3]| Some([find(names[0])?, find(names[1])?, find(names[2])?]);
    let position = triple([&["x"], &["y"], &["z"]]).ok_or("PCD has no x, y and z fields")?;
    let normal = triple([
        &["normal_x", "nx"],
        &["normal_y", "ny"],
        &["normal_z", "nz"],
    ]);
    let packed = find(&["rgb", "rgba"])
        .filter(|c| c.ty.size() == 4)
        .map(ColorSource::Packed);
    let channels =
        triple([&["r", "red"], &["g", "green"], &["b", "blue"]]).map(|rgb| ColorSource::Channels {
            rgb,
            float_is_unit: true,
        });
    let intensity = find(&["intensity"]);
    Ok(PointLayout {
        position,
        normal,
        color: packed.or(channels),
        intensity,
    })
}

/// The rotation of the VIEWPOINT quaternion with its translation, row-major;
/// `None` for a zero quaternion, which names no rotation.
fn world_from_sensor(v: [f64; 7]) -> Option<[[f64; 4]; 4]> {
    let [tx, ty, tz, qw, qx, qy, qz] = v;
    let norm = (qw * qw + qx * qx + qy * qy + qz * qz).sqrt();
    if norm < 1e-12 {
        return None;
    }
    let (w, x, y, z) = (qw / norm, qx / norm, qy / norm, qz / norm);
    Some([
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
            tx,
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
            ty,
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
            tz,
        ],
        [0.0, 0.0, 0.0, 1.0],
    ])
}

/// Reads PCD bytes through a temporary file (the unit tests' files).
#[cfg(test)]
fn from_bytes(bytes: &[u8]) -> std::result::Result<CloudFile, String> {
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    let path = dir.path().join("t.pcd");
    std::fs::write(&path, bytes).map_err(|e| e.to_string())?;
    read(&path).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests;
