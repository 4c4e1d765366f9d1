//! A fast grid for the segmentation's per-point floor and ceiling passes:
//! [`CellExtremes`], the lowest and highest z per coarse floor cell in dense
//! arrays instead of a `BTreeMap` probed twice per point. Each point's cell is
//! found once (in parallel) and serves both the floor's and the ceiling's
//! band. (The stray test runs on [`scan2twin_geom::cloud::filters::has_neighbours`]'
//! hash grid.)

use rayon::prelude::*;

use scan2twin_geom::cloud::voxel::floor_i64;

/// The lowest and highest z per floor cell of `cell_m`, in dense arrays over
/// the points' footprint, and every point's cell.
pub struct CellExtremes {
    /// Per point, the index of its cell.
    cell: Vec<u32>,
    low: Vec<f32>,
    high: Vec<f32>,
}

/// Cells of the dense array at most (a 2 km square at 0.5 m).
const MAX_CELLS: usize = 16 << 20;

/// Points per parallel chunk of the bounds pass.
const CHUNK: usize = 1 << 15;

impl CellExtremes {
    /// `None` when there are no points or the arrays would be too large.
    pub fn new(points: &[[f32; 3]], cell_m: f64) -> Option<CellExtremes> {
        if points.is_empty() {
            return None;
        }
        let key = |v: f32| floor_i64(v as f64 / cell_m);
        let (lo, hi) = points
            .par_chunks(CHUNK)
            .map(|chunk| {
                let (mut lo, mut hi) = ([i64::MAX; 2], [i64::MIN; 2]);
                for p in chunk {
                    for a in 0..2 {
                        let k = key(p[a]);
                        lo[a] = lo[a].min(k);
                        hi[a] = hi[a].max(k);
                    }
                }
                (lo, hi)
            })
            .reduce(
                || ([i64::MAX; 2], [i64::MIN; 2]),
                |a, b| {
                    (
                        [a.0[0].min(b.0[0]), a.0[1].min(b.0[1])],
                        [a.1[0].max(b.1[0]), a.1[1].max(b.1[1])],
                    )
                },
            );
        let nx = usize::try_from(hi[0].checked_sub(lo[0])?.checked_add(1)?).ok()?;
        let ny = usize::try_from(hi[1].checked_sub(lo[1])?.checked_add(1)?).ok()?;
        if nx.checked_mul(ny)? > MAX_CELLS {
            return None;
        }
        let index = |p: &[f32; 3]| -> u32 {
            let i = key(p[0]).saturating_sub(lo[0]);
            let j = key(p[1]).saturating_sub(lo[1]);
            ((i.clamp(0, nx as i64 - 1) as usize) * ny + j.clamp(0, ny as i64 - 1) as usize) as u32
        };
        let cell: Vec<u32> = points.par_iter().map(index).collect();
        let mut low = vec![f32::INFINITY; nx * ny];
        let mut high = vec![f32::NEG_INFINITY; nx * ny];
        for (p, &c) in points.iter().zip(&cell) {
            let c = c as usize;
            if p[2] < low[c] {
                low[c] = p[2];
            }
            if p[2] > high[c] {
                high[c] = p[2];
            }
        }
        Some(CellExtremes { cell, low, high })
    }

    /// Indices (ascending) of the points within `band_m` of their cell's lowest
    /// (or highest) z.
    pub fn band(&self, points: &[[f32; 3]], band_m: f64, lowest: bool) -> Vec<usize> {
        let extreme = if lowest { &self.low } else { &self.high };
        (0..points.len().min(self.cell.len()))
            .into_par_iter()
            .filter(|&i| (points[i][2] - extreme[self.cell[i] as usize]).abs() as f64 <= band_m)
            .collect()
    }
}
