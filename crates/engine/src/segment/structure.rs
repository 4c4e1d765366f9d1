//! The building: floor (tilted, or with steps), ceiling and walls, found as
//! large horizontal and vertical planes, so that what remains stands on the floor.

use std::collections::BTreeMap;

use rayon::prelude::*;

use super::grids::CellExtremes;
use super::planes::{best_plane, Orientation, Plane};
use super::wall_extent::{cover_in_plane, extent_in_plane};
use super::SegmentParams;
use scan2twin_geom::cloud::voxel::floor_i64;

/// The building's planes, in the cloud's local coordinates.
#[derive(Debug, Clone, Default)]
pub struct Structure {
    /// The main floor plane.
    pub floor: Option<Plane>,
    /// Further floor levels (steps, platforms) with the coarse cells they cover.
    pub floor_levels: Vec<(Plane, Vec<(i64, i64)>)>,
    pub ceiling: Option<Plane>,
    pub walls: Vec<Plane>,
    /// Cell size of `floor_levels` cells.
    pub cell_m: f64,
}

impl Structure {
    /// Floor height under (x, y): a step's plane where a step covers the cell, else the main floor.
    pub fn floor_z(&self, x: f64, y: f64) -> f64 {
        let key = cell_key(x, y, self.cell_m);
        for (plane, cells) in &self.floor_levels {
            if cells.binary_search(&key).is_ok() {
                return plane.z_at(x, y);
            }
        }
        self.floor.map_or(f64::NEG_INFINITY, |f| f.z_at(x, y))
    }

    /// Height of the ceiling above (x, y), or +∞ when there is none.
    pub fn ceiling_z(&self, x: f64, y: f64) -> f64 {
        self.ceiling.map_or(f64::INFINITY, |c| c.z_at(x, y))
    }
}

pub(crate) fn cell_key(x: f64, y: f64, cell_m: f64) -> (i64, i64) {
    (floor_i64(x / cell_m), floor_i64(y / cell_m))
}

/// Per coarse cell, the points within `band_m` of that cell's lowest (or
/// highest) point: from the dense `grid` when there is one, else from a map of
/// the occupied cells (a site too large for the dense arrays).
fn extreme_band(
    points: &[[f32; 3]],
    grid: Option<&CellExtremes>,
    cell_m: f64,
    band_m: f64,
    lowest: bool,
) -> Vec<usize> {
    if let Some(grid) = grid {
        return grid.band(points, band_m, lowest);
    }
    let mut extreme: BTreeMap<(i64, i64), f32> = BTreeMap::new();
    for p in points {
        let key = cell_key(p[0] as f64, p[1] as f64, cell_m);
        let e = extreme.entry(key).or_insert(p[2]);
        if (lowest && p[2] < *e) || (!lowest && p[2] > *e) {
            *e = p[2];
        }
    }
    (0..points.len())
        .filter(|&i| {
            let p = points[i];
            let e = extreme[&cell_key(p[0] as f64, p[1] as f64, cell_m)];
            (p[2] - e).abs() as f64 <= band_m
        })
        .collect()
}

/// Evenly thins an index list to at most `max` entries (deterministic).
pub(crate) fn thin(indices: Vec<usize>, max: usize) -> Vec<usize> {
    if indices.len() <= max {
        return indices;
    }
    let step = indices.len() as f64 / max as f64;
    (0..max)
        .map(|k| indices[(k as f64 * step) as usize])
        .collect()
}

fn covered_cells(
    points: &[[f32; 3]],
    idx: &[usize],
    plane: &Plane,
    inlier_m: f64,
    cell_m: f64,
) -> Vec<(i64, i64)> {
    let mut cells: Vec<(i64, i64)> = idx
        .iter()
        .map(|&i| points[i])
        .filter(|p| plane.distance(*p).abs() <= inlier_m)
        .map(|p| cell_key(p[0] as f64, p[1] as f64, cell_m))
        .collect();
    cells.sort_unstable();
    cells.dedup();
    cells
}

/// The cells (sorted) of the 8-connected patches of `cells` (sorted) with at least `min_cells` cells.
fn large_patches(cells: &[(i64, i64)], min_cells: usize) -> Vec<(i64, i64)> {
    let mut seen = vec![false; cells.len()];
    let mut kept = Vec::new();
    let mut stack = Vec::new();
    for start in 0..cells.len() {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let mut patch = Vec::new();
        while let Some(k) = stack.pop() {
            patch.push(cells[k]);
            let (i, j) = cells[k];
            for dj in -1..=1 {
                for di in -1..=1 {
                    if let Ok(n) = cells.binary_search(&(i + di, j + dj)) {
                        if !seen[n] {
                            seen[n] = true;
                            stack.push(n);
                        }
                    }
                }
            }
        }
        if patch.len() >= min_cells {
            kept.extend(patch);
        }
    }
    kept.sort_unstable();
    kept
}

