//! LAZ point data: LASzip chunks decompressed in parallel.
//!
//! A chunked LAZ file (every LASzip writer since 2.0) ends with a chunk table
//! giving each chunk's compressed size and point count, and each chunk decodes on
//! its own. So batches of chunks are read, decompressed one chunk per task on
//! rayon with the `laz` crate, and decoded by [`RecordLayout`]; memory stays at a
//! few batches whatever the file's size. Every claim of the table is checked
//! against the file and the header before anything is allocated for it. Files
//! without a chunk table (LASzip's old point-wise compressor) go through the
//! `las` crate's sequential reader instead, into the same record decoding.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use laz::laszip::{ChunkTable, ChunkTableEntry};
use laz::LazVlr;
use rayon::prelude::*;

use super::records::RecordLayout;
use super::{contain_panic, Batch};
use crate::io::{Error, Result};

/// Decompressed bytes a single chunk may claim whatever its size; beyond this a
/// chunk may expand at most [`MAX_EXPANSION`] times, so a lying table cannot make
/// a small file allocate gigabytes. (LASzip writes 50 000-point chunks of a few
/// MB that compress 5–10 times; nothing real comes near either bound.)
const MAX_CHUNK_BYTES_FLOOR: u64 = 64 << 20;
const MAX_EXPANSION: u64 = 4096;

/// Compressed chunks read and decompressed per batch, per thread.
const CHUNKS_PER_THREAD: usize = 4;

/// LASzip compressors, from the first `u16` of the laszip VLR.
const POINT_WISE_CHUNKED: u16 = 2;
const LAYERED_CHUNKED: u16 = 3;

/// One compressed chunk: where its bytes are, how many points it holds.
#[derive(Debug, Clone, Copy)]
struct Chunk {
    offset_bytes: u64,
    entry: ChunkTableEntry,
}

/// Decodes the LAZ point data of `path` into `batch`. Returns the records read.
pub(super) fn read(
    path: &Path,
    header: &las::Header,
    data_offset: u64,
    layout: &RecordLayout,
    batch: &mut Batch<'_>,
) -> Result<u64> {
    let (vlr, compressor) = laszip_vlr(path, header, layout)?;
    let mut file = File::open(path).map_err(|e| Error::io(path, e))?;
    let file_len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    let chunked = compressor == POINT_WISE_CHUNKED || compressor == LAYERED_CHUNKED;
    let table_offset = if chunked {
        chunk_table_offset(path, &mut file, data_offset, file_len)?
    } else {
        None
    };
    let Some(table_offset) = table_offset else {
        return read_sequential(path, layout, batch);
    };
    let chunks = chunk_table(path, &mut file, data_offset, table_offset, &vlr, header)?;
    read_chunked(path, &mut file, &chunks, &vlr, layout, batch)
}

/// The file's laszip VLR, checked against the header's record length, and its
/// compressor id.
fn laszip_vlr(path: &Path, header: &las::Header, layout: &RecordLayout) -> Result<(LazVlr, u16)> {
    let vlr_data = header
        .vlrs()
        .iter()
        .find(|v| las::laz::is_laszip_vlr(v))
        .map(|v| v.data.clone())
        .ok_or_else(|| Error::format(path, "compressed point format but no laszip VLR"))?;
    let vlr = LazVlr::from_buffer(&vlr_data)
        .map_err(|e| Error::format(path, format!("unreadable laszip VLR: {e}")))?;
    if vlr.items_size() != layout.record_len as u64 {
        return Err(Error::format(
            path,
            format!(
                "laszip VLR describes {}-byte records, the header {}-byte ones",
                vlr.items_size(),
                layout.record_len
            ),
        ));
    }
    let compressor = vlr_data
        .get(..2)
        .map_or(0, |b| u16::from_le_bytes([b[0], b[1]]));
    Ok((vlr, compressor))
}

