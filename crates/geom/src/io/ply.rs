//! PLY: ascii, binary little and big endian, as points (and faces for meshes).
//!
//! The reader maps vertex properties to the cloud's attributes by name:
//! `x y z`; normals `nx ny nz` or `normal_x …`; colour `red green blue` or
//! `r g b` (`uchar` as is, `ushort` scaled, floats taken as 0–1); intensity
//! `intensity`, `scalar_intensity`, `reflectance` (any case, with or without
//! CloudCompare's `scalar_` prefix). A `face` element's `vertex_indices` (or
//! `vertex_index`) become triangles, polygons fan-triangulated. scan2twin's own
//! `station` element (`double x y z, uint first count`) gives sensor origins.
//! Every other property and element is skipped, including Stanford range grids.
//!
//! Vertices that are not finite are dropped (`records` still counts them), and
//! faces and stations are renumbered to match. Submodules: [`header`] parsing,
//! `ascii` transcoding, `body` walking, `chunked` and `ascii_stream` reading in
//! bounded memory (binary and ascii bodies), `write`. Point decoding, scalar
//! types, tokens and file bytes are [`super::records`]' (shared with PCD and text).

mod ascii;
mod ascii_stream;
mod body;
mod chunked;
mod header;
mod write;

use std::path::Path;

use self::body::{Body, StationRecord};
use self::header::{Element, Encoding, Property};
use super::records::bytes;
use super::records::points::{self, ColorSource, Column, PointLayout};
use super::{CloudFile, Error, Result};
use crate::cloud::{PointCloud, SensorOrigin};

/// A PLY file as read: the vertices as a cloud, and faces when it has them.
#[derive(Debug, Clone)]
pub struct PlyFile {
    pub file: CloudFile,
    /// Triangles (polygons fan-triangulated) indexing `file.cloud.points`.
    pub faces: Option<Vec<[u32; 3]>>,
}

/// Reads a PLY file.
pub fn read(path: &Path) -> Result<PlyFile> {
    let bytes = bytes::load(path)?;
    from_bytes(&bytes).map_err(|detail| Error::format(path, detail))
}

pub(crate) use chunked::claimed_vertices;

/// Reads a PLY file chunk by chunk in bounded memory (see [`crate::io::chunks`]).
pub fn read_chunks(
    path: &Path,
    chunk_points: usize,
    on_chunk: &mut dyn FnMut(crate::io::PointChunk) -> Result<()>,
) -> Result<crate::io::ChunkedFile> {
    chunked::read_chunks(path, chunk_points, on_chunk)
}

/// Writes a binary little-endian PLY with the cloud's attributes and sensor origins.
pub fn write(path: &Path, cloud: &PointCloud) -> Result<()> {
    write::write(path, cloud)
}

/// Parses a whole PLY file held in memory.
fn from_bytes(bytes: &[u8]) -> std::result::Result<PlyFile, String> {
    if bytes.is_empty() {
        return Err("file is empty".into());
    }
    let header = header::parse(bytes)?;
    let vertex = header
        .elements
        .iter()
        .find(|e| e.name == "vertex")
        .ok_or("PLY header has no vertex element")?;
    let big_endian = header.encoding == Encoding::BinaryBigEndian;
    let layout = vertex_layout(vertex, big_endian)?;

    let body = &bytes[header.body_offset..];
    let transcoded;
    let body = if header.encoding == Encoding::Ascii {
        transcoded = ascii::transcode(body, &header)?;
        Body {
            bytes: &transcoded,
            big_endian: false,
            file_offset: 0,
        }
    } else {
        Body {
            bytes: body,
            big_endian,
            file_offset: header.body_offset,
        }
    };
    let parts = body.split(&header.elements, vertex.count)?;
    let records = parts
        .vertex_records
        .ok_or("PLY header has no vertex element")?;
    // The block holds exactly `count` records of at least one byte each, so the count fits.
    let count = vertex.count as usize;
    if !layout.fits(count, records.len()) {
        return Err("PLY vertex records are shorter than their properties (internal check)".into());
    }
    let decoded = points::decode(&records, count, &layout);
    let mut cloud = decoded.cloud;
    let kept = decoded.kept.as_deref();
    let faces = parts.faces.map(|faces| renumber_faces(faces, kept));
    let ranges = crate::io::records::station_ranges(
        parts.stations.iter().map(|s| (s.first, s.count)),
        vertex.count,
        "PLY station",
    )?;
    cloud.sensor_origins = sensor_origins(&parts.stations, &ranges, kept);

    let version = &header.version;
    Ok(PlyFile {
        file: CloudFile {
            cloud,
            format: format!("PLY {} {version}", header.encoding.name()),
            fields: field_names(vertex),
            records: vertex.count,
        },
        faces,
    })
}

