//! LAS and LAZ reader (ASPRS LAS 1.0–1.4, LASzip-compressed or not).
//!
//! This module owns turning a `.las`/`.laz` file into [`PointChunk`]s and, by
//! collecting them, a [`CloudFile`]; it does not reproject, change units or
//! filter points (a LAS file in US survey feet stays in feet: the CRS unit is the
//! caller's business, see `units`). The `las` crate parses the header and VLRs;
//! the point records are decoded here ([`records`]), LAZ chunks decompressed in
//! parallel with the `laz` crate ([`laz`]).
//!
//! Precision: LAS stores every coordinate as an `i32` times a per-axis scale plus a
//! per-axis offset, and georeferenced files put those offsets in the millions
//! (UTM northings, state-plane feet). The cloud's `f64` origin is placed on the
//! file's first point, and every `f32` offset is `(raw - raw_first) · scale`, with
//! the difference taken in exact integer arithmetic and the product in `f64`. So
//! the only rounding is the final `f32` one, on a value no larger than the cloud's
//! extent — the header's (often sloppy) bounds are not trusted for this.
//!
//! Memory: points are decoded in batches of [`BATCH_POINTS`], so a header that
//! claims more points than the file holds fails with an error when the data runs
//! out instead of allocating for the claim up front.

mod header;
mod laz;
mod records;

use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use rayon::prelude::*;

use self::records::RecordLayout;
use super::chunk::{collect, ChunkedFile, PointChunk, DEFAULT_CHUNK_POINTS};
use super::{CloudFile, Error, Result};

/// Points read per batch: a few chunks per thread, ≈ 9–18 MB of records.
const BATCH_POINTS: usize = 1 << 18;

/// Upper bound on the points reserved up front for a LAZ file, whose point
/// count the file size cannot confirm.
const MAX_RESERVE_POINTS: u64 = 1 << 24;

/// Reads a `.las` or `.laz` file.
///
/// Positions keep the file's CRS units (see the module docs for how millimetres
/// survive). Colours are scaled to 8 bit: LAS specifies 16-bit channels, but many
/// writers store 0–255 in them, so channels are shifted down by 8 bits only when some
/// value exceeds 255. Intensity is kept as stored (no rescaling).
pub fn read(path: &Path) -> Result<CloudFile> {
    collect(|on_claim, on_chunk| read_inner(path, DEFAULT_CHUNK_POINTS, on_claim, on_chunk))
}

/// Reads a `.las` or `.laz` file chunk by chunk (see [`super::chunks`]): at most
/// `chunk_points` points a chunk, in file order, with intensity and (16-bit) colour.
pub fn read_chunks(
    path: &Path,
    chunk_points: usize,
    on_chunk: &mut dyn FnMut(PointChunk) -> Result<()>,
) -> Result<ChunkedFile> {
    read_inner(path, chunk_points, &mut |_| {}, on_chunk)
}

/// The point count the header claims (for progress).
pub(crate) fn claimed_points(path: &Path) -> Option<u64> {
    open_header(path).ok().map(|h| h.number_of_points())
}

/// [`read_chunks`], telling `on_claim` first how many points are worth reserving.
fn read_inner(
    path: &Path,
    chunk_points: usize,
    on_claim: &mut dyn FnMut(usize),
    on_chunk: &mut dyn FnMut(PointChunk) -> Result<()>,
) -> Result<ChunkedFile> {
    let file_len_bytes = std::fs::metadata(path)
        .map_err(|e| Error::io(path, e))?
        .len();
    let data_offset = header::preflight(path, file_len_bytes)?;
    let header = open_header(path)?;
    let data_offset = data_offset.unwrap_or(0);
    let point_format = *header.point_format();
    let format_id = point_format
        .to_u8()
        .map_err(|e| Error::format(path, format!("bad point format: {e}")))?;
    header::check_claim_fits_file(path, &header, file_len_bytes)?;
    let layout = RecordLayout::of(&header).ok_or_else(|| {
        Error::format(
            path,
            format!(
                "point records of {} bytes are too short for point format {format_id}",
                point_format.len()
            ),
        )
    })?;
    let claimed = header.number_of_points();
    let format = format!(
        "LAS {} pdrf {}{}",
        header::file_version(path).unwrap_or_else(|| header.version().to_string()),
        format_id,
        if point_format.is_compressed {
            " (LAZ)"
        } else {
            ""
        }
    );
    let fields = header::field_names(&header);
    let reserve = if point_format.is_compressed {
        claimed.min(MAX_RESERVE_POINTS)
    } else {
        claimed // check_claim_fits_file: the file holds them.
    };
    on_claim(reserve as usize);

    let mut batch = Batch {
        layout,
        chunk_points: chunk_points.max(1),
        origin_raw: None,
        on_chunk,
    };
    let records = if point_format.is_compressed {
        laz::read(path, &header, data_offset, &layout, &mut batch)?
    } else {
        read_plain(path, data_offset, claimed, &mut batch)?
    };
    Ok(ChunkedFile {
        format,
        fields,
        records,
        stations: Vec::new(),
    })
}

