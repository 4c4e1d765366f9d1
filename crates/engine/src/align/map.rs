//! The site map of a scan (`layout.site_map`): its points in the site frame
//! reduced to plan cells with their low and high marks above the floor
//! ([`site_map_of`]), and, for alignment, the map as a surface to align the
//! next scan on ([`SiteSurface::of_map`]) where no facility has a library
//! model.

use std::collections::HashMap;

use super::inputs::{centred, full_band, SiteSurface};
use super::{levels, AlignParams};
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::site_map::{MapCell, SiteMap, Z_STEP_M};
use scan2twin_geom::layout::Pose;

/// How a scan's site map is made (`[align.map]`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MapParams {
    /// Plan cell of the map (m). Default 0.1.
    pub cell_m: f64,
    /// Points from this height above the floor go in (m): the floor itself
    /// stays out. Default 0.1.
    pub bottom_m: f64,
    /// … up to this height, or to 0.2 m below a ceiling the scan shows (m). Default 4.0.
    pub top_m: f64,
    /// A cell needs at least this many points (a stray return is not a wall). Default 2.
    pub min_points: usize,
    /// Where the new scan saw nothing within this distance, the older map's
    /// cells are kept (a partial rescan does not forget the rest) (m). Default 1.0.
    pub keep_m: f64,
    /// Vertical spacing of the surface rebuilt from the map for alignment (m). Default 0.25.
    pub step_m: f64,
    /// A cell's column is kept in slabs of this height, each with its own
    /// centroid, so a wall's lean survives (m). Default 1.5.
    pub slab_m: f64,
    /// A scan's floor tilted by more than this against the site's is levelled
    /// before the upright search, and a site floor tilted by more is recorded
    /// in the map (degrees). Default 0.2.
    pub level_min_deg: f64,
}

impl Default for MapParams {
    fn default() -> Self {
        MapParams {
            cell_m: 0.1,
            bottom_m: 0.1,
            top_m: 4.0,
            min_points: 2,
            keep_m: 1.0,
            step_m: 0.25,
            slab_m: 1.5,
            level_min_deg: 0.2,
        }
    }
}

/// Sums of one cell's points while the map is built.
#[derive(Default)]
struct Tally {
    sum: [f64; 2],
    n: usize,
    lo: f64,
    hi: f64,
}

/// The site map of `cloud` (already in the site frame), on `older`'s grid when
/// there is an older map, with `older`'s cells kept where this scan saw
/// nothing near. `None` when the scan shows no floor.
pub fn site_map_of(
    cloud: &PointCloud,
    older: Option<&SiteMap>,
    params: &MapParams,
) -> Option<SiteMap> {
    let sample = levels::sample_of(cloud);
    let floor_local = levels::floor_height(&sample)?;
    let top_m = levels::ceiling_height(&sample, floor_local, 2.0)
        .map_or(params.top_m, |c| params.top_m.min(c - floor_local - 0.2));
    let o = cloud.origin;
    let pivot = [o[0], o[1], o[2] + floor_local];
    let normal = levels::floor_normal(&sample, floor_local);
    let level = normal.and_then(|n| levels::levelling(n, UP, pivot, params.level_min_deg));
    let origin_m = older.filter(|m| m.cell_m == params.cell_m).map_or(
        [
            (o[0] / 100.0).round() * 100.0,
            (o[1] / 100.0).round() * 100.0,
        ],
        |m| m.origin_m,
    );
    let grid = Grid {
        origin_m,
        cell_m: params.cell_m,
        floor_z: pivot[2],
        bottom_m: params.bottom_m,
        top_m,
        slab_m: params.slab_m,
    };
    let tallies = match &level {
        None => grid.tally(
            cloud
                .points
                .iter()
                .map(|p| [o[0] + p[0] as f64, o[1] + p[1] as f64, o[2] + p[2] as f64]),
        ),
        Some(l) => grid.tally(
            cloud
                .points
                .iter()
                .map(|p| l.apply([o[0] + p[0] as f64, o[1] + p[1] as f64, o[2] + p[2] as f64])),
        ),
    };
    let mut map = SiteMap::new(
        params.cell_m,
        origin_m,
        pivot[2],
        grid.cells(tallies, params.min_points),
    );
    if level.is_some() {
        map.floor_normal = normal;
        map.level_pivot_m = Some(pivot);
    }
    match older {
        Some(older) => match map.with_unseen_of(older, params.keep_m) {
            Ok(merged) => Some(merged),
            Err(e) => {
                tracing::warn!(error = %e, "the last layout's site map does not decode: replaced by this scan's");
                Some(map)
            }
        },
        None => Some(map),
    }
}