/// Finds floor, floor levels, ceiling and walls.
pub fn find_structure(points: &[[f32; 3]], params: &SegmentParams) -> Structure {
    let cell_m = params.structure_cell_m;
    let mut s = Structure {
        cell_m,
        ..Default::default()
    };
    let planes = Planes { points, params };
    // Floor: the lowest points of each cell vote; the best horizontal plane is the main floor.
    let extremes = CellExtremes::new(points, cell_m);
    let low = planes.extreme_candidates(extremes.as_ref(), true);
    let Some(floor) = planes.horizontal(&low, params.seed) else {
        return s;
    };
    s.floor = Some(floor);
    s.floor_levels = planes.floor_levels(&low, &floor);
    let high = planes.extreme_candidates(extremes.as_ref(), false);
    s.ceiling = planes.ceiling(&high, &floor);
    drop(extremes);
    s.walls = planes.walls(&s, &floor);
    s
}

/// The plane searches of [`find_structure`], one method per kind of plane.
struct Planes<'a> {
    points: &'a [[f32; 3]],
    params: &'a SegmentParams,
}

impl Planes<'_> {
    /// Per coarse cell, the points near its lowest (or highest) point, thinned
    /// to the plane searches' budget.
    fn extreme_candidates(&self, grid: Option<&CellExtremes>, lowest: bool) -> Vec<usize> {
        let p = self.params;
        thin(
            extreme_band(
                self.points,
                grid,
                p.structure_cell_m,
                p.extreme_band_m,
                lowest,
            ),
            p.max_plane_candidates,
        )
    }

    /// The best horizontal (within the floor tilt) plane among `candidates`.
    fn horizontal(&self, candidates: &[usize], seed: u64) -> Option<Plane> {
        let p = self.params;
        best_plane(
            self.points,
            candidates,
            Orientation::Horizontal {
                max_tilt_deg: p.max_floor_tilt_deg,
            },
            p.plane_inlier_m,
            p.plane_iterations,
            p.min_horizontal_plane_points,
            seed,
        )
    }

    /// Steps and platforms: more horizontal planes among the low points off
    /// the main floor, kept when they cover a large area close above or below it.
    fn floor_levels(&self, low: &[usize], floor: &Plane) -> Vec<(Plane, Vec<(i64, i64)>)> {
        let (points, p) = (self.points, self.params);
        let cell_m = p.structure_cell_m;
        let mut levels = Vec::new();
        let mut rest: Vec<usize> = low
            .iter()
            .copied()
            .filter(|&i| floor.distance(points[i]).abs() > p.plane_inlier_m)
            .collect();
        for level in 0..p.max_floor_levels as u64 {
            let Some(plane) = self.horizontal(&rest, p.seed + 1 + level) else {
                break;
            };
            // Only connected patches count: the low boards of shelves and the tops of
            // pallets spread over the hall can add up to a large area at one height, but
            // each is a small patch; a step or a platform is one large patch.
            let cells = large_patches(
                &covered_cells(points, &rest, &plane, p.plane_inlier_m, cell_m),
                (p.min_floor_level_area_m2 / (cell_m * cell_m)).ceil() as usize,
            );
            let dz = plane.z_at(0.0, 0.0) - floor.z_at(0.0, 0.0);
            if cells.is_empty() || dz.abs() > p.max_step_m {
                break;
            }
            rest.retain(|&i| plane.distance(points[i]).abs() > p.plane_inlier_m);
            levels.push((plane, cells));
        }
        levels
    }

    /// Ceiling: the best horizontal plane among each cell's highest points
    /// (`high`), large and well above the floor.
    fn ceiling(&self, high: &[usize], floor: &Plane) -> Option<Plane> {
        let (points, p) = (self.points, self.params);
        let cell_m = p.structure_cell_m;
        let c = self.horizontal(high, p.seed + 10)?;
        let area = covered_cells(points, high, &c, p.plane_inlier_m, cell_m).len() as f64
            * (cell_m * cell_m);
        let (cx, cy) = centroid_xy(points, high);
        (area >= p.min_ceiling_area_m2
            && c.z_at(cx, cy) - floor.z_at(cx, cy) >= p.min_ceiling_height_m)
            .then_some(c)
    }

    /// Walls: large vertical planes among the points between floor and ceiling
    /// of `s` that reach most of the way from floor to ceiling.
    fn walls(&self, s: &Structure, floor: &Plane) -> Vec<Plane> {
        let (points, p) = (self.points, self.params);
        let cand: Vec<usize> = (0..points.len())
            .into_par_iter()
            .filter(|&i| {
                let q = points[i];
                let (x, y) = (q[0] as f64, q[1] as f64);
                q[2] as f64 > s.floor_z(x, y) + p.floor_margin_m
                    && (q[2] as f64) < s.ceiling_z(x, y) - p.floor_margin_m
            })
            .collect();
        let mut cand = thin(cand, p.max_plane_candidates);
        let vertical = Orientation::Vertical {
            max_tilt_deg: p.max_wall_tilt_deg,
        };
        let room = match s.ceiling {
            Some(c) => c.z_at(0.0, 0.0) - floor.z_at(0.0, 0.0),
            None => p.min_wall_height_m,
        };
        let mut walls = Vec::new();
        for w in 0..p.max_walls {
            let Some(plane) = best_plane(
                points,
                &cand,
                vertical,
                p.plane_inlier_m,
                p.plane_iterations,
                p.min_wall_plane_points,
                p.seed + 20 + w as u64,
            ) else {
                break;
            };
            let inliers: Vec<[f32; 3]> = cand
                .iter()
                .map(|&i| points[i])
                .filter(|q| plane.distance(*q).abs() <= p.plane_inlier_m)
                .collect();
            let (length, z_span) = extent_in_plane(&inliers, &plane, p.wall_extent_trim_share);
            // A surface, not a pipe along the ceiling with its risers in one plane.
            if length < p.min_wall_length_m
                || z_span < p.min_wall_height_m.max(p.min_wall_height_share * room)
                || cover_in_plane(&inliers, &plane, p) < p.min_wall_cover_share
            {
                break;
            }
            cand.retain(|&i| plane.distance(points[i]).abs() > p.plane_inlier_m);
            walls.push(plane);
        }
        walls
    }
}

