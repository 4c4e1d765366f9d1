//! Fixed-size point records, decoded a block at a time, handed out as chunks.
//!
//! Every record-based reader (PLY, PCD, text) ends here once it has a block
//! of records in memory: binary records as the file holds them, ascii ones
//! transcoded. The [`RecordChunker`] keeps what must stay the same across the
//! blocks of one file: the origin (from the first block, see
//! [`points::ORIGIN_SAMPLE_RECORDS`]), the file index of the next record and
//! the station each record belongs to, so no chunk spans two stations.

use std::ops::Range;
use std::path::Path;

use super::points::{self, PointLayout};
use crate::cloud::PointCloud;
use crate::io::chunk::{Colors, PointChunk};
use crate::io::{Error, Result};

/// Cuts decoded record blocks into chunks and hands them on.
pub(crate) struct RecordChunker<'a> {
    path: &'a Path,
    chunk_points: usize,
    origin: Option<[f64; 3]>,
    /// Record ranges (file indices) of the stations, in station order.
    stations: Vec<Range<u64>>,
    next_record: u64,
    on_chunk: &'a mut dyn FnMut(PointChunk) -> Result<()>,
}

impl<'a> RecordChunker<'a> {
    /// A chunker for the records of `path`; `stations` are record ranges
    /// already checked against the record count.
    pub(crate) fn new(
        path: &'a Path,
        chunk_points: usize,
        stations: Vec<Range<u64>>,
        on_chunk: &'a mut dyn FnMut(PointChunk) -> Result<()>,
    ) -> Self {
        RecordChunker {
            path,
            chunk_points: chunk_points.max(1),
            origin: None,
            stations,
            next_record: 0,
            on_chunk,
        }
    }

    /// Records a reader should gather per block: a whole chunk, and never
    /// fewer than the origin sample (so the origin does not depend on the
    /// chunk size). Memory is bounded by this, not by the file.
    pub(crate) fn block_records(&self) -> usize {
        self.chunk_points.max(points::ORIGIN_SAMPLE_RECORDS)
    }

    /// Decodes the next `count` records of the file (laid out in `bytes` as
    /// `layout` says) and hands them on in chunks.
    pub(crate) fn push_block(
        &mut self,
        bytes: &[u8],
        count: usize,
        layout: &PointLayout,
    ) -> Result<()> {
        if !layout.fits(count, bytes.len()) {
            return Err(Error::format(
                self.path,
                "point records are shorter than their fields (internal check)",
            ));
        }
        let origin = *self
            .origin
            .get_or_insert_with(|| points::sample_origin(bytes, count, &layout.position));
        let decoded = points::decode_at(bytes, count, layout, origin);
        // kept_before[r] = points kept among the block's first r records.
        let kept_before: Option<Vec<usize>> = decoded.kept.as_ref().map(|kept| {
            std::iter::once(0)
                .chain(kept.iter().scan(0usize, |n, &k| {
                    *n += usize::from(k);
                    Some(*n)
                }))
                .collect()
        });
        let point_at = |r: usize| kept_before.as_ref().map_or(r, |before| before[r]);
        let mut cloud = decoded.cloud;
        let total = cloud.len();
        let mut start = 0usize;
        while start < count {
            let (end, station) = self.piece(start, count);
            let range = point_at(start)..point_at(end);
            start = end;
            if range.is_empty() {
                continue;
            }
            let chunk = if range.len() == total {
                take_all(&mut cloud, origin, station)
            } else {
                copy_range(&cloud, range, station)
            };
            (self.on_chunk)(chunk)?;
        }
        self.next_record += count as u64;
        Ok(())
    }

    /// The end (block index) of the piece starting at block record `start`, and
    /// its station: at most a chunk, never across a station's start or end.
    fn piece(&self, start: usize, count: usize) -> (usize, Option<usize>) {
        let first = self.next_record + start as u64;
        let mut end = self.next_record + (start + self.chunk_points).min(count) as u64;
        let station = self.stations.iter().position(|r| r.contains(&first));
        if let Some(s) = station {
            end = end.min(self.stations[s].end);
        }
        if let Some(next) = self
            .stations
            .iter()
            .map(|r| r.start)
            .filter(|&s| s > first)
            .min()
        {
            end = end.min(next);
        }
        ((end - self.next_record) as usize, station)
    }
}

fn take_all(cloud: &mut PointCloud, origin: [f64; 3], station: Option<usize>) -> PointChunk {
    PointChunk {
        origin,
        points: std::mem::take(&mut cloud.points),
        intensity: cloud.intensity.take(),
        colors: cloud.colors.take().map(Colors::Rgb8),
        normals: cloud.normals.take(),
        station,
    }
}

fn copy_range(cloud: &PointCloud, range: Range<usize>, station: Option<usize>) -> PointChunk {
    PointChunk {
        origin: cloud.origin,
        points: cloud.points[range.clone()].to_vec(),
        intensity: cloud.intensity.as_ref().map(|v| v[range.clone()].to_vec()),
        colors: cloud
            .colors
            .as_ref()
            .map(|v| Colors::Rgb8(v[range.clone()].to_vec())),
        normals: cloud.normals.as_ref().map(|v| v[range].to_vec()),
        station,
    }
}

/// Station record ranges checked against the `count` records of a file:
/// `(first, count)` pairs as the file states them; `what` names them in errors.
pub(crate) fn station_ranges(
    stations: impl IntoIterator<Item = (u64, u64)>,
    count: u64,
    what: &str,
) -> std::result::Result<Vec<Range<u64>>, String> {
    stations
        .into_iter()
        .enumerate()
        .map(|(k, (first, n))| {
            first
                .checked_add(n)
                .filter(|&end| end <= count)
                .map(|end| first..end)
                .ok_or_else(|| {
                    format!("{what} {k}: points {first}..{first}+{n} exceed the {count} vertices")
                })
        })
        .collect()
}