const UP: [f64; 3] = [0.0, 0.0, 1.0];

/// The levelling a site map's cells were made under (site frame → levelled), if any.
pub fn site_levelling(map: &SiteMap) -> Option<Pose> {
    levels::levelling(map.floor_normal?, UP, map.level_pivot_m?, 0.0)
}

/// The plan grid a map is tallied on, and the height band that goes in.
struct Grid {
    origin_m: [f64; 2],
    cell_m: f64,
    floor_z: f64,
    bottom_m: f64,
    top_m: f64,
    slab_m: f64,
}

impl Grid {
    /// Per cell, the sums of the points (site frame, levelled) in the band.
    fn tally(&self, points: impl Iterator<Item = [f64; 3]>) -> HashMap<(i64, i64, i64), Tally> {
        let mut cells: HashMap<(i64, i64, i64), Tally> = HashMap::new();
        for w in points {
            let h = w[2] - self.floor_z;
            if h < self.bottom_m || h > self.top_m {
                continue;
            }
            let (x, y) = (w[0] - self.origin_m[0], w[1] - self.origin_m[1]);
            let slab = (h / self.slab_m).floor() as i64;
            let key = (
                (x / self.cell_m).floor() as i64,
                (y / self.cell_m).floor() as i64,
                slab,
            );
            let t = cells.entry(key).or_insert(Tally {
                lo: f64::INFINITY,
                hi: f64::NEG_INFINITY,
                ..Default::default()
            });
            t.sum[0] += x;
            t.sum[1] += y;
            t.n += 1;
            t.lo = t.lo.min(h);
            t.hi = t.hi.max(h);
        }
        cells
    }

    /// The cells with at least `min_points`, within the map's index range.
    fn cells(&self, tallies: HashMap<(i64, i64, i64), Tally>, min_points: usize) -> Vec<MapCell> {
        let in_range = |v: i64| (i16::MIN as i64..=i16::MAX as i64).contains(&v);
        let cell_m = self.cell_m;
        tallies
            .into_iter()
            .filter(|((i, j, _), t)| t.n >= min_points && in_range(*i) && in_range(*j))
            .map(|((i, j, _), t)| {
                let frac = |s: f64, k: i64| {
                    (((s / t.n as f64) / cell_m - k as f64) * 256.0).clamp(0.0, 255.0) as u8
                };
                let step = |h: f64| (h / Z_STEP_M).round().clamp(0.0, 255.0) as u8;
                MapCell {
                    index: [i as i16, j as i16],
                    centroid: [frac(t.sum[0], i), frac(t.sum[1], j)],
                    z_steps: [step(t.lo), step(t.hi)],
                }
            })
            .collect()
    }
}

impl SiteSurface {
    /// The site map as what alignment aligns on: its rebuilt surface, and
    /// plans of every cell in the band (walls and columns included: they are
    /// what a site without library models has). `None` for an empty map.
    pub fn of_map(map: &SiteMap, params: &AlignParams) -> Option<SiteSurface> {
        let cells = match map.decode() {
            Ok(cells) => cells,
            Err(e) => {
                tracing::warn!(error = %e, "the last layout's site map does not decode");
                return None;
            }
        };
        let world = map.surface_points(&cells, params.map.step_m);
        if world.len() < 100 {
            return None;
        }
        let (origin, points) = centred(&world);
        let floor_z = map.floor_z_m - origin[2];
        let band = full_band(&points, floor_z, params.band_m);
        SiteSurface::assemble(origin, floor_z, &points, &band, params)
    }
}
