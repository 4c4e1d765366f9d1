//! The footprint grid of the object points: which fine cells hold object
//! points, which saw the floor, and the connected components of the occupied
//! cells — the candidate parts of facilities that [`super::merging`] joins.

use rayon::prelude::*;

use super::clusters::{cell_boxes, components, CellBox, Grid};
use super::SegmentParams;

/// The object points on the fine grid and its connected components.
pub(super) struct Footprint {
    pub(super) grid: Grid,
    /// Per object point (in the order given), its cell.
    pub(super) cell_of: Vec<usize>,
    /// Per cell: floor points lie in it or within the floor's spacing of it.
    pub(super) floor_seen: Vec<bool>,
    /// Per cell, its component (0: empty), and the number of components.
    pub(super) cell_label: Vec<u32>,
    pub(super) count: u32,
    /// Per component (index 0 unused), its cells' box.
    pub(super) boxes: Vec<Option<CellBox>>,
}

impl Footprint {
    /// The grid over `object` (point indices into `pts`, not empty), with the
    /// floor seen from `floor_pts`; `laps` times the grid, then the components.
    pub(super) fn new(
        pts: &[[f32; 3]],
        object: &[usize],
        floor_pts: &[usize],
        params: &SegmentParams,
        laps: &super::Laps,
    ) -> Footprint {
        let grid = grid_over(pts, object, params);
        let mut occupied = vec![false; grid.nx * grid.ny];
        let cell_of: Vec<usize> = object
            .par_iter()
            .map(|&i| grid.index(pts[i][0] as f64, pts[i][1] as f64).unwrap_or(0))
            .collect();
        for &c in &cell_of {
            occupied[c] = true;
        }
        let floor_seen = floor_seen(pts, floor_pts, &grid, params.floor_seen_spread_cells);
        laps.lap("columns and grid");
        let (cell_label, count) = components(&occupied, &grid);
        let boxes = cell_boxes(&cell_label, count, &grid);
        Footprint {
            grid,
            cell_of,
            floor_seen,
            cell_label,
            count,
            boxes,
        }
    }
}

/// The fine grid over the object points' footprint, padded by a merge gap and
/// a cell; very large scans get a coarser grid rather than an unbounded allocation.
fn grid_over(pts: &[[f32; 3]], object: &[usize], params: &SegmentParams) -> Grid {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for &i in object {
        for k in 0..2 {
            lo[k] = lo[k].min(pts[i][k] as f64);
            hi[k] = hi[k].max(pts[i][k] as f64);
        }
    }
    let pad = params.merge_gap_m + params.cell_m;
    let (lo, hi) = ([lo[0] - pad, lo[1] - pad], [hi[0] + pad, hi[1] + pad]);
    let area_cells = (hi[0] - lo[0]) * (hi[1] - lo[1]) / (params.cell_m * params.cell_m);
    let max_cells = params.max_footprint_cells as f64;
    let cell_m = if area_cells > max_cells {
        params.cell_m * (area_cells / max_cells).sqrt()
    } else {
        params.cell_m
    };
    Grid::new(lo, hi, cell_m)
}

/// Floor seen: cells with floor points, dilated by `spread` cells (the floor's
/// point spacing). Cells holding floor points first, then one dilation of
/// those cells: the same cells as dilating around every floor point, far fewer writes.
fn floor_seen(pts: &[[f32; 3]], floor_pts: &[usize], grid: &Grid, spread: usize) -> Vec<bool> {
    let cells = grid.nx * grid.ny;
    let mut has_floor = vec![false; cells];
    for &i in floor_pts {
        if let Some(c) = grid.index(pts[i][0] as f64, pts[i][1] as f64) {
            has_floor[c] = true;
        }
    }
    let mut floor_seen = vec![false; cells];
    let spread = spread as i64;
    for (c, _) in has_floor.iter().enumerate().filter(|(_, &f)| f) {
        let (ci, cj) = ((c % grid.nx) as i64, (c / grid.nx) as i64);
        for dj in -spread..=spread {
            for di in -spread..=spread {
                let (a, b) = (ci + di, cj + dj);
                if a >= 0 && b >= 0 && a < grid.nx as i64 && b < grid.ny as i64 {
                    floor_seen[b as usize * grid.nx + a as usize] = true;
                }
            }
        }
    }
    floor_seen
}
