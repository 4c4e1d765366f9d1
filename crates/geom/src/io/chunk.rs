//! A chunk of points, and the collector that turns chunks into one cloud.
//!
//! A chunked reader hands its caller a [`PointChunk`] of at most `chunk_points`
//! consecutive points at a time and forgets it, so a streaming ingest can
//! voxel-downsample on the fly while the file is never held whole. The
//! whole-cloud readers are a [`CloudBuilder`] collecting those same chunks, so a
//! format has one decoding path, not two.
//!
//! This module owns the chunk types and the collector; every format module uses
//! them. The dispatch by format is [`super::chunks`]'; the decoding stays in
//! each format's module.

use std::ops::Range;

use super::{CloudFile, Result};
use crate::cloud::{PointCloud, SensorOrigin};

/// Points per chunk when the caller has no preference: ≈ 0.8–2 MB of attributes,
/// large enough to amortise per-chunk work, small enough to stay in cache.
pub const DEFAULT_CHUNK_POINTS: usize = 65_536;

/// A run of consecutive points of one file (and of one station, when the file
/// records stations). Every `Some` attribute has `points.len()` entries.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointChunk {
    /// World position the `points` are offsets from; the same for every chunk of a file.
    pub origin: [f64; 3],
    /// Positions relative to `origin`, already in the file's common (world) frame.
    pub points: Vec<[f32; 3]>,
    /// Intensity as stored (no rescaling).
    pub intensity: Option<Vec<f32>>,
    pub colors: Option<Colors>,
    /// Unit normals in the common frame.
    pub normals: Option<Vec<[f32; 3]>>,
    /// Index into [`ChunkedFile::stations`] of the station that recorded these points.
    pub station: Option<usize>,
}

/// Colour as a chunk carries it.
#[derive(Debug, Clone, PartialEq)]
pub enum Colors {
    /// 8-bit channels.
    Rgb8(Vec<[u8; 3]>),
    /// LAS's 16-bit channels as stored. Many writers store 0–255 in them, so the
    /// real depth is known only at the end of the file: [`CloudBuilder`] shifts
    /// them down by 8 bits only when some value of the file exceeds 255.
    Rgb16(Vec<[u16; 3]>),
}

impl Colors {
    fn len(&self) -> usize {
        match self {
            Colors::Rgb8(c) => c.len(),
            Colors::Rgb16(c) => c.len(),
        }
    }
}

/// A scanner station as a chunked reader reports it (its points are the chunks
/// whose [`PointChunk::station`] names it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Station {
    /// Scanner position in world coordinates.
    pub position: [f64; 3],
    /// Pose of the scanner frame, row-major 4×4, when the file has one.
    pub world_from_sensor: Option<[[f64; 4]; 4]>,
}

/// What a chunked read tells about the file besides its points.
#[derive(Debug, Clone, PartialEq)]
pub struct ChunkedFile {
    /// As [`CloudFile::format`].
    pub format: String,
    /// As [`CloudFile::fields`].
    pub fields: Vec<String>,
    /// As [`CloudFile::records`].
    pub records: u64,
    /// Stations in file order; empty when the file records none.
    pub stations: Vec<Station>,
}

/// Collects chunks into one [`PointCloud`]. An attribute is kept only if every
/// chunk has it; station ranges follow the chunks' station indices.
#[derive(Debug, Default)]
pub(crate) struct CloudBuilder {
    cloud: PointCloud,
    chunks: usize,
    colors16: Option<Vec<[u16; 3]>>,
    /// Largest 16-bit channel value seen, to choose the colour depth at the end.
    max_channel16: u16,
    /// Index range per station index, as chunks arrive.
    station_ranges: Vec<Option<Range<usize>>>,
}

/// A whole cloud from a chunked reader: `read` is told where to report how
/// many points are worth reserving and where to hand each chunk; every chunk
/// is collected, the stations come from the file's [`ChunkedFile`]. The one
/// whole-file read of every chunked format.
pub(crate) fn collect(
    read: impl FnOnce(
        &mut dyn FnMut(usize),
        &mut dyn FnMut(PointChunk) -> Result<()>,
    ) -> Result<ChunkedFile>,
) -> Result<CloudFile> {
    let builder = std::cell::RefCell::new(CloudBuilder::default());
    let info = read(
        &mut |claimed| builder.borrow_mut().reserve(claimed),
        &mut |chunk| {
            builder.borrow_mut().push(chunk);
            Ok(())
        },
    )?;
    Ok(CloudFile {
        cloud: builder.into_inner().finish(&info.stations),
        format: info.format,
        fields: info.fields,
        records: info.records,
    })
}

impl CloudBuilder {
    /// Reserves room for `points` more (the caller bounds the claim by the file size).
    pub(crate) fn reserve(&mut self, points: usize) {
        self.cloud.points.reserve(points);
    }