/// Splits the scan by the building's planes: object points (between floor and
/// ceiling, off the walls) and floor points (within a band about the floor),
/// both as ascending indices. Per point in parallel.
pub fn classify(
    points: &[[f32; 3]],
    s: &Structure,
    params: &SegmentParams,
) -> (Vec<usize>, Vec<usize>) {
    #[derive(Clone, Copy, PartialEq)]
    enum Class {
        Floor,
        Building,
        Object,
    }
    let class: Vec<Class> = points
        .par_iter()
        .map(|p| {
            let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
            let fz = s.floor_z(x, y);
            if z <= fz + params.floor_margin_m {
                if z >= fz - params.floor_depth_margins * params.floor_margin_m {
                    return Class::Floor;
                }
                return Class::Building;
            }
            if z >= s.ceiling_z(x, y) - params.floor_margin_m
                || s.walls
                    .iter()
                    .any(|w| w.distance(*p).abs() <= params.wall_margin_m)
            {
                return Class::Building;
            }
            Class::Object
        })
        .collect();
    let (mut object, mut floor) = (Vec::new(), Vec::new());
    for (i, c) in class.into_iter().enumerate() {
        match c {
            Class::Object => object.push(i),
            Class::Floor => floor.push(i),
            Class::Building => {}
        }
    }
    (object, floor)
}

fn centroid_xy(points: &[[f32; 3]], idx: &[usize]) -> (f64, f64) {
    let n = idx.len().max(1) as f64;
    let (sx, sy) = idx.iter().fold((0.0, 0.0), |(sx, sy), &i| {
        (sx + points[i][0] as f64, sy + points[i][1] as f64)
    });
    (sx / n, sy / n)
}

#[cfg(test)]
mod tests {
    use super::large_patches;

    #[test]
    fn scattered_small_patches_are_no_floor_level_but_one_large_patch_is() {
        // Twelve 3×3-cell patches (shelf boards, pallet tops) apart from each other:
        // 108 cells together, none large.
        let mut cells: Vec<(i64, i64)> = (0..12)
            .flat_map(|p| (0..9).map(move |k| (10 * p + k % 3, k / 3)))
            .collect();
        cells.sort_unstable();
        assert!(large_patches(&cells, 100).is_empty());
        // One 10×11-cell step.
        let mut step: Vec<(i64, i64)> = (0..110).map(|k| (k % 10, 20 + k / 10)).collect();
        step.sort_unstable();
        let mut all = cells.clone();
        all.extend(&step);
        all.sort_unstable();
        assert_eq!(large_patches(&all, 100), step);
    }
}
