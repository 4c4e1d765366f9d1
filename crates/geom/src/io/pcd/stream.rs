//! A PCD body read a block of points at a time, into [`RecordChunker`].
//!
//! `ascii` bodies are tokenized and transcoded a block at a time, `binary`
//! ones read a block at a time: memory is bounded by the block (see
//! [`RecordChunker::block_records`]), not by the file. A `binary_compressed`
//! body is one LZF block by the format (PCL compresses the whole field-major
//! body at once), so it is read and decompressed whole (memory ∝ the cloud,
//! as for any reader of the format) and only then handed out in chunks.

use std::io::Read;
use std::path::Path;

use super::header::{self, Data, Header};
use super::{format_name, lzf, point_layout, world_from_sensor, Layout};
use crate::io::chunk::{ChunkedFile, PointChunk, Station, DEFAULT_CHUNK_POINTS};
use crate::io::records::bytes;
use crate::io::records::points::PointLayout;
use crate::io::records::scalar::push_token;
use crate::io::records::RecordChunker;
use crate::io::records::Tokens;
use crate::io::{Error, Result};

/// Reads `path` in chunks of at most `chunk_points` (0: the default), telling
/// `reserve` first how many points are worth reserving (bounded by the file size).
pub(crate) fn read(
    path: &Path,
    chunk_points: usize,
    reserve: &mut dyn FnMut(usize),
    on_chunk: &mut dyn FnMut(PointChunk) -> Result<()>,
) -> Result<ChunkedFile> {
    let bad = |detail: String| Error::format(path, detail);
    // Twice the header limit: the parse then sees what it would see in the whole file.
    let head = bytes::head(path, 2 * header::MAX_HEADER_BYTES + 1)?;
    let header = header::parse(&head).map_err(bad)?;
    drop(head);
    let file_len = std::fs::metadata(path)
        .map_err(|e| Error::io(path, e))?
        .len();
    let body = Body {
        path,
        header: &header,
        len: file_len.saturating_sub(header.data_offset as u64),
    };
    let chunk_points = match chunk_points {
        0 => DEFAULT_CHUNK_POINTS,
        n => n,
    };
    // VIEWPOINT: one station that recorded every point.
    let (ranges, stations) = match header.viewpoint {
        Some(v) => (
            std::iter::once(0..header.points).collect(),
            vec![Station {
                position: [v[0], v[1], v[2]],
                world_from_sensor: world_from_sensor(v),
            }],
        ),
        None => (Vec::new(), Vec::new()),
    };
    let mut chunker = RecordChunker::new(path, chunk_points, ranges, on_chunk);
    match header.data {
        Data::Ascii => body.ascii(&mut chunker, reserve)?,
        Data::Binary => body.binary(&mut chunker, reserve)?,
        Data::BinaryCompressed => body.compressed(&mut chunker, reserve)?,
    }
    Ok(ChunkedFile {
        format: format_name(&header),
        fields: header.fields.iter().map(|f| f.name.clone()).collect(),
        records: header.points,
        stations,
    })
}

/// The body of one file: where it starts (in the header) and how long it is.
struct Body<'a> {
    path: &'a Path,
    header: &'a Header,
    len: u64,
}

