//! Fast grids for the segmentation's per-point passes (speed only: the same
//! answers as the straightforward versions they replace, which the tests
//! compare against).
//!
//! * [`has_neighbours`]: stray test on a hash grid of radius-sized cells (27
//!   cells, early exit) instead of a KD-tree's k-nearest-within query;
//! * [`CellExtremes`]: lowest or highest z per coarse floor cell in a dense
//!   array instead of a `BTreeMap` probed twice per point.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use rayon::prelude::*;

/// Per point: at least `min_neighbours` other points within `radius_m`
/// (distance ≤ radius, squared in `f32` as the KD-tree measures it).
pub fn has_neighbours(points: &[[f32; 3]], radius_m: f32, min_neighbours: usize) -> Vec<bool> {
    if points.is_empty() {
        return Vec::new();
    }
    if !(radius_m > 0.0 && radius_m.is_finite()) {
        return crate::cloud::filters::has_neighbours(points, radius_m, min_neighbours);
    }
    let inv = 1.0 / radius_m as f64;
    let cell = |p: &[f32; 3]| -> [i64; 3] { [0, 1, 2].map(|a| (p[a] as f64 * inv).floor() as i64) };
    let mut order: Vec<(u64, u32)> = points
        .par_iter()
        .enumerate()
        .map(|(i, p)| (pack(cell(p)), i as u32))
        .collect();
    order.par_sort_unstable();
    let mut ranges: HashMap<u64, (u32, u32), BuildHasherDefault<Mix>> = HashMap::default();
    let mut start = 0usize;
    while start < order.len() {
        let key = order[start].0;
        let mut end = start + 1;
        while end < order.len() && order[end].0 == key {
            end += 1;
        }
        ranges.insert(key, (start as u32, end as u32));
        start = end;
    }
    let r2 = radius_m * radius_m;
    points
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            if min_neighbours == 0 {
                return true;
            }
            let c = cell(p);
            let mut found = 0usize;
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let Some(&(s, e)) = ranges.get(&pack([c[0] + dx, c[1] + dy, c[2] + dz]))
                        else {
                            continue;
                        };
                        for &(_, j) in &order[s as usize..e as usize] {
                            if j as usize == i {
                                continue;
                            }
                            let q = &points[j as usize];
                            let d = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
                            if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= r2 {
                                found += 1;
                                if found >= min_neighbours {
                                    return true;
                                }
                            }
                        }
                    }
                }
            }
            false
        })
        .collect()
}

/// A cell key packed into 64 bits (wrapping: distinct cells far apart may share
/// a key, which only costs a few extra distance tests, never a wrong answer).
fn pack(c: [i64; 3]) -> u64 {
    let m = (1u64 << 21) - 1;
    (c[0] as u64 & m) | ((c[1] as u64 & m) << 21) | ((c[2] as u64 & m) << 42)
}

#[derive(Default)]
struct Mix(u64);

impl Hasher for Mix {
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

/// The lowest (or highest) z per floor cell of `cell_m`, in a dense array
/// over the points' footprint; `None` when that array would be too large.
pub struct CellExtremes {
    i0: i64,
    j0: i64,
    nx: usize,
    ny: usize,
    cell_m: f64,
    z: Vec<f32>,
}

/// Cells of the dense array at most (a 2 km square at 0.5 m).
const MAX_CELLS: usize = 16 << 20;

impl CellExtremes {
    pub fn new(points: &[[f32; 3]], cell_m: f64, lowest: bool) -> Option<CellExtremes> {
        let key = |v: f32| (v as f64 / cell_m).floor() as i64;
        let (mut lo, mut hi) = ([i64::MAX; 2], [i64::MIN; 2]);
        for p in points {
            for a in 0..2 {
                let k = key(p[a]);
                lo[a] = lo[a].min(k);
                hi[a] = hi[a].max(k);
            }
        }
        if points.is_empty() {
            return None;
        }
        let nx = usize::try_from(hi[0].checked_sub(lo[0])?.checked_add(1)?).ok()?;
        let ny = usize::try_from(hi[1].checked_sub(lo[1])?.checked_add(1)?).ok()?;
        if nx.checked_mul(ny)? > MAX_CELLS {
            return None;
        }
        let init = if lowest {
            f32::INFINITY
        } else {
            f32::NEG_INFINITY
        };
        let mut grid = CellExtremes {
            i0: lo[0],
            j0: lo[1],
            nx,
            ny,
            cell_m,
            z: vec![init; nx * ny],
        };
        for p in points {
            let c = grid.index(p);
            let e = &mut grid.z[c];
            if (lowest && p[2] < *e) || (!lowest && p[2] > *e) {
                *e = p[2];
            }
        }
        Some(grid)
    }

    fn index(&self, p: &[f32; 3]) -> usize {
        let i = (p[0] as f64 / self.cell_m).floor() as i64 - self.i0;
        let j = (p[1] as f64 / self.cell_m).floor() as i64 - self.j0;
        (i.clamp(0, self.nx as i64 - 1) as usize) * self.ny
            + j.clamp(0, self.ny as i64 - 1) as usize
    }

    /// The extreme z of `p`'s cell.
    pub fn at(&self, p: &[f32; 3]) -> f32 {
        self.z[self.index(p)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn the_grid_finds_the_neighbours_the_kd_tree_finds() {
        let mut rng = Rng::new(5);
        let pts: Vec<[f32; 3]> = (0..20_000)
            .map(|i| {
                if i % 10 == 0 {
                    [
                        rng.range(-5.0, 5.0) as f32,
                        rng.range(-5.0, 5.0) as f32,
                        rng.range(0.0, 3.0) as f32,
                    ]
                } else {
                    [
                        (1.0 + 0.3 * rng.gaussian()) as f32,
                        (-2.0 + 0.3 * rng.gaussian()) as f32,
                        (1.0 + 0.3 * rng.gaussian()) as f32,
                    ]
                }
            })
            .collect();
        for (r, k) in [(0.15, 2), (0.05, 1), (0.3, 5)] {
            assert_eq!(
                has_neighbours(&pts, r, k),
                crate::cloud::filters::has_neighbours(&pts, r, k),
                "radius {r}, {k} neighbours"
            );
        }
    }
}
