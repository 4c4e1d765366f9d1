//! PLY read chunk by chunk (see [`crate::io::chunks`]) in bounded memory.
//!
//! A binary body is mapped, not read: each block of vertex records is decoded
//! as the whole-file reader decodes them (same [`crate::io::records::points`] decoder, same
//! origin) and the pages behind it are then handed back to the kernel, so the
//! resident set stays a few blocks large whatever the file's size. Chunks end
//! at station boundaries (scan2twin's `station` element), so every chunk names
//! its station. Ascii bodies are streamed by `ascii_stream`.

use std::path::Path;

use super::body::Body;
use super::header::{self, Encoding, Header};
use crate::io::chunk::{ChunkedFile, PointChunk};
use crate::io::records::{station_ranges, RecordChunker};
use crate::io::{Error, Result};

/// Reads a PLY file's vertices in chunks of at most `chunk_points`.
pub(crate) fn read_chunks(
    path: &Path,
    chunk_points: usize,
    on_chunk: &mut dyn FnMut(PointChunk) -> Result<()>,
) -> Result<ChunkedFile> {
    let bad = |detail: String| Error::format(path, detail);
    // Twice the header limit: the parse then sees what it would see in the whole file.
    let head = crate::io::records::bytes::head(path, 2 * header::MAX_HEADER_BYTES + 1)?;
    let header = header::parse(&head).map_err(bad)?;
    if header.encoding == Encoding::Ascii {
        return super::ascii_stream::read_chunks(path, &header, chunk_points, on_chunk);
    }
    drop(head);
    let bytes = crate::io::records::bytes::load_streaming(path)?;
    binary_chunks(path, &bytes, &header, chunk_points, on_chunk)
}

fn binary_chunks(
    path: &Path,
    bytes: &crate::io::records::bytes::FileBytes,
    header: &Header,
    chunk_points: usize,
    on_chunk: &mut dyn FnMut(PointChunk) -> Result<()>,
) -> Result<ChunkedFile> {
    let bad = |detail: String| Error::format(path, detail);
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
    let ranges = station_ranges(
        parts.stations.iter().map(|s| (s.first, s.count)),
        vertex.count,
        "PLY station",
    )
    .map_err(bad)?;
    // The block holds exactly `count` records of at least one byte each, so the count fits.
    let count = vertex.count as usize;
    let records_start = records.as_ptr() as usize - bytes.as_ptr() as usize;
    let borrowed = matches!(records, std::borrow::Cow::Borrowed(_));
    let mut chunker = RecordChunker::new(path, chunk_points, ranges, on_chunk);
    let block = chunker.block_records();
    let mut start = 0usize;
    let mut released = 0usize;
    while start < count {
        let end = (start + block).min(count);
        let span = start * stride..(end * stride).min(records.len());
        chunker.push_block(&records[span], end - start, &layout)?;
        if borrowed {
            released = bytes.release(records_start + released, records_start + end * stride);
            released -= records_start;
        }
        start = end;
    }
    Ok(ChunkedFile {
        format: format!("PLY {} {}", header.encoding.name(), header.version),
        fields: super::field_names(vertex),
        records: vertex.count,
        stations: super::body::stations(&parts.stations),
    })
}

/// The vertex count a PLY header claims (for progress), `None` if unreadable.
pub(crate) fn claimed_vertices(path: &Path) -> Option<u64> {
    let head = crate::io::records::bytes::head(path, header::MAX_HEADER_BYTES + 1).ok()?;
    let header = header::parse(&head).ok()?;
    header
        .elements
        .iter()
        .find(|e| e.name == "vertex")
        .map(|e| e.count)
}