impl Body<'_> {
    fn bad(&self, detail: String) -> Error {
        Error::format(self.path, detail)
    }

    fn layout(&self, layout: Layout) -> Result<PointLayout> {
        point_layout(&self.header.fields, layout).map_err(|d| self.bad(d))
    }

    fn open(&self) -> Result<std::io::BufReader<std::fs::File>> {
        bytes::open_at(self.path, self.header.data_offset).map(std::io::BufReader::new)
    }

    /// Points `start..` in blocks of the chunker's size, up to POINTS.
    fn blocks(&self, chunker: &RecordChunker<'_>) -> impl Iterator<Item = (u64, usize)> {
        let (points, block) = (self.header.points, chunker.block_records() as u64);
        (0..points.div_ceil(block)).map(move |k| {
            let start = k * block;
            (start, block.min(points - start) as usize)
        })
    }

    fn ascii(&self, chunker: &mut RecordChunker<'_>, reserve: &mut dyn FnMut(usize)) -> Result<()> {
        let header = self.header;
        let layout = self.layout(Layout::Interleaved)?;
        // A value takes at least two characters: never reserve more than the text allows.
        let values: u64 = header.fields.iter().map(|f| f.count as u64).sum();
        reserve(header.points.min(self.len / (2 * values.max(1)) + 1) as usize);
        let file = bytes::open_at(self.path, header.data_offset)?;
        let mut tokens = Tokens::new(file, header.lines + 1);
        let mut buf = Vec::new();
        for (start, n) in self.blocks(chunker) {
            buf.clear();
            transcode(&mut tokens, header, start..start + n as u64, &mut buf).map_err(|d| {
                match tokens.take_io_error() {
                    Some(e) => Error::io(self.path, e),
                    None => self.bad(d),
                }
            })?;
            chunker.push_block(&buf, n, &layout)?;
        }
        Ok(())
    }

    fn binary(
        &self,
        chunker: &mut RecordChunker<'_>,
        reserve: &mut dyn FnMut(usize),
    ) -> Result<()> {
        let header = self.header;
        let step = header.point_step();
        let need = u128::from(header.points) * step as u128;
        if need > u128::from(self.len) {
            return Err(self.bad(format!(
                "PCD binary body: POINTS {} × {step} bytes = {need} bytes, but only {} bytes follow the header \
                 (byte offset {})",
                header.points, self.len, header.data_offset
            )));
        }
        // Checked against the file size just now, so the count fits in memory.
        reserve(header.points as usize);
        let layout = self.layout(Layout::Interleaved)?;
        let mut reader = self.open()?;
        let mut buf = Vec::new();
        for (_, n) in self.blocks(chunker) {
            buf.resize(n * step, 0);
            reader
                .read_exact(&mut buf)
                .map_err(|e| Error::io(self.path, e))?;
            chunker.push_block(&buf, n, &layout)?;
        }
        Ok(())
    }

    fn compressed(
        &self,
        chunker: &mut RecordChunker<'_>,
        reserve: &mut dyn FnMut(usize),
    ) -> Result<()> {
        let header = self.header;
        let at = header.data_offset;
        let mut reader = self.open()?;
        let mut words = [0u8; 8];
        if self.len < 8 {
            return Err(self.bad(format!(
                "PCD binary_compressed body at byte offset {at}: file ends inside the size words"
            )));
        }
        reader
            .read_exact(&mut words)
            .map_err(|e| Error::io(self.path, e))?;
        let word = |k: usize| {
            u32::from_le_bytes([
                words[4 * k],
                words[4 * k + 1],
                words[4 * k + 2],
                words[4 * k + 3],
            ])
        };
        let (compressed, uncompressed) = (word(0) as usize, word(1) as usize);
        let expected = u128::from(header.points) * header.point_step() as u128;
        if uncompressed as u128 != expected {
            return Err(self.bad(format!(
                "PCD binary_compressed body at byte offset {at}: declares {uncompressed} uncompressed bytes, but \
                 POINTS {} × {} bytes = {expected}",
                header.points,
                header.point_step()
            )));
        }
        if compressed as u64 > self.len - 8 {
            return Err(self.bad(format!(
                "PCD binary_compressed body at byte offset {at}: declares {compressed} compressed bytes, only {} follow",
                self.len - 8
            )));
        }
        let mut payload = vec![0u8; compressed];
        reader
            .read_exact(&mut payload)
            .map_err(|e| Error::io(self.path, e))?;
        let records = lzf::decompress(&payload, uncompressed).map_err(|e| {
            self.bad(format!(
                "PCD binary_compressed body (payload from byte offset {}): {e}",
                at + 8
            ))
        })?;
        drop(payload);
        // The records are POINTS × point_step bytes in memory, so the count fits.
        let count = header.points as usize;
        reserve(count);
        for (start, n) in self.blocks(chunker) {
            let first = start as usize;
            let layout = self.layout(Layout::FieldMajor { count, first })?;
            chunker.push_block(&records, n, &layout)?;
        }
        Ok(())
    }
}

/// Appends points `points` of an ascii body as interleaved little-endian records.
fn transcode<R: Read>(
    tokens: &mut Tokens<R>,
    header: &Header,
    points: std::ops::Range<u64>,
    out: &mut Vec<u8>,
) -> std::result::Result<(), String> {
    for point in points {
        for field in &header.fields {
            for _ in 0..field.count {
                let Some(token) = tokens.next_token() else {
                    return Err(format!(
                        "PCD ascii body line {}: file ends at point {point} of {} (POINTS)",
                        tokens.line(),
                        header.points
                    ));
                };
                let pushed = push_token(out, token, field.ty);
                pushed.map_err(|e| {
                    format!(
                        "PCD ascii body line {}: point {point} field '{}': {e}",
                        tokens.line(),
                        field.name
                    )
                })?;
            }
        }
    }
    Ok(())
}