/// The vertex properties' names, as `info` lists the fields.
fn field_names(vertex: &Element) -> Vec<String> {
    vertex
        .properties
        .iter()
        .map(|p| p.name().to_string())
        .collect()
}

/// Which vertex property feeds which attribute (see the module doc for names).
fn vertex_layout(vertex: &Element, big_endian: bool) -> std::result::Result<PointLayout, String> {
    let (stride, offsets) = vertex.scalar_offsets();
    let find = |names: &[&str]| -> Option<Column> {
        vertex
            .properties
            .iter()
            .zip(&offsets)
            .find_map(|(p, offset)| match (p, offset) {
                (Property::Scalar { name, ty }, Some(base))
                    if names.iter().any(|n| n.eq_ignore_ascii_case(name)) =>
                {
                    Some(Column {
                        base: *base,
                        stride,
                        ty: *ty,
                        big_endian,
                    })
                }
                _ => None,
            })
    };
    let triple = |names: [&[&str]; 3]| Some([find(names[0])?, find(names[1])?, find(names[2])?]);
    let position = triple([&["x"], &["y"], &["z"]])
        .ok_or("PLY vertex element lacks one of the scalar properties x, y, z")?;
    let normal = triple([
        &["nx", "normal_x"],
        &["ny", "normal_y"],
        &["nz", "normal_z"],
    ]);
    let color = triple([
        &["red", "r", "diffuse_red"],
        &["green", "g", "diffuse_green"],
        &["blue", "b", "diffuse_blue"],
    ])
    .map(|rgb| ColorSource::Channels {
        rgb,
        float_is_unit: true,
    });
    let intensity = find(&[
        "intensity",
        "scalar_intensity",
        "reflectance",
        "scalar_reflectance",
        "remission",
        "scalar_remission",
    ]);
    Ok(PointLayout {
        position,
        normal,
        color,
        intensity,
    })
}

/// Renumbers faces after dropped vertices; faces touching one are dropped.
fn renumber_faces(faces: Vec<[u32; 3]>, kept: Option<&[bool]>) -> Vec<[u32; 3]> {
    let Some(kept) = kept else { return faces };
    let mut next = 0u32;
    let new_index: Vec<Option<u32>> = kept
        .iter()
        .map(|&k| {
            k.then(|| {
                next += 1;
                next - 1
            })
        })
        .collect();
    faces
        .into_iter()
        .filter_map(|f| {
            let map = |v: u32| new_index.get(v as usize).copied().flatten();
            Some([map(f[0])?, map(f[1])?, map(f[2])?])
        })
        .collect()
}

/// Station records as sensor origins over their checked `ranges`,
/// renumbered after dropped vertices.
fn sensor_origins(
    stations: &[StationRecord],
    ranges: &[std::ops::Range<u64>],
    kept: Option<&[bool]>,
) -> Vec<SensorOrigin> {
    // kept_before[i] = kept vertices among the first i; built only when needed.
    let kept_before: Option<Vec<usize>> = kept.map(|kept| {
        std::iter::once(0)
            .chain(kept.iter().scan(0usize, |n, &k| {
                *n += usize::from(k);
                Some(*n)
            }))
            .collect()
    });
    stations
        .iter()
        .zip(ranges)
        .map(|(s, r)| {
            // Checked against the vertex count, which fits in memory.
            let (start, end) = (r.start as usize, r.end as usize);
            let points = match &kept_before {
                Some(before) => before[start]..before[end],
                None => start..end,
            };
            SensorOrigin {
                position: s.position,
                world_from_sensor: None,
                points,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests;