/// Decompresses the checked `chunks` a group at a time in parallel and hands
/// their records to `batch`. Returns the records read.
fn read_chunked(
    path: &Path,
    file: &mut File,
    chunks: &[Chunk],
    vlr: &LazVlr,
    layout: &RecordLayout,
    batch: &mut Batch<'_>,
) -> Result<u64> {
    let per_batch = CHUNKS_PER_THREAD * rayon::current_num_threads().max(1);
    let mut records = 0u64;
    let mut compressed = Vec::new();
    // Batch k is handed over (decoded, copied to the caller) on this thread
    // while batch k + 1 decompresses on the others.
    let mut ready: Vec<Vec<u8>> = Vec::new();
    for group in chunks.chunks(per_batch) {
        let (Some(first), Some(last)) = (group.first(), group.last()) else {
            continue;
        };
        let start = first.offset_bytes;
        let end = last.offset_bytes + last.entry.byte_count;
        compressed.resize((end - start) as usize, 0);
        file.seek(SeekFrom::Start(start))
            .and_then(|_| file.read_exact(&mut compressed))
            .map_err(|e| {
                Error::format(path, format!("LAZ chunk data at byte offset {start}: {e}"))
            })?;
        let mut next = None;
        let mut delivered = Ok(0);
        contain_panic(path, || {
            rayon::in_place_scope(|scope| {
                let (compressed, next) = (&compressed, &mut next);
                scope.spawn(move |_| {
                    *next = Some(decompress(group, start, compressed, vlr, layout.record_len));
                });
                delivered = batch.push_record_groups(&ready);
            })
        })?;
        records += delivered?;
        ready = next.unwrap_or_else(|| Ok(Vec::new())).map_err(|e| {
            Error::format(
                path,
                format!(
                    "corrupt LAZ data after {records} points (chunk at byte offset {start}): {e}"
                ),
            )
        })?;
    }
    records += batch.push_record_groups(&ready)?;
    Ok(records)
}

/// Decompresses a group of chunks whose bytes start at file offset `start` in
/// `compressed`, one chunk per rayon task.
fn decompress(
    group: &[Chunk],
    start: u64,
    compressed: &[u8],
    vlr: &LazVlr,
    record_len: usize,
) -> laz::Result<Vec<Vec<u8>>> {
    group
        .par_iter()
        .map(|c| {
            let at = (c.offset_bytes - start) as usize;
            let bytes = &compressed[at..at + c.entry.byte_count as usize];
            let mut out = vec![0u8; c.entry.point_count as usize * record_len];
            laz::par_decompress(bytes, &mut out, vlr, &[c.entry]).map(|()| out)
        })
        .collect()
}

/// Where the chunk table starts: the `i64` at the start of the point data, or
/// (when the writer could not seek back to set it) the file's last 8 bytes.
/// `None` when neither names a place inside the file: decoded sequentially.
fn chunk_table_offset(
    path: &Path,
    file: &mut File,
    data_offset: u64,
    file_len: u64,
) -> Result<Option<u64>> {
    let mut read_i64_at = |pos: SeekFrom| -> Option<i64> {
        let mut b = [0u8; 8];
        file.seek(pos).ok()?;
        file.read_exact(&mut b).ok()?;
        Some(i64::from_le_bytes(b))
    };
    let mut table = read_i64_at(SeekFrom::Start(data_offset)).unwrap_or(0);
    if table > data_offset as i64 && table as u64 >= file_len {
        return Err(Error::format(
            path,
            format!("file is truncated: the header is fine, but the LAZ chunk table should start at byte offset {table} and the file ends at {file_len}"),
        ));
    }
    if table <= data_offset as i64 {
        table = read_i64_at(SeekFrom::End(-8)).unwrap_or(0);
    }
    Ok((table > data_offset as i64 && (table as u64) < file_len).then_some(table as u64))
}

/// Reads and checks the chunk table: its count against the file's size (the
/// `laz` crate reserves memory for the claimed count), the chunks' bytes against
/// the space before the table, their points against the header.
fn chunk_table(
    path: &Path,
    file: &mut File,
    data_offset: u64,
    table_offset: u64,
    vlr: &LazVlr,
    header: &las::Header,
) -> Result<Vec<Chunk>> {
    let bad = |detail: String| Error::format(path, detail);
    let file_len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    let mut head = [0u8; 8];
    file.seek(SeekFrom::Start(table_offset))
        .and_then(|_| file.read_exact(&mut head))
        .map_err(|e| {
            bad(format!(
                "LAZ chunk table at byte offset {table_offset}: {e}"
            ))
        })?;
    let count = u64::from(u32::from_le_bytes([head[4], head[5], head[6], head[7]]));
    if count > file_len {
        return Err(bad(format!(
            "LAZ chunk table at byte offset {table_offset} claims {count} chunks, more than the file's {file_len} bytes can hold"
        )));
    }
    file.seek(SeekFrom::Start(data_offset))
        .map_err(|e| Error::io(path, e))?;
    let table = ChunkTable::read_from(&mut *file, vlr).map_err(|e| {
        bad(format!(
            "unreadable LAZ chunk table at byte offset {table_offset}: {e}"
        ))
    })?;
    let mut entries: Vec<ChunkTableEntry> = table.as_ref().to_vec();
    let claimed = header.number_of_points();
    if !vlr.uses_variable_size_chunks() {
        fix_last_chunk(path, &mut entries, claimed, vlr)?;
    }
    let points: u64 = entries.iter().map(|e| e.point_count).sum();
    if points != claimed {
        return Err(bad(format!(
            "header claims {claimed} points, but the LAZ chunk table holds {points}"
        )));
    }
    placed_chunks(path, entries, data_offset, table_offset, vlr)
}

