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
//! The header lives in `header`, the LZF decompressor in `lzf`; decoding is the
//! shared column decoder of [`super::ply`].

mod header;
mod lzf;

use std::borrow::Cow;
use std::path::Path;

use self::header::{Data, Field, Header};
use super::ply::points::{self, ColorSource, Column, PointLayout};
use super::ply::scalar::push_token;
use super::ply::{bytes, Tokens};
use super::{CloudFile, Error, Result};
use crate::cloud::SensorOrigin;

/// Reads a PCD file.
pub fn read(path: &Path) -> Result<CloudFile> {
    let bytes = bytes::load(path)?;
    from_bytes(&bytes).map_err(|detail| Error::format(path, detail))
}

/// How the decoded records are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Layout {
    /// One point after another (ascii, binary).
    Interleaved,
    /// All values of the first field, then the second… (binary_compressed).
    FieldMajor,
}

fn from_bytes(bytes: &[u8]) -> std::result::Result<CloudFile, String> {
    if bytes.is_empty() {
        return Err("file is empty".into());
    }
    let header = header::parse(bytes)?;
    let body = &bytes[header.data_offset..];
    let (records, layout): (Cow<'_, [u8]>, Layout) = match header.data {
        Data::Ascii => (
            Cow::Owned(transcode_ascii(body, &header)?),
            Layout::Interleaved,
        ),
        Data::Binary => (
            Cow::Borrowed(binary_block(body, &header)?),
            Layout::Interleaved,
        ),
        Data::BinaryCompressed => (
            Cow::Owned(decompress_block(body, &header)?),
            Layout::FieldMajor,
        ),
    };
    // Every branch above returned exactly POINTS × point_step bytes, and a
    // point takes at least one byte, so the count fits in memory and usize.
    let count = header.points as usize;
    let point_layout = point_layout(
        &header.fields,
        &field_columns(&header.fields, count, layout),
    )?;
    if !point_layout.fits(count, records.len()) {
        return Err("PCD records are shorter than their fields (internal check)".into());
    }
    let mut cloud = points::decode(&records, count, &point_layout).cloud;
    if let Some(v) = header.viewpoint {
        cloud.sensor_origins.push(SensorOrigin {
            position: [v[0], v[1], v[2]],
            world_from_sensor: world_from_sensor(v),
            points: 0..cloud.len(),
        });
    }
    Ok(CloudFile {
        cloud,
        format: format_name(&header),
        fields: header.fields.iter().map(|f| f.name.clone()).collect(),
        records: header.points,
    })
}

fn format_name(header: &Header) -> String {
    let mut name = format!("PCD {} {}", header.version, header.data.name());
    if header.height > 1 {
        name.push_str(&format!(" organized {}x{}", header.width, header.height));
    }
    name
}

/// The binary body, after checking it holds the points the header claims.
fn binary_block<'a>(body: &'a [u8], header: &Header) -> std::result::Result<&'a [u8], String> {
    let need = u128::from(header.points) * header.point_step() as u128;
    if need > body.len() as u128 {
        return Err(format!(
            "PCD binary body: POINTS {} × {} bytes = {need} bytes, but only {} bytes follow the header \
             (byte offset {})",
            header.points,
            header.point_step(),
            body.len(),
            header.data_offset
        ));
    }
    Ok(&body[..need as usize])
}

/// The field-major records of a `binary_compressed` body.
fn decompress_block(body: &[u8], header: &Header) -> std::result::Result<Vec<u8>, String> {
    let at = header.data_offset;
    let word = |k: usize| {
        body.get(4 * k..4 * k + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let (Some(compressed), Some(uncompressed)) = (word(0), word(1)) else {
        return Err(format!(
            "PCD binary_compressed body at byte offset {at}: file ends inside the size words"
        ));
    };
    let (compressed, uncompressed) = (compressed as usize, uncompressed as usize);
    let expected = u128::from(header.points) * header.point_step() as u128;
    if uncompressed as u128 != expected {
        return Err(format!(
            "PCD binary_compressed body at byte offset {at}: declares {uncompressed} uncompressed bytes, but \
             POINTS {} × {} bytes = {expected}",
            header.points,
            header.point_step()
        ));
    }
    let payload = body.get(8..8 + compressed).ok_or_else(|| {
        format!(
            "PCD binary_compressed body at byte offset {at}: declares {compressed} compressed bytes, only {} follow",
            body.len().saturating_sub(8)
        )
    })?;
    lzf::decompress(payload, uncompressed).map_err(|e| {
        format!(
            "PCD binary_compressed body (payload from byte offset {}): {e}",
            at + 8
        )
    })
}

/// The ascii body re-encoded as interleaved little-endian records.
fn transcode_ascii(body: &[u8], header: &Header) -> std::result::Result<Vec<u8>, String> {
    let step = header.point_step();
    // A value takes at least two characters and at most 8 bytes: the binary
    // form is never more than 4× the text, whatever POINTS claims.
    let cap = (header.points as usize)
        .saturating_mul(step)
        .min(body.len().saturating_mul(4));
    let mut out = Vec::with_capacity(cap);
    let mut tokens = Tokens::new(body, header.lines + 1);
    for point in 0..header.points {
        for field in &header.fields {
            for _ in 0..field.count {
                let token = tokens.next_token().ok_or_else(|| {
                    format!(
                        "PCD ascii body line {}: file ends at point {point} of {} (POINTS)",
                        tokens.line(),
                        header.points
                    )
                })?;
                push_token(&mut out, token, field.ty).map_err(|e| {
                    format!(
                        "PCD ascii body line {}: point {point} field '{}': {e}",
                        tokens.line(),
                        field.name
                    )
                })?;
            }
        }
    }
    Ok(out)
}

/// Where the first value of each field lives in the decoded records.
fn field_columns(fields: &[Field], count: usize, layout: Layout) -> Vec<Column> {
    let step: usize = fields.iter().map(Field::bytes).sum();
    let mut before = 0usize;
    fields
        .iter()
        .map(|f| {
            let (base, stride) = match layout {
                Layout::Interleaved => (before, step),
                Layout::FieldMajor => (before * count, f.bytes()),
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

fn point_layout(fields: &[Field], columns: &[Column]) -> std::result::Result<PointLayout, String> {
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

#[cfg(test)]
mod tests;
