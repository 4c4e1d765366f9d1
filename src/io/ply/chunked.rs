//! PLY read chunk by chunk (see [`crate::io::chunks`]) in bounded memory.
//!
//! A binary body is mapped, not read: each chunk of vertex records is decoded
//! as the whole-file reader decodes them (same [`super::points::decode`]) and
//! the pages behind it are then handed back to the kernel, so the resident set
//! stays a few chunks large whatever the file's size. Chunks end at station
//! boundaries (scan2twin's `station` element), so every chunk names its
//! station. Ascii files (small in practice) are read whole and then split.

use std::path::Path;

use super::body::Body;
use super::header::{self, Encoding};
use super::points;
use crate::io::chunks::{ChunkedFile, Colors, PointChunk, Station};
use crate::io::{Error, Result};

/// Reads a PLY file's vertices in chunks of at most `chunk_points`.
pub(crate) fn read_chunks(
    path: &Path,
    chunk_points: usize,
    on_chunk: &mut dyn FnMut(PointChunk) -> Result<()>,
) -> Result<ChunkedFile> {
    let bytes = super::bytes::load_streaming(path)?;
    let bad = |detail: String| Error::format(path, detail);
    if bytes.is_empty() {
        return Err(bad("file is empty".into()));
    }
    let header = header::parse(&bytes).map_err(bad)?;
    if header.encoding == Encoding::Ascii {
        drop(bytes);
        let file = super::read(path)?.file;
        return crate::io::chunks::split_into_chunks(file, chunk_points, on_chunk);
    }
    let vertex = header
        .elements
        .iter()
        .find(|e| e.name == "vertex")
        .ok_or_else(|| bad("PLY header has no vertex element".into()))?;
    let big_endian = header.encoding == Encoding::BinaryBigEndian;
    let layout = super::vertex_layout(vertex, big_endian).map_err(bad)?;
    let (stride, _) = vertex.scalar_offsets();
    let body = Body {
        bytes: &bytes[header.body_offset..],
        big_endian,
        file_offset: header.body_offset,
    };
    let parts = body.split(&header.elements, vertex.count).map_err(bad)?;
    let records = parts
        .vertex_records
        .ok_or_else(|| bad("PLY header has no vertex element".into()))?;
    let count = vertex.count as usize;
    if !layout.fits(count, records.len()) {
        return Err(bad(
            "PLY vertex records are shorter than their properties (internal check)".into(),
        ));
    }
    // Station ranges, checked as the whole-file reader checks them.
    let mut ranges = Vec::with_capacity(parts.stations.len());
    for (k, s) in parts.stations.iter().enumerate() {
        let end = s
            .first
            .checked_add(s.count)
            .filter(|&end| end <= count as u64)
            .ok_or_else(|| {
                bad(format!(
                    "PLY station {k}: points {}..{}+{} exceed the {count} vertices",
                    s.first, s.first, s.count
                ))
            })?;
        ranges.push(s.first as usize..end as usize);
    }
    let records_start = records.as_ptr() as usize - bytes.as_ptr() as usize;
    let borrowed = matches!(records, std::borrow::Cow::Borrowed(_));
    let mut file_origin: Option<[f64; 3]> = None;
    let mut start = 0usize;
    let mut released = 0usize;
    while start < count {
        let station = ranges.iter().position(|r| r.contains(&start));
        let mut end = (start + chunk_points.max(1)).min(count);
        if let Some(s) = station {
            end = end.min(ranges[s].end);
        }
        // Never run into the next station's first point.
        if let Some(next) = ranges
            .iter()
            .map(|r| r.start)
            .filter(|&first| first > start)
            .min()
        {
            end = end.min(next);
        }
        let decoded = points::decode(&records[start * stride..end * stride], end - start, &layout);
        let mut cloud = decoded.cloud;
        let origin = *file_origin.get_or_insert(cloud.origin);
        if cloud.origin != origin {
            let shift: [f64; 3] = std::array::from_fn(|k| cloud.origin[k] - origin[k]);
            for p in &mut cloud.points {
                *p = std::array::from_fn(|k| (p[k] as f64 + shift[k]) as f32);
            }
        }
        on_chunk(PointChunk {
            origin,
            points: cloud.points,
            intensity: cloud.intensity,
            colors: cloud.colors.map(Colors::Rgb8),
            normals: cloud.normals,
            station,
        })?;
        if borrowed {
            released = bytes.release(records_start + released, records_start + end * stride);
            released -= records_start;
        }
        start = end;
    }
    Ok(ChunkedFile {
        format: format!("PLY {} {}", header.encoding.name(), header.version),
        fields: vertex
            .properties
            .iter()
            .map(|p| p.name().to_string())
            .collect(),
        records: vertex.count,
        stations: parts
            .stations
            .iter()
            .map(|s| Station {
                position: s.position,
                world_from_sensor: None,
            })
            .collect(),
    })
}

/// The vertex count a PLY header claims (for progress), `None` if unreadable.
pub(crate) fn claimed_vertices(path: &Path) -> Option<u64> {
    use std::io::Read;
    let mut head = Vec::new();
    std::fs::File::open(path)
        .ok()?
        .take(1 << 20)
        .read_to_end(&mut head)
        .ok()?;
    let header = header::parse(&head).ok()?;
    header
        .elements
        .iter()
        .find(|e| e.name == "vertex")
        .map(|e| e.count)
}