/// Fixed-size chunks: the last one holds what is left of the `claimed` points.
fn fix_last_chunk(
    path: &Path,
    entries: &mut [ChunkTableEntry],
    claimed: u64,
    vlr: &LazVlr,
) -> Result<()> {
    let n_chunks = entries.len();
    let before_last = (n_chunks as u64).saturating_sub(1) * u64::from(vlr.chunk_size());
    if let Some(last) = entries.last_mut() {
        let left = claimed
            .checked_sub(before_last)
            .filter(|&n| n >= 1 && n <= last.point_count);
        last.point_count = left.ok_or_else(|| {
            Error::format(
                path,
                format!(
                    "header claims {claimed} points, but the LAZ chunk table holds {} chunks of {}",
                    n_chunks,
                    vlr.chunk_size()
                ),
            )
        })?;
    }
    Ok(())
}

/// The chunks at their file offsets (the first just after the table offset
/// word at `data_offset`), each checked to end before the table at
/// `table_offset` and to claim no more points than its bytes can expand to.
fn placed_chunks(
    path: &Path,
    entries: Vec<ChunkTableEntry>,
    data_offset: u64,
    table_offset: u64,
    vlr: &LazVlr,
) -> Result<Vec<Chunk>> {
    let bad = |detail: String| Error::format(path, detail);
    let mut offset = data_offset + 8;
    let mut chunks = Vec::with_capacity(entries.len());
    for (k, entry) in entries.into_iter().enumerate() {
        let end = offset.saturating_add(entry.byte_count);
        if end > table_offset {
            return Err(bad(format!(
                "LAZ chunk {k} at byte offset {offset} claims {} bytes, past the chunk table at {table_offset}: the file is truncated or corrupt",
                entry.byte_count
            )));
        }
        let max_bytes = MAX_CHUNK_BYTES_FLOOR.max(entry.byte_count.saturating_mul(MAX_EXPANSION));
        if entry.point_count.saturating_mul(vlr.items_size()) > max_bytes {
            return Err(bad(format!(
                "LAZ chunk {k} claims {} points in {} bytes",
                entry.point_count, entry.byte_count
            )));
        }
        chunks.push(Chunk {
            offset_bytes: offset,
            entry,
        });
        offset = end;
    }
    Ok(chunks)
}

/// The `las` crate's sequential reader, for LAZ without a chunk table.
fn read_sequential(path: &Path, layout: &RecordLayout, batch: &mut Batch<'_>) -> Result<u64> {
    let mut reader = contain_panic(path, || las::Reader::from_path(path))?
        .map_err(|e| Error::format(path, format!("LAZ point data: {e}")))?;
    let header = reader.header().clone();
    let claimed = header.number_of_points();
    let mut data = las::PointDataBuilder::new().for_header(&header).build();
    let mut read_points = 0u64;
    while read_points < claimed {
        let want = (claimed - read_points).min(super::BATCH_POINTS as u64);
        let got = contain_panic(path, || reader.fill_points(want, &mut data))?.map_err(|e| {
            Error::format(
                path,
                format!("point data ends or is corrupt after {read_points} of the {claimed} points the header claims: {e}"),
            )
        })?;
        if got == 0 {
            return Err(Error::format(
                path,
                format!(
                    "point data ends after {read_points} of the {claimed} points the header claims"
                ),
            ));
        }
        let bytes = data.raw_bytes();
        let bytes = bytes
            .get(..got as usize * layout.record_len)
            .unwrap_or(bytes);
        read_points += batch.push_records(bytes)?;
    }
    Ok(read_points)
}
