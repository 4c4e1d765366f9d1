//! The hall's floor: its outline, the usable floor area and occupancy rasters,
//! from the scan when there is one, else from the layout's own extent.
//!
//! **Usable floor area** is the area of the hall outline:
//! - from a scan ([`Floor::from_cloud`]): the convex hull of every point that
//!   lies in a cell of the xy raster with at least `min_points_per_cell` points
//!   (isolated stray points are ignored). Walls are scanned, so for a hall this is
//!   the inside of its walls; floor hidden under machines counts (it is occupied
//!   floor, not missing floor). Columns and other fixed structure are not
//!   subtracted, and a scan that sees out through an open door enlarges the hull:
//!   the figure is a planner's estimate, not a surveyed area.
//! - without a scan ([`Floor::from_extent`]): the axis-aligned box around all
//!   footprints grown by the minimum aisle width on every side, i.e. the smallest
//!   hall the layout could stand in. Utilisation against it is an upper bound.
//!
//! The rasters feed the floor plan: `floor` cells saw the floor, `structure`
//! cells saw something between `structure_band_m` above it (walls, columns,
//! machines, anything standing).

use std::path::Path;

use serde::{Deserialize, Serialize};

use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::footprint::convex_hull;
use scan2twin_geom::layout::Pose;

use super::geometry::{polygon_area_m2, Rect};

/// How the floor raster is built. Defaults beside each field.
#[derive(Debug, Clone, PartialEq)]
pub struct FloorParams {
    /// Raster cell size (default 0.25 m); grown when the scan is huge, see `max_cells`.
    pub cell_m: f64,
    /// A cell with fewer points is noise (default 4).
    pub min_points_per_cell: u32,
    /// Height bins of the floor-level search (default 0.05 m).
    pub floor_bin_m: f64,
    /// Points up to this above the floor level are floor (default 0.08 m).
    pub floor_band_m: f64,
    /// Heights above the floor that count as standing structure (default 0.3–2.0 m).
    pub structure_band_m: [f64; 2],
    /// A structure cell has points in at least this many of the band's 10 cm
    /// slices: walls and columns stand, stray returns near a scanner
    /// (dust, mixed pixels) are scattered (default 12 of 17).
    pub structure_min_slices: u32,
    /// Most raster cells (default 4 000 000; the cell grows to stay below).
    pub max_cells: usize,
}

impl Default for FloorParams {
    fn default() -> Self {
        FloorParams {
            cell_m: 0.25,
            min_points_per_cell: 4,
            floor_bin_m: 0.05,
            floor_band_m: 0.08,
            structure_band_m: [0.3, 2.0],
            structure_min_slices: 12,
            max_cells: 4_000_000,
        }
    }
}

/// Where the hall outline came from.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FloorSource {
    /// The convex hull of the scan's dense cells.
    Scan { file: String },
    /// The footprints' bounding box grown by the minimum aisle width.
    LayoutExtent { margin_m: f64 },
}

/// An occupancy raster over the floor, row-major from `origin` (min x, min y).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Raster {
    pub origin: [f64; 2],
    pub cell_m: f64,
    pub cols: usize,
    pub rows: usize,
    pub floor: Vec<bool>,
    pub structure: Vec<bool>,
}

/// The hall floor.
#[derive(Debug, Clone, PartialEq)]
pub struct Floor {
    pub source: FloorSource,
    /// Counter-clockwise polygon, metres, layout frame.
    pub outline: Vec<[f64; 2]>,
    /// Area of `outline`: the usable floor area.
    pub area_m2: f64,
    /// Height of the floor, metres (0 without a scan).
    pub floor_z_m: f64,
    /// Empty without a scan.
    pub raster: Raster,
}

/// One raster cell while counting.
#[derive(Clone, Copy, Default)]
struct Cell {
    points: u32,
    floor: u32,
    /// One bit per 10 cm slice of the structure band that holds a point.
    structure: u32,
    /// Indices of the points with least x, most x, least y, most y.
    extremes: [u32; 4],
}

impl Floor {
    /// The floor of a scan file; `None` (with a warning) when the file cannot be read.
    pub fn from_scan_file(
        path: &Path,
        site_from_scan: &Pose,
        params: &FloorParams,
    ) -> Option<Floor> {
        match scan2twin_geom::io::read_cloud(path) {
            Ok(file) => Floor::from_cloud(
                &file.cloud,
                site_from_scan,
                &path.display().to_string(),
                params,
            ),
            Err(e) => {
                tracing::warn!("floor plan without the scan: {e}");
                None
            }
        }
    }