    pub(crate) fn push(&mut self, chunk: PointChunk) {
        let n = chunk.points.len();
        if n == 0 {
            return;
        }
        let first = self.chunks == 0;
        self.chunks += 1;
        let start = self.cloud.points.len();
        if first {
            self.cloud.origin = chunk.origin;
            let reserve = self.cloud.points.capacity();
            self.cloud.intensity = chunk
                .intensity
                .as_ref()
                .map(|_| Vec::with_capacity(reserve));
            self.cloud.normals = chunk.normals.as_ref().map(|_| Vec::with_capacity(reserve));
            match &chunk.colors {
                Some(Colors::Rgb8(_)) => self.cloud.colors = Some(Vec::with_capacity(reserve)),
                Some(Colors::Rgb16(_)) => self.colors16 = Some(Vec::with_capacity(reserve)),
                None => {}
            }
        }
        self.cloud.points.extend_from_slice(&chunk.points);
        extend(&mut self.cloud.intensity, chunk.intensity.as_deref(), n);
        extend(&mut self.cloud.normals, chunk.normals.as_deref(), n);
        match &chunk.colors {
            Some(Colors::Rgb8(c)) => {
                extend(&mut self.cloud.colors, Some(c), n);
                self.colors16 = None;
            }
            Some(Colors::Rgb16(c)) => {
                extend(&mut self.colors16, Some(c), n);
                self.cloud.colors = None;
                self.max_channel16 = c
                    .iter()
                    .flatten()
                    .fold(self.max_channel16, |m, &v| m.max(v));
            }
            None => {
                self.cloud.colors = None;
                self.colors16 = None;
            }
        }
        debug_assert!(chunk.colors.as_ref().is_none_or(|c| c.len() == n));
        if let Some(s) = chunk.station {
            if self.station_ranges.len() <= s {
                self.station_ranges.resize(s + 1, None);
            }
            let r = self.station_ranges[s].get_or_insert(start..start);
            r.end = start + n;
        }
    }

    /// The cloud, with one [`SensorOrigin`] per station (in file order).
    pub(crate) fn finish(mut self, stations: &[Station]) -> PointCloud {
        if let Some(rgb16) = self.colors16.take() {
            self.cloud.colors = Some(shift_to_8bit(&rgb16, self.max_channel16 > 255));
        }
        let mut cursor = 0;
        self.cloud.sensor_origins = stations
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let points = self
                    .station_ranges
                    .get(i)
                    .cloned()
                    .flatten()
                    .unwrap_or(cursor..cursor);
                cursor = points.end;
                SensorOrigin {
                    position: s.position,
                    world_from_sensor: s.world_from_sensor,
                    points,
                }
            })
            .collect();
        self.cloud
    }
}

/// Appends a chunk's attribute, or drops the attribute when the chunk lacks it.
fn extend<T: Copy>(all: &mut Option<Vec<T>>, part: Option<&[T]>, n: usize) {
    match part {
        Some(part) if part.len() == n => {
            if let Some(all) = all.as_mut() {
                all.extend_from_slice(part);
            }
        }
        _ => *all = None,
    }
}

/// LAS colours are 16 bit by spec, but files written by 8-bit tools hold 0–255;
/// treat the whole file as 8 bit unless some channel value says otherwise.
#[cfg(test)]
fn colors_to_8bit(rgb16: &[[u16; 3]]) -> Vec<[u8; 3]> {
    shift_to_8bit(rgb16, rgb16.iter().flatten().any(|&c| c > 255))
}

fn shift_to_8bit(rgb16: &[[u16; 3]], is_16_bit: bool) -> Vec<[u8; 3]> {
    let shift = if is_16_bit { 8 } else { 0 };
    rgb16
        .iter()
        .map(|c| c.map(|v| (v >> shift) as u8))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_stay_8_bit_when_the_file_stores_8_bit_values() {
        assert_eq!(colors_to_8bit(&[[255, 0, 17]]), vec![[255, 0, 17]]);
        assert_eq!(
            colors_to_8bit(&[[65535, 256, 0], [255, 0, 0]]),
            vec![[255, 1, 0], [0, 0, 0]]
        );
    }

    #[test]
    fn an_attribute_one_chunk_lacks_is_dropped_and_stations_get_their_ranges() {
        let chunk = |n: usize, intensity: bool, station| PointChunk {
            points: vec![[0.0; 3]; n],
            intensity: intensity.then(|| vec![1.0; n]),
            station,
            ..Default::default()
        };
        let mut b = CloudBuilder::default();
        b.push(chunk(2, true, Some(0)));
        b.push(chunk(3, true, Some(0)));
        b.push(chunk(1, false, Some(2)));
        let station = Station {
            position: [0.0; 3],
            world_from_sensor: None,
        };
        let cloud = b.finish(&[station; 3]);
        assert_eq!(cloud.len(), 6);
        assert!(cloud.intensity.is_none());
        let ranges: Vec<_> = cloud
            .sensor_origins
            .iter()
            .map(|s| s.points.clone())
            .collect();
        assert_eq!(ranges, vec![0..5, 5..5, 5..6]);
    }
}
