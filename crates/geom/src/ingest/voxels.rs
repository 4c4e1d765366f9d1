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

use rayon::prelude::*;

use super::shard::{pack, shard_of, Shard, Tally, NO_STATION};
use crate::cloud::voxel::{cell_of, normalized};
use crate::cloud::{PointCloud, SensorOrigin};
use crate::io::{PointChunk, Station};

/// Voxels filled so far. While chunks arrive they live in shards (by key),
/// filled in parallel; [`Self::finish`] and [`Self::drop_near_strays`] first
/// merge them into one list in the order voxels were first met, so the result
/// does not depend on the number of shards (nor on threads).
#[derive(Debug)]
pub struct VoxelAccumulator {
    voxel_m: f32,
    offset_voxels: f32,
    shards: Vec<Shard>,
    /// The merged voxels (filled by `flatten`).
    sums: Vec<[f64; 3]>,
    tallies: Vec<Tally>,
    /// Normal sums; `None` once a chunk came without normals.
    normals: Option<Vec<[f32; 3]>>,
    /// Whether every chunk so far had normals (`None` before the first chunk).
    with_normals: Option<bool>,
    flattened: bool,
    origin: Option<[f64; 3]>,
    points: u64,
    dropped: u64,
}

impl VoxelAccumulator {
    /// An empty accumulator on a grid of `voxel_m` shifted by `offset_voxels`.
    pub fn new(voxel_m: f32, offset_voxels: f32) -> VoxelAccumulator {
        Self::with_shards(voxel_m, offset_voxels, rayon::current_num_threads())
    }

    /// [`Self::new`] with `shards` shards (1–8): the same result for any number.
    pub fn with_shards(voxel_m: f32, offset_voxels: f32, shards: usize) -> VoxelAccumulator {
        VoxelAccumulator {
            voxel_m,
            offset_voxels,
            shards: (0..shards.clamp(1, 8)).map(|_| Shard::default()).collect(),
            sums: Vec::new(),
            tallies: Vec::new(),
            normals: None,
            with_normals: None,
            flattened: false,
            origin: None,
            points: 0,
            dropped: 0,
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
        self.sums.len() + self.shards.iter().map(Shard::len).sum::<usize>()
    }

    /// Adds one chunk. Its `origin` must be the file's (the same for every chunk,
    /// as [`PointChunk::origin`] promises); a chunk with another origin is
    /// re-expressed relative to the first one's.
    pub fn add(&mut self, chunk: &PointChunk) {
        if chunk.points.is_empty() {
            return;
        }
        debug_assert!(!self.flattened, "chunks added after the voxels were merged");
        let origin = *self.origin.get_or_insert(chunk.origin);
        let shift = [0, 1, 2].map(|k| (chunk.origin[k] - origin[k]) as f32);
        let shifted = shift != [0.0; 3];
        let station = chunk
            .station
            .and_then(|s| u16::try_from(s).ok())
            .filter(|&s| s != NO_STATION)
            .unwrap_or(NO_STATION);
        let normals = chunk
            .normals
            .as_deref()
            .filter(|n| n.len() == chunk.points.len());
        let with_normals = self.with_normals.unwrap_or(true) && normals.is_some();
        self.with_normals = Some(with_normals);
        let normals = normals.filter(|_| with_normals);
        let (voxel_m, offset) = (self.voxel_m, self.offset_voxels);
        let shards = self.shards.len();
        // Keys (u64::MAX: dropped) and shards, in parallel; then every shard
        // walks the chunk in order, taking its own points.
        let keys: Vec<(u64, u8)> = chunk
            .points
            .par_iter()
            .map(|p| {
                let p = if shifted {
                    [p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]]
                } else {
                    *p
                };
                if !p.iter().all(|c| c.is_finite()) {
                    return (u64::MAX, u8::MAX);
                }
                match pack(cell_of(&p, voxel_m, offset)) {
                    Some(k) => (k, shard_of(k, shards)),
                    None => (u64::MAX, u8::MAX),
                }
            })
            .collect();
        let dropped = keys.iter().filter(|k| k.0 == u64::MAX).count() as u64;
        let base = self.points + self.dropped;
        self.shards
            .par_iter_mut()
            .enumerate()
            .for_each(|(s, shard)| {
                shard.add(s as u8, &keys, &chunk.points, shift, normals, station, base)
            });
        self.dropped += dropped;
        self.points += chunk.points.len() as u64 - dropped;
    }

    /// Merges the shards into one list in first-met order (once).
    fn flatten(&mut self) {
        if self.flattened {
            return;
        }
        self.flattened = true;
        let mut shards = std::mem::take(&mut self.shards);
        for s in &mut shards {
            s.drop_index();
        }
        let n: usize = shards.iter().map(Shard::len).sum();
        let with_normals = self.with_normals.unwrap_or(false);
        self.sums = Vec::with_capacity(n);
        self.tallies = Vec::with_capacity(n);
        self.normals = with_normals.then(|| Vec::with_capacity(n));
        let mut next = vec![0usize; shards.len()];
        for _ in 0..n {
            // The shard whose next voxel was met first (first points are unique).
            let Some((k, _)) = shards
                .iter()
                .enumerate()
                .filter_map(|(k, s)| s.first.get(next[k]).map(|&f| (k, f)))
                .min_by_key(|&(_, f)| f)
            else {
                break;
            };
            let i = next[k];
            next[k] += 1;
            let s = &shards[k];
            self.sums.push(s.sums[i]);
            self.tallies.push(s.tallies[i]);
            if let (Some(all), Some(sn)) = (self.normals.as_mut(), s.normals.as_ref()) {
                all.push(sn.get(i).copied().unwrap_or([0.0; 3]));
            }
        }
    }

    /// The downsampled cloud: one point per voxel at its centroid, grouped by
    /// the station that saw it (station order, first-met order within one), so
    /// every station's [`SensorOrigin::points`] is one range as tracking's ray
    /// tests expect; voxels of no station come last. Returns the cloud and
    /// each output point's count of input points.
    pub fn finish(mut self, stations: &[Station]) -> (PointCloud, Vec<u32>) {
        self.flatten();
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
        self.flatten();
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
    fn the_result_does_not_depend_on_the_number_of_shards() {
        let mut rng = crate::rng::Rng::new(11);
        let chunks: Vec<PointChunk> = (0..5)
            .map(|c| PointChunk {
                points: (0..3000)
                    .map(|_| [0, 1, 2].map(|_| rng.range(0.0, 1.0) as f32))
                    .collect(),
                normals: Some(vec![[0.0, 0.0, 1.0]; 3000]),
                station: Some(c % 2),
                ..Default::default()
            })
            .collect();
        let station = Station {
            position: [0.5; 3],
            world_from_sensor: None,
        };
        let run = |shards| {
            let mut acc = VoxelAccumulator::with_shards(0.05, 0.5, shards);
            chunks.iter().for_each(|c| acc.add(c));
            acc.finish(&[station; 2])
        };
        let one = run(1);
        assert!(one.0.normals.is_some());
        for shards in [2, 3, 8] {
            assert_eq!(run(shards), one, "{shards} shards");
        }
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
