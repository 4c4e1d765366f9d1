//! Streaming ingest: a scan file of any size to the downsampled cloud the
//! pipeline works on, in memory that follows the hall's surface, not the file.
//!
//! [`ingest`] reads the file through [`crate::io::read_chunks`] (LAS/LAZ, E57
//! and binary PLY decode chunk by chunk; the other formats are small) and adds
//! every chunk to a [`VoxelAccumulator`]: one point per occupied voxel at the
//! centroid of its points, with the count, averaged normals when the file has
//! them and the station that recorded most of them. The full-resolution file
//! is never held in memory.
//!
//! Resolution ([`IngestParams::voxel_m`], config `[ingest] voxel_m`, default
//! 2 cm): what the later steps need and no finer. Registration's score is set
//! for machines prepared at a 2 cm fine voxel (`[register.schedule]
//! score_voxel_m`); its finest level is 2 cm for machines of ≥ 4 m diagonal
//! (1 cm for smaller ones, and terrestrial scans are rarely denser than 1–3 cm
//! beyond a few metres from a station anyway); site alignment works at 3 and
//! 5 cm, segmentation's finest cell is 5 cm, tracking uses registration's
//! levels. Tracking's ray tests ([`scan2twin_engine::track::visibility`]) build range
//! images per station from the points of that station: each voxel keeps the
//! station that saw most of it, and the output cloud is grouped by station so
//! every [`crate::cloud::SensorOrigin`] keeps one index range. `voxel_m = 0`
//! turns the ingest off (the whole file at full resolution, as before).

mod progress;
mod shard;
mod voxels;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::cloud::PointCloud;
use crate::io::{self, PointChunk, Station};
use progress::Reporter;
pub use progress::{ProgressObserver, ReadProgress};
pub use voxels::VoxelAccumulator;

/// `[ingest]`: how scans are read, with defaults for factory halls.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IngestParams {
    /// Voxel edge of the downsampled cloud (m); 0 reads the file whole at full
    /// resolution. Default 0.02 (module doc: registration's 2 cm fine level).
    pub voxel_m: f64,
    /// Shift of the voxel grid in voxels, as [`crate::cloud::voxel::VoxelParams`]. Default 0.5.
    pub grid_offset_voxels: f64,
    /// Points per chunk handed from the reader (0: the reader's default, 65 536).
    pub chunk_points: usize,
    /// Lone returns within this of their station are dropped when that station
    /// samples its near field densely (see [`VoxelAccumulator::drop_near_strays`]);
    /// 0 keeps them. Default 2.
    pub near_stray_m: f64,
    /// … dense: a median of at least this many points per voxel between
    /// `near_stray_m` and twice that from the station. Default 8.
    pub near_stray_min_median: u32,
}

impl Default for IngestParams {
    fn default() -> Self {
        IngestParams {
            voxel_m: 0.02,
            grid_offset_voxels: 0.5,
            chunk_points: 0,
            near_stray_m: 2.0,
            near_stray_min_median: 8,
        }
    }
}

impl IngestParams {
    fn downsamples(&self) -> bool {
        self.voxel_m > 0.0 && self.voxel_m.is_finite()
    }
}

/// A scan as the pipeline gets it.
#[derive(Debug, Clone, Default)]
pub struct Ingested {
    /// The downsampled cloud (the full one when the ingest is off).
    pub cloud: PointCloud,
    /// Per point of `cloud`, how many of the file's points it stands for.
    pub counts: Vec<u32>,
    /// Finite points the file held (what `layout.scan.points` states).
    pub points_read: u64,
    /// As [`io::ChunkedFile::format`].
    pub format: String,
    /// Records the file declares (finite or not).
    pub records: u64,
}

/// Reads `path` to the downsampled cloud, telling `observer` (and tracing, per
/// 10 %) how far it has come. Errors name the file, as every reader's do.
pub fn ingest(
    path: &Path,
    params: &IngestParams,
    observer: Option<&ProgressObserver>,
) -> io::Result<Ingested> {
    let expected = io::chunks::expected_points(path);
    let mut reporter = Reporter::new(path, expected, observer);
    if !params.downsamples() {
        let file = io::read_cloud(path)?;
        let n = file.cloud.len() as u64;
        reporter.done(n, n);
        return Ok(Ingested {
            counts: vec![1; file.cloud.len()],
            points_read: n,
            format: file.format,
            records: file.records,
            cloud: file.cloud,
        });
    }
    let mut acc = VoxelAccumulator::new(params.voxel_m as f32, params.grid_offset_voxels as f32);
    let info = io::read_chunks(path, params.chunk_points, &mut |chunk| {
        acc.add(&chunk);
        reporter.chunk(acc.points() + acc.dropped(), acc.voxels() as u64);
        Ok(())
    })?;
    let points_read = acc.points();
    reporter.done(points_read, acc.voxels() as u64);
    let strays = acc.drop_near_strays(
        &info.stations,
        params.near_stray_m,
        params.near_stray_min_median,
    );
    tracing::debug!(
        file = %path.display(),
        points_read,
        voxels = acc.voxels(),
        voxel_m = params.voxel_m,
        near_strays = strays,
        "scan downsampled"
    );
    let (cloud, counts) = acc.finish(&info.stations);
    Ok(Ingested {
        cloud,
        counts,
        points_read,
        format: info.format,
        records: info.records,
    })
}

/// The same downsampling of a cloud already in memory (simulated scans in
/// benchmarks and tests): the cloud is fed to the accumulator station by
/// station, in chunks, exactly as a file would be.
pub fn ingest_cloud(cloud: &PointCloud, params: &IngestParams) -> Ingested {
    if !params.downsamples() {
        return Ingested {
            counts: vec![1; cloud.len()],
            points_read: cloud.len() as u64,
            format: "memory".into(),
            records: cloud.len() as u64,
            cloud: cloud.clone(),
        };
    }
    let chunk_points = if params.chunk_points == 0 {
        io::chunks::DEFAULT_CHUNK_POINTS
    } else {
        params.chunk_points
    };
    let mut acc = VoxelAccumulator::new(params.voxel_m as f32, params.grid_offset_voxels as f32);
    let mut start = 0;
    while start < cloud.len() {
        let station = cloud
            .sensor_origins
            .iter()
            .position(|s| s.points.contains(&start));
        let station_end = station.map_or(cloud.len(), |s| cloud.sensor_origins[s].points.end);
        let next_start = cloud
            .sensor_origins
            .iter()
            .map(|s| s.points.start)
            .filter(|&f| f > start)
            .min()
            .unwrap_or(cloud.len());
        let end = (start + chunk_points)
            .min(station_end)
            .min(next_start)
            .min(cloud.len());
        let range = start..end;
        acc.add(&PointChunk {
            origin: cloud.origin,
            points: cloud.points[range.clone()].to_vec(),
            normals: cloud.normals.as_ref().map(|n| n[range].to_vec()),
            station,
            ..Default::default()
        });
        start = end;
    }
    let points_read = acc.points();
    let stations: Vec<Station> = cloud
        .sensor_origins
        .iter()
        .map(|s| Station {
            position: s.position,
            world_from_sensor: s.world_from_sensor,
        })
        .collect();
    acc.drop_near_strays(&stations, params.near_stray_m, params.near_stray_min_median);
    let (out, counts) = acc.finish(&stations);
    Ingested {
        cloud: out,
        counts,
        points_read,
        format: "memory".into(),
        records: cloud.len() as u64,
    }
}