/// Header and VLRs through the `las` crate, with its errors said plainly.
fn open_header(path: &Path) -> Result<las::Header> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    contain_panic(path, || las::Header::new(BufReader::new(file)))?.map_err(|e| match e {
        las::Error::InvalidFileSignature(bytes) => Error::format(
            path,
            format!(
                "not a LAS/LAZ file: it starts with \"{}\", not \"LASF\"",
                bytes.escape_ascii()
            ),
        ),
        las::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            Error::format(path, format!("LAS/LAZ header or VLRs are cut short ({io})"))
        }
        las::Error::Io(io) => Error::io(path, io),
        other => Error::format(path, format!("not a readable LAS/LAZ header: {other}")),
    })
}

/// Decoded records on their way to the caller: fixes the origin on the first
/// record, splits into chunks, hands them over in order.
pub(super) struct Batch<'a> {
    layout: RecordLayout,
    chunk_points: usize,
    origin_raw: Option<[i32; 3]>,
    on_chunk: &'a mut dyn FnMut(PointChunk) -> Result<()>,
}

impl Batch<'_> {
    /// Decodes whole records and hands them over. Returns how many there were.
    fn push_records(&mut self, bytes: &[u8]) -> Result<u64> {
        let Some(origin) = self.origin(bytes) else {
            return Ok(0);
        };
        let chunks = self.layout.decode(bytes, origin, self.chunk_points);
        self.deliver(chunks)
    }

    /// [`Batch::push_records`] for several buffers (LAZ chunks), decoded in parallel.
    fn push_record_groups(&mut self, groups: &[Vec<u8>]) -> Result<u64> {
        let Some(origin) = groups.iter().find_map(|g| self.origin(g)) else {
            return Ok(0);
        };
        let (layout, chunk_points) = (self.layout, self.chunk_points);
        let decoded: Vec<Vec<PointChunk>> = groups
            .par_iter()
            .map(|g| layout.decode(g, origin, chunk_points))
            .collect();
        let mut n = 0;
        for chunks in decoded {
            n += self.deliver(chunks)?;
        }
        Ok(n)
    }

    fn origin(&mut self, bytes: &[u8]) -> Option<[i32; 3]> {
        if self.origin_raw.is_none() {
            self.origin_raw = self.layout.first_raw(bytes);
        }
        self.origin_raw
    }

    fn deliver(&mut self, chunks: Vec<PointChunk>) -> Result<u64> {
        let mut n = 0;
        for chunk in chunks {
            n += chunk.points.len() as u64;
            (self.on_chunk)(chunk)?;
        }
        Ok(n)
    }
}

/// Uncompressed records: read batch k + 1 while batch k decodes.
fn read_plain(path: &Path, data_offset: u64, claimed: u64, batch: &mut Batch<'_>) -> Result<u64> {
    let mut file = File::open(path).map_err(|e| Error::io(path, e))?;
    file.seek(SeekFrom::Start(data_offset))
        .map_err(|e| Error::io(path, e))?;
    let record_len = batch.layout.record_len;
    // Two buffers, swapped: one decodes while the other fills, and neither is
    // allocated (and faulted in) again per batch.
    let mut read_batch = |done: u64, bytes: &mut Vec<u8>| -> Result<()> {
        let n = (claimed - done).min(BATCH_POINTS as u64) as usize;
        bytes.resize(n * record_len, 0);
        file.read_exact(bytes).map_err(|e| {
            Error::format(
                path,
                format!("point data ends or is corrupt after {done} of the {claimed} points the header claims: {e}"),
            )
        })
    };
    let mut done = 0u64;
    let (mut current, mut next) = (Vec::new(), Vec::new());
    read_batch(0, &mut current)?;
    while !current.is_empty() {
        let Some(origin) = batch.origin(&current) else {
            break;
        };
        let next_start = done + (current.len() / record_len) as u64;
        let (layout, chunk_points) = (batch.layout, batch.chunk_points);
        let (chunks, filled) = rayon::join(
            || layout.decode(&current, origin, chunk_points),
            || read_batch(next_start, &mut next),
        );
        done += batch.deliver(chunks)?;
        filled?;
        std::mem::swap(&mut current, &mut next);
    }
    Ok(done)
}

/// Runs a `las`/`laz` call, turning a panic into an error.
///
/// Last resort, on purpose: the `laz` decoder (0.13) `assert!`s on symbols that
/// corrupt data produces (`sym < (1 << 16)` in `decoders.rs`, found by
/// `damaged_copies_never_panic`), and scan2twin must not panic on any input. The
/// decoder is dropped right after a caught panic, so no broken state is reused.
pub(super) fn contain_panic<T>(path: &Path, f: impl FnOnce() -> T) -> Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|payload| {
        let why = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown reason".to_string());
        Error::format(
            path,
            format!("corrupt LAS/LAZ data (the decoder gave up: {why})"),
        )
    })
}
