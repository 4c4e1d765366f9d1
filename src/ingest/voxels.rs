//! The per-voxel accumulator of the streaming ingest.
//!
//! Every point a chunk brings is added to the voxel it falls in: a position
//! sum (`f64`, so the centroid is the same as [`crate::cloud::voxel::downsample`]
//! gives on the whole cloud), a count, a normal sum when the file has normals,
//! and a vote for the station that saw it (Boyer–Moore majority: the station
//! that recorded most of the voxel's points when one recorded more than half,
//! in O(1) memory per voxel). Memory is ~ 40–70 bytes per occupied voxel
//! (map entry of a packed cell key, sums, count, vote), whatever the number of points: it follows
//! the hall's surface area, not the file's size.
//!
//! Voxels are keyed by integer cell on the grid of
//! [`crate::cloud::voxel::cell_of`] (same cells, same half-voxel shift), so the
//! ingest and the in-memory downsampling agree voxel for voxel.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use crate::cloud::voxel::cell_of;
use crate::cloud::{PointCloud, SensorOrigin};
use crate::io::{PointChunk, Station};

/// No station recorded the voxel's points (a file without stations).
const NO_STATION: u16 = u16::MAX;

/// Cells are packed into one `u64` key, 21 bits per axis: ±2²⁰ cells, ±21 km
/// from the file's origin at 2 cm (readers keep offsets from an origin near
/// the data, so georeferenced files fit too). Points outside are dropped.
const AXIS_BITS: u32 = 21;
const AXIS_HALF: i64 = 1 << (AXIS_BITS - 1);

fn pack(cell: [i64; 3]) -> Option<u64> {
    let mut key = 0u64;
    for (a, c) in cell.into_iter().enumerate() {
        let shifted = c.checked_add(AXIS_HALF)?;
        if !(0..2 * AXIS_HALF).contains(&shifted) {
            return None;
        }
        key |= (shifted as u64) << (a as u32 * AXIS_BITS);
    }
    Some(key)
}

/// splitmix64's finaliser: every key bit reaches the low bits the table indexes by.
#[derive(Default)]
struct MixHasher(u64);

impl Hasher for MixHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.write_u64(self.0 ^ *b as u64);
        }
    }
    fn write_u64(&mut self, v: u64) {
        let mut z = v.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        self.0 = z ^ (z >> 31);
    }
}

type KeyMap<V> = HashMap<u64, V, BuildHasherDefault<MixHasher>>;

/// Count and station vote of one voxel (8 bytes).
#[derive(Debug, Clone, Copy)]
struct Tally {
    count: u32,
    station: u16,
    votes: u16,
}

/// Voxels filled so far, in the order first met.
#[derive(Debug)]
pub struct VoxelAccumulator {
    voxel_m: f32,
    offset_voxels: f32,
    index: KeyMap<u32>,
    sums: Vec<[f64; 3]>,
    tallies: Vec<Tally>,
    /// Normal sums; `None` once a chunk came without normals.
    normals: Option<Vec<[f32; 3]>>,
    origin: Option<[f64; 3]>,
    points: u64,
    dropped: u64,
    /// The last key and slot, since consecutive points of a scan line often share a voxel.
    last: Option<(u64, u32)>,
}

impl VoxelAccumulator {
    /// An empty accumulator on a grid of `voxel_m` shifted by `offset_voxels`.
    pub fn new(voxel_m: f32, offset_voxels: f32) -> VoxelAccumulator {
        VoxelAccumulator {
            voxel_m,
            offset_voxels,
            index: KeyMap::default(),
            sums: Vec::new(),
            tallies: Vec::new(),
            normals: None,
            origin: None,
            points: 0,
            dropped: 0,
            last: None,
        }
    }

    /// Points added (finite ones; non-finite are counted in [`Self::dropped`]).
    pub fn points(&self) -> u64 {
        self.points
    }

    /// Non-finite points (or points outside the grid's range) left out.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Occupied voxels.
    pub fn voxels(&self) -> usize {
        self.sums.len()
    }

