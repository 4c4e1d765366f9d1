//! An ascii PLY body streamed: tokens read a block at a time, each block of
//! vertex records transcoded to binary and decoded like a binary body's.
//!
//! Memory is bounded by a block of vertices (see
//! [`RecordChunker::block_records`]), not by the file. Other elements are
//! transcoded too, so the file is checked as the whole-file reader checks it:
//! skipped elements (Stanford range grids, a second vertex element) record by
//! record, while the first `face` element is held whole while its indices are
//! checked (a mesh's faces; a scan has none). scan2twin's `station` element
//! gives the stations; when it follows the vertices, a first pass reads it
//! before the vertices are handed out, since every chunk names its station.

use std::borrow::Cow;
use std::path::Path;

use super::ascii::transcode_records;
use super::body::{Body, StationRecord};
use super::header::{Element, Header};
use crate::io::chunk::{ChunkedFile, PointChunk};
use crate::io::records::Tokens;
use crate::io::records::{station_ranges, RecordChunker};
use crate::io::{Error, Result};

/// Records of a skipped element transcoded (and dropped) at a time.
const SKIP_RECORDS: u64 = 4096;

type FileTokens = Tokens<std::fs::File>;

/// Reads an ascii PLY's vertices in chunks of at most `chunk_points`.
pub(crate) fn read_chunks(
    path: &Path,
    header: &Header,
    chunk_points: usize,
    on_chunk: &mut dyn FnMut(PointChunk) -> Result<()>,
) -> Result<ChunkedFile> {
    let bad = |detail: String| Error::format(path, detail);
    let vi = header
        .elements
        .iter()
        .position(|e| e.name == "vertex")
        .ok_or_else(|| bad("PLY header has no vertex element".into()))?;
    let vertex = &header.elements[vi];
    let layout = super::vertex_layout(vertex, false).map_err(bad)?;
    let late_stations = header.elements[vi + 1..]
        .iter()
        .any(|e| e.name == "station");
    let first_pass = if late_stations {
        let mut first_pass = Walk::new(path, header, vertex.count)?;
        for element in &header.elements {
            first_pass.element(element)?;
        }
        Some(first_pass.stations)
    } else {
        None
    };
    let mut walk = Walk::new(path, header, vertex.count)?;
    for element in &header.elements[..vi] {
        walk.element(element)?;
    }
    let stations = first_pass.unwrap_or_else(|| std::mem::take(&mut walk.stations));
    let ranges = station_ranges(
        stations.iter().map(|s| (s.first, s.count)),
        vertex.count,
        "PLY station",
    )
    .map_err(bad)?;
    let mut chunker = RecordChunker::new(path, chunk_points, ranges, on_chunk);
    walk.vertices(vertex, &layout, &mut chunker)?;
    for element in &header.elements[vi + 1..] {
        walk.element(element)?;
    }
    Ok(ChunkedFile {
        format: format!("PLY {} {}", header.encoding.name(), header.version),
        fields: super::field_names(vertex),
        records: vertex.count,
        stations: super::body::stations(&stations),
    })
}

/// One pass over the body's tokens, element by element.
struct Walk<'a> {
    path: &'a Path,
    tokens: FileTokens,
    vertex_count: u64,
    seen_vertex: bool,
    seen_face: bool,
    stations: Vec<StationRecord>,
    buf: Vec<u8>,
}

impl<'a> Walk<'a> {
    fn new(path: &'a Path, header: &Header, vertex_count: u64) -> Result<Self> {
        let file = crate::io::records::bytes::open_at(path, header.body_offset)?;
        Ok(Walk {
            path,
            tokens: Tokens::new(file, header.lines + 1),
            vertex_count,
            seen_vertex: false,
            seen_face: false,
            stations: Vec::new(),
            buf: Vec::new(),
        })
    }

    /// Transcodes `records` of `element` into `buf` (appending).
    fn transcode(&mut self, element: &Element, records: std::ops::Range<u64>) -> Result<()> {
        transcode_records(element, records, &mut self.tokens, &mut self.buf).map_err(|detail| {
            match self.tokens.take_io_error() {
                Some(e) => Error::io(self.path, e),
                None => Error::format(self.path, detail),
            }
        })
    }

    /// Reads a non-vertex element (or the first vertex element, when only
    /// walking past it): faces checked, stations kept, the rest skipped.
    fn element(&mut self, element: &Element) -> Result<()> {
        let kept = match element.name.as_str() {
            "vertex" if !self.seen_vertex => {
                self.seen_vertex = true;
                false
            }
            "face" if !self.seen_face => {
                self.seen_face = true;
                true
            }
            "station" => true,
            _ => false,
        };
        if !kept {
            let mut start = 0;
            while start < element.count {
                let end = (start + SKIP_RECORDS).min(element.count);
                self.buf.clear();
                self.transcode(element, start..end)?;
                start = end;
            }
            return Ok(());
        }
        self.buf.clear();
        self.transcode(element, 0..element.count)?;
        let body = Body {
            bytes: &self.buf,
            big_endian: false,
            file_offset: 0,
        };
        let parts = body
            .split(std::slice::from_ref(element), self.vertex_count)
            .map_err(|detail| Error::format(self.path, detail))?;
        self.stations.extend(parts.stations);
        self.buf = Vec::new();
        Ok(())
    }

    /// Transcodes the vertex element a block at a time into `chunker`.
    fn vertices(
        &mut self,
        vertex: &Element,
        layout: &crate::io::records::points::PointLayout,
        chunker: &mut RecordChunker<'_>,
    ) -> Result<()> {
        self.seen_vertex = true;
        let block = chunker.block_records() as u64;
        let mut start = 0;
        while start < vertex.count {
            let end = (start + block).min(vertex.count);
            self.buf.clear();
            self.transcode(vertex, start..end)?;
            let n = end - start;
            let records: Cow<'_, [u8]> = if vertex.fixed_size().is_some() {
                Cow::Borrowed(&self.buf)
            } else {
                // Lists among the vertex properties: cut them out as the binary path does.
                let block_element = Element {
                    count: n,
                    ..vertex.clone()
                };
                let body = Body {
                    bytes: &self.buf,
                    big_endian: false,
                    file_offset: 0,
                };
                body.split(std::slice::from_ref(&block_element), n)
                    .map_err(|detail| Error::format(self.path, detail))?
                    .vertex_records
                    .unwrap_or_default()
            };
            chunker.push_block(&records, n as usize, layout)?;
            start = end;
        }
        Ok(())
    }
}
