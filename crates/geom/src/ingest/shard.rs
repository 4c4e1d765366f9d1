//! One shard of the voxel accumulator: the voxels whose keys fall to it, in
//! the order it met them, each with the sequence number of its first point
//! (so the shards can be merged back into the order of one sequential pass).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// No station recorded the voxel's points (a file without stations).
pub(super) const NO_STATION: u16 = u16::MAX;

/// Cells are packed into one `u64` key, 21 bits per axis: ±2²⁰ cells, ±21 km
/// from the file's origin at 2 cm (readers keep offsets from an origin near
/// the data, so georeferenced files fit too). Points outside are dropped.
const AXIS_BITS: u32 = 21;
const AXIS_HALF: i64 = 1 << (AXIS_BITS - 1);

pub(super) fn pack(cell: [i64; 3]) -> Option<u64> {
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
pub(super) struct Tally {
    pub count: u32,
    pub station: u16,
    pub votes: u16,
}

/// The shard of a packed key (high bits of another mix than the map's, so a
/// shard's keys still spread over all of its table's buckets).
pub(super) fn shard_of(key: u64, shards: usize) -> u8 {
    ((key.wrapping_mul(0xd6e8_feb8_6659_fd93) >> 40) % shards.max(1) as u64) as u8
}

/// The voxels of one shard.
#[derive(Debug, Default)]
pub(super) struct Shard {
    index: KeyMap<u32>,
    pub sums: Vec<[f64; 3]>,
    pub tallies: Vec<Tally>,
    pub normals: Option<Vec<[f32; 3]>>,
    /// Per voxel, the sequence number (in the whole file) of its first point.
    pub first: Vec<u64>,
    /// The last key and slot, since consecutive points of a scan line often share a voxel.
    last: Option<(u64, u32)>,
}

impl Shard {
    pub fn len(&self) -> usize {
        self.sums.len()
    }

    /// Frees the key map once no more points come.
    pub fn drop_index(&mut self) {
        self.index = KeyMap::default();
    }

    /// Adds the points of a chunk whose shard is `me`, in order. `keys` holds
    /// per point its packed key and shard (`u64::MAX`: dropped); `base` is the
    /// sequence number of the chunk's first point.
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &mut self,
        me: u8,
        keys: &[(u64, u8)],
        points: &[[f32; 3]],
        shift: [f32; 3],
        normals: Option<&[[f32; 3]]>,
        station: u16,
        base: u64,
    ) {
        if let Some(n) = self.normals.as_mut().filter(|_| normals.is_some()) {
            n.resize(self.sums.len(), [0.0; 3]);
        } else if normals.is_some() && self.normals.is_none() {
            self.normals = Some(vec![[0.0; 3]; self.sums.len()]);
        }
        for (i, &(key, shard)) in keys.iter().enumerate() {
            if shard != me || key == u64::MAX {
                continue;
            }
            let slot = match self.last {
                Some((k, s)) if k == key => s as usize,
                _ => {
                    let next = self.sums.len();
                    let Ok(next32) = u32::try_from(next) else {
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
                        self.first.push(base + i as u64);
                        if let (Some(all), Some(_)) = (self.normals.as_mut(), normals) {
                            all.push([0.0; 3]);
                        }
                    }
                    self.last = Some((key, s));
                    s as usize
                }
            };
            let p = points[i];
            let sum = &mut self.sums[slot];
            for a in 0..3 {
                sum[a] += (p[a] + shift[a]) as f64;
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
        }
    }
}