    /// Adds one chunk. Its `origin` must be the file's (the same for every chunk,
    /// as [`PointChunk::origin`] promises); a chunk with another origin is
    /// re-expressed relative to the first one's.
    pub fn add(&mut self, chunk: &PointChunk) {
        if chunk.points.is_empty() {
            return;
        }
        let origin = *self.origin.get_or_insert(chunk.origin);
        let shift = [0, 1, 2].map(|k| (chunk.origin[k] - origin[k]) as f32);
        let shifted = shift != [0.0; 3];
        let station = chunk
            .station
            .and_then(|s| u16::try_from(s).ok())
            .filter(|&s| s != NO_STATION)
            .unwrap_or(NO_STATION);
        let first = self.sums.is_empty() && self.points == 0;
        match (&chunk.normals, first) {
            (Some(_), true) => self.normals = Some(Vec::new()),
            (None, _) => self.normals = None,
            _ => {}
        }
        let normals = chunk
            .normals
            .as_deref()
            .filter(|n| n.len() == chunk.points.len());
        if normals.is_none() {
            self.normals = None;
        }
        for (i, p) in chunk.points.iter().enumerate() {
            let p = if shifted {
                [p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]]
            } else {
                *p
            };
            if !p.iter().all(|c| c.is_finite()) {
                self.dropped += 1;
                continue;
            }
            let Some(key) = pack(cell_of(&p, self.voxel_m, self.offset_voxels)) else {
                self.dropped += 1;
                continue;
            };
            let slot = match self.last {
                Some((k, s)) if k == key => s as usize,
                _ => {
                    let next = self.sums.len();
                    let Ok(next32) = u32::try_from(next) else {
                        self.dropped += 1;
                        continue;
                    };
                    let s = *self.index.entry(key).or_insert(next32);
                    if s as usize == next {
                        self.sums.push([0.0; 3]);
                        self.tallies.push(Tally {
                            count: 0,
                            station,
                            votes: 0,
                        });
                        if let Some(n) = self.normals.as_mut() {
                            n.push([0.0; 3]);
                        }
                    }
                    self.last = Some((key, s));
                    s as usize
                }
            };
            let sum = &mut self.sums[slot];
            for a in 0..3 {
                sum[a] += p[a] as f64;
            }
            let t = &mut self.tallies[slot];
            if let (Some(all), Some(n)) = (self.normals.as_mut(), normals) {
                let acc = &mut all[slot];
                let dot = acc[0] * n[i][0] + acc[1] * n[i][1] + acc[2] * n[i][2];
                let s = if t.count > 0 && dot < 0.0 { -1.0 } else { 1.0 };
                for a in 0..3 {
                    acc[a] += s * n[i][a];
                }
            }
            t.count = t.count.saturating_add(1);
            if t.station == station {
                t.votes = t.votes.saturating_add(1);
            } else if t.votes == 0 {
                t.station = station;
                t.votes = 1;
            } else {
                t.votes -= 1;
            }
            self.points += 1;
        }
    }

    /// The downsampled cloud: one point per voxel at its centroid, grouped by
    /// the station that saw it (station order, first-met order within one), so
    /// every station's [`SensorOrigin::points`] is one range as tracking's ray
    /// tests expect; voxels of no station come last. Returns the cloud and
    /// each output point's count of input points.
    pub fn finish(self, stations: &[Station]) -> (PointCloud, Vec<u32>) {
        let n = self.sums.len();
        let has_stations = !stations.is_empty();
        // Dropped voxels (count 0) go to a last bucket that is not output.
        let station_of = |i: usize| {
            let s = self.tallies[i].station;
            if self.tallies[i].count == 0 {
                stations.len() + 1
            } else if has_stations && (s as usize) < stations.len() {
                s as usize
            } else {
                stations.len()
            }
        };
        // Stable counting sort by station.
        let mut starts = vec![0usize; stations.len() + 3];
        for i in 0..n {
            starts[station_of(i) + 1] += 1;
        }
        for k in 1..starts.len() {
            starts[k] += starts[k - 1];
        }
        let bounds = starts.clone();
        let mut order = vec![0u32; n];
        for i in 0..n {
            let s = station_of(i);
            order[starts[s]] = i as u32;
            starts[s] += 1;
        }
        order.truncate(bounds[stations.len() + 1]);
        let points = order
            .iter()
            .map(|&i| {
                let (s, c) = (&self.sums[i as usize], self.tallies[i as usize].count);
                s.map(|v| (v / c as f64) as f32)
            })
            .collect();
        let counts = order
            .iter()
            .map(|&i| self.tallies[i as usize].count)
            .collect();
        let normals = self
            .normals
            .map(|all| order.iter().map(|&i| normalized(all[i as usize])).collect());
        let sensor_origins = stations
            .iter()
            .enumerate()
            .map(|(k, s)| SensorOrigin {
                position: s.position,
                world_from_sensor: s.world_from_sensor,
                points: bounds[k]..bounds[k + 1],
            })
            .collect();
        let cloud = PointCloud {
            origin: self.origin.unwrap_or([0.0; 3]),
            points,
            normals,
            colors: None,
            intensity: None,
            sensor_origins,
        };
        (cloud, counts)
    }
}