    /// The floor of a cloud; `None` when it has too few points to say.
    pub fn from_cloud(
        cloud: &PointCloud,
        site_from_scan: &Pose,
        file: &str,
        params: &FloorParams,
    ) -> Option<Floor> {
        // Points are transformed on the fly: a 5 M-point scan is not copied.
        let at = |i: usize| site_from_scan.apply(cloud.world(i));
        let points = || (0..cloud.len()).map(at);
        let floor_z_m = floor_level(points(), params)?;
        let (lo, hi) = xy_bounds(points())?;
        let grid = Grid::over(lo, hi, params);
        let cells = grid.count(points(), at, floor_z_m, params);
        let min = params.min_points_per_cell.max(1);
        let hull_input: Vec<[f64; 2]> = cells
            .iter()
            .filter(|c| c.points >= min)
            .flat_map(|c| c.extremes.map(|k| at(k as usize)))
            .map(|p| [p[0], p[1]])
            .collect();
        let outline = convex_hull(&hull_input);
        if outline.len() < 3 {
            return None;
        }
        Some(Floor {
            source: FloorSource::Scan {
                file: file.to_string(),
            },
            area_m2: polygon_area_m2(&outline),
            outline,
            floor_z_m,
            raster: grid.raster(&cells, params),
        })
    }

    /// The smallest hall the footprints fit in with `margin_m` all round.
    pub fn from_extent(footprints: &[Rect], margin_m: f64) -> Floor {
        let corners: Vec<[f64; 2]> = footprints.iter().flat_map(|r| r.corners()).collect();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for c in &corners {
            for k in 0..2 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
        let outline = if corners.is_empty() {
            Vec::new()
        } else {
            let (a, b) = (
                [lo[0] - margin_m, lo[1] - margin_m],
                [hi[0] + margin_m, hi[1] + margin_m],
            );
            vec![a, [b[0], a[1]], b, [a[0], b[1]]]
        };
        Floor {
            source: FloorSource::LayoutExtent { margin_m },
            area_m2: polygon_area_m2(&outline),
            outline,
            floor_z_m: 0.0,
            raster: Raster::default(),
        }
    }
}

/// The raster's cells over the scan's xy extent.
struct Grid {
    origin: [f64; 2],
    cell_m: f64,
    cols: usize,
    rows: usize,
}

impl Grid {
    /// Cells of `params.cell_m` from `lo` to `hi`, doubled until at most `max_cells`.
    fn over(lo: [f64; 2], hi: [f64; 2], params: &FloorParams) -> Grid {
        let span = [(hi[0] - lo[0]).max(1e-6), (hi[1] - lo[1]).max(1e-6)];
        let mut cell_m = params.cell_m.max(1e-3);
        while (span[0] / cell_m).ceil() * (span[1] / cell_m).ceil() > params.max_cells as f64 {
            cell_m *= 2.0;
        }
        Grid {
            origin: lo,
            cell_m,
            cols: (span[0] / cell_m) as usize + 1,
            rows: (span[1] / cell_m) as usize + 1,
        }
    }

    /// Counts every point into its cell: totals, floor and structure slices, and
    /// the extreme points (`at(i)` is point `i` again, for the comparisons).
    fn count(
        &self,
        points: impl Iterator<Item = [f64; 3]>,
        at: impl Fn(usize) -> [f64; 3],
        floor_z_m: f64,
        params: &FloorParams,
    ) -> Vec<Cell> {
        let (lo, cell_m, cols, rows) = (self.origin, self.cell_m, self.cols, self.rows);
        let mut cells = vec![Cell::default(); cols * rows];
        for (i, p) in points.enumerate() {
            let c = ((p[0] - lo[0]) / cell_m) as usize;
            let r = ((p[1] - lo[1]) / cell_m) as usize;
            let cell = &mut cells[r.min(rows - 1) * cols + c.min(cols - 1)];
            if cell.points == 0 {
                cell.extremes = [i as u32; 4];
            }
            cell.points += 1;
            let h = p[2] - floor_z_m;
            if h.abs() <= params.floor_band_m {
                cell.floor += 1;
            }
            if h >= params.structure_band_m[0] && h <= params.structure_band_m[1] {
                let slice = (((h - params.structure_band_m[0]) / 0.1) as u32).min(31);
                cell.structure |= 1 << slice;
            }
            let e = cell.extremes.map(|k| at(k as usize));
            let better = [
                p[0] < e[0][0],
                p[0] > e[1][0],
                p[1] < e[2][1],
                p[1] > e[3][1],
            ];
            for (slot, b) in cell.extremes.iter_mut().zip(better) {
                if b {
                    *slot = i as u32;
                }
            }
        }
        cells
    }

    /// The floor and structure rasters of the counted `cells`.
    fn raster(&self, cells: &[Cell], params: &FloorParams) -> Raster {
        let min = params.min_points_per_cell.max(1);
        Raster {
            origin: self.origin,
            cell_m: self.cell_m,
            cols: self.cols,
            rows: self.rows,
            // Far floor is sampled sparsely at grazing angles: one point marks a
            // cell, and gaps of a cell or two between seen cells are closed.
            floor: close(
                &cells.iter().map(|c| c.floor > 0).collect::<Vec<_>>(),
                self.cols,
                self.rows,
            ),
            structure: cells
                .iter()
                .map(|c| c.points >= min && c.structure.count_ones() >= params.structure_min_slices)
                .collect(),
        }
    }
}

/// Morphological closing with a 3 × 3 cell: fills gaps up to two cells wide.
fn close(seen: &[bool], cols: usize, rows: usize) -> Vec<bool> {
    let pass = |src: &[bool], dilate: bool| -> Vec<bool> {
        (0..rows * cols)
            .map(|k| {
                let (r, c) = ((k / cols) as isize, (k % cols) as isize);
                let mut around = (-1..=1)
                    .flat_map(|dr| (-1..=1).map(move |dc| (r + dr, c + dc)))
                    .map(|(rr, cc)| {
                        if rr < 0 || cc < 0 || rr >= rows as isize || cc >= cols as isize {
                            !dilate
                        } else {
                            src[rr as usize * cols + cc as usize]
                        }
                    });
                if dilate {
                    around.any(|v| v)
                } else {
                    around.all(|v| v)
                }
            })
            .collect()
    };
    pass(&pass(seen, true), false)
}

/// The lowest well-filled height bin: the floor.
fn floor_level(
    points: impl Iterator<Item = [f64; 3]> + Clone,
    params: &FloorParams,
) -> Option<f64> {
    let (zmin, zmax) = points
        .clone()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p[2]), b.max(p[2]))
        });
    if !zmin.is_finite() {
        return None;
    }
    let bin = params.floor_bin_m.max(1e-3);
    let n = (((zmax - zmin) / bin) as usize + 1).min(100_000);
    let mut hist = vec![0u32; n];
    for p in points {
        hist[(((p[2] - zmin) / bin) as usize).min(n - 1)] += 1;
    }
    let peak = hist.iter().copied().max()?;
    // A floor is one of the fullest heights of an indoor scan; the lowest bin
    // that holds a fifth of the fullest one is it (stray points below are few).
    let k = hist.iter().position(|&c| c as f64 >= 0.2 * peak as f64)?;
    // The floor's centre: the fuller of this bin and the next.
    let k = if k + 1 < n && hist[k + 1] > hist[k] {
        k + 1
    } else {
        k
    };
    Some(zmin + (k as f64 + 0.5) * bin)
}

fn xy_bounds(mut points: impl Iterator<Item = [f64; 3]>) -> Option<([f64; 2], [f64; 2])> {
    let first = points.next()?;
    let mut lo = [first[0], first[1]];
    let mut hi = lo;
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    Some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scanned_box_hall_has_its_floor_area_and_ignores_a_stray_point() {
        // A 10 × 6 m floor at z = 0 and a wall strip, 5 cm grid, plus one stray far out.
        let mut pts = Vec::new();
        for i in 0..=200 {
            for j in 0..=120 {
                pts.push([i as f32 * 0.05, j as f32 * 0.05, 0.0]);
            }
            for k in 0..40 {
                pts.push([i as f32 * 0.05, 6.0, 0.3 + k as f32 * 0.05]);
            }
        }
        pts.push([30.0, 30.0, 0.0]);
        let cloud = PointCloud::from_points([100.0, 200.0, 0.0], pts);
        let floor = Floor::from_cloud(
            &cloud,
            &Pose::identity(),
            "hall.ply",
            &FloorParams::default(),
        )
        .unwrap();
        assert!((floor.area_m2 - 60.0).abs() < 1e-3, "{}", floor.area_m2);
        assert!(floor.floor_z_m.abs() < 0.05);
        assert!(floor.raster.structure.iter().any(|s| *s));
        assert!(floor.raster.floor.iter().filter(|s| **s).count() > 900);
        assert!(floor.outline.iter().all(|p| p[0] <= 110.0 + 1e-9));
    }

    #[test]
    fn without_a_scan_the_extent_plus_margin() {
        let r = Rect::new([5.0, 5.0], 0.0, 2.0, 1.0);
        let f = Floor::from_extent(&[r], 1.0);
        assert!((f.area_m2 - 4.0 * 3.0).abs() < 1e-9);
        assert_eq!(Floor::from_extent(&[], 1.0).area_m2, 0.0);
    }
}