impl VoxelAccumulator {
    /// Drops the lone returns hanging in the air near a dense station: voxels
    /// of one point within `near_m` of the station that saw them, when that
    /// station's voxels between `near_m` and twice that hold a median of at
    /// least `min_median` points (so the scanner samples any surface nearer
    /// still more often per voxel, and a voxel of one point there is dust or a
    /// mixed pixel, not a surface; the shell is measured, not the near field
    /// itself, because a levelled scanner sees hardly any surface within 2 m).
    /// Strays thin out as 1/r² from the scanner, so at 10 M points per station
    /// they crowd near it into clusters the segmentation takes for objects;
    /// sparse scans (medians of 1–3) are left alone. Returns the voxels dropped.
    pub fn drop_near_strays(
        &mut self,
        stations: &[Station],
        near_m: f64,
        min_median: u32,
    ) -> usize {
        if !(near_m > 0.0) || stations.is_empty() {
            return 0;
        }
        let origin = self.origin.unwrap_or([0.0; 3]);
        let local: Vec<[f64; 3]> = stations
            .iter()
            .map(|s| std::array::from_fn(|k| s.position[k] - origin[k]))
            .collect();
        // The voxel's station and squared distance to it.
        let reach = |i: usize| -> Option<(usize, f64)> {
            let t = self.tallies[i];
            let s = t.station as usize;
            let o = local.get(s)?;
            let c = self.sums[i].map(|v| v / t.count.max(1) as f64);
            Some((s, (0..3).map(|k| (c[k] - o[k]).powi(2)).sum()))
        };
        let near = |i: usize| reach(i).filter(|r| r.1 <= near_m * near_m).map(|r| r.0);
        let mut counts: Vec<Vec<u32>> = vec![Vec::new(); stations.len()];
        for i in 0..self.sums.len() {
            if let Some((s, d2)) = reach(i) {
                if d2 > near_m * near_m && d2 <= 4.0 * near_m * near_m {
                    counts[s].push(self.tallies[i].count);
                }
            }
        }
        let dense: Vec<bool> = counts
            .iter_mut()
            .map(|c| {
                if c.len() < 100 {
                    return false;
                }
                let mid = c.len() / 2;
                *c.select_nth_unstable(mid).1 >= min_median
            })
            .collect();
        let drop: Vec<usize> = (0..self.sums.len())
            .filter(|&i| self.tallies[i].count == 1 && near(i).is_some_and(|s| dense[s]))
            .collect();
        for &i in &drop {
            self.tallies[i].count = 0;
        }
        drop.len()
    }
}

fn normalized(v: [f32; 3]) -> [f32; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if n > 0.0 && n.is_finite() {
        v.map(|c| c / n)
    } else {
        [0.0, 0.0, 1.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chunk(points: Vec<[f32; 3]>, station: Option<usize>) -> PointChunk {
        PointChunk {
            points,
            station,
            ..Default::default()
        }
    }

    #[test]
    fn the_majority_station_keeps_the_voxel_and_stations_get_one_range_each() {
        let mut acc = VoxelAccumulator::new(0.1, 0.5);
        acc.add(&chunk(vec![[0.01, 0.0, 0.0], [1.0, 0.0, 0.0]], Some(0)));
        acc.add(&chunk(
            vec![[0.02, 0.0, 0.0], [0.03, 0.0, 0.0], [2.0, 0.0, 0.0]],
            Some(1),
        ));
        let station = Station {
            position: [0.0; 3],
            world_from_sensor: None,
        };
        let (cloud, counts) = acc.finish(&[station; 2]);
        assert_eq!(cloud.len(), 3);
        // Voxel at 0.02 (3 points, 2 from station 1) belongs to station 1.
        assert_eq!(cloud.sensor_origins[0].points, 0..1);
        assert_eq!(cloud.sensor_origins[1].points, 1..3);
        assert_eq!(counts, vec![1, 3, 1]);
        assert!((cloud.points[1][0] - 0.02).abs() < 1e-6);
    }

    #[test]
    fn lone_returns_near_a_dense_station_are_dropped_and_sparse_ones_kept() {
        let station = Station {
            position: [0.0; 3],
            world_from_sensor: None,
        };
        let wall = |per_voxel: usize| -> Vec<[f32; 3]> {
            // A wall 3 m away: 20 × 20 voxels of 5 cm, `per_voxel` points each.
            (0..400 * per_voxel)
                .map(|i| {
                    let v = i / per_voxel;
                    [3.0, (v % 20) as f32 * 0.05, (v / 20) as f32 * 0.05]
                })
                .collect()
        };
        for (per_voxel, kept) in [(10, 400), (2, 401)] {
            let mut acc = VoxelAccumulator::new(0.05, 0.5);
            let mut pts = wall(per_voxel);
            pts.push([0.5, -0.5, 0.3]); // dust in the air
            acc.add(&chunk(pts, Some(0)));
            let dropped = acc.drop_near_strays(&[station], 2.0, 8);
            let (cloud, _) = acc.finish(&[station]);
            assert_eq!(cloud.len(), kept, "{per_voxel} points per voxel");
            assert_eq!(dropped, 401 - kept);
            assert_eq!(cloud.sensor_origins[0].points, 0..kept);
        }
    }
}
