//! One region of a scan made ready for registration: cropped, floor and stray
//! points removed, described by its upright footprint and height.
//!
//! Coordinates are relative to the region's centre (`frame_origin`, cloud-local),
//! so a region of a georeferenced scan works in small `f32` numbers.

use super::extent_profile::{ExtentProfile, ProfileFit};
use super::specks::drop_specks;
pub use super::view::describe;
use crate::cloud::filters::has_neighbours;
use crate::cloud::kdtree::KdTree;
use crate::cloud::{Aabb, PointCloud};
use crate::segment::clusters::{cell_boxes, components, Grid};
use crate::segment::planes::{best_plane, Orientation};
use crate::segment::structure::thin;

/// Settings of region preparation.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RegionParams {
    /// Points up to this above the floor plane are floor (m). Default 0.02.
    pub floor_margin_m: f64,
    /// Only points this close to the region's lowest point can be floor (m). Default 0.08.
    pub floor_band_m: f64,
    /// A point with no neighbour within this is a stray (m). Default 0.1.
    pub stray_radius_m: f32,
    /// Remove the floor (upright 4-DOF mode) or keep everything (6-DOF). Default true.
    pub remove_floor: bool,
    /// Footprint grid cell for finding the region's main object (m). Default 0.05.
    pub cluster_cell_m: f64,
    /// Footprint parts within this of the main object belong to it (m); farther
    /// ones are a neighbour's corner caught by a rough region. Default 0.25.
    pub join_gap_m: f64,
}

impl Default for RegionParams {
    fn default() -> Self {
        RegionParams {
            floor_margin_m: 0.02,
            floor_band_m: 0.08,
            stray_radius_m: 0.1,
            remove_floor: true,
            cluster_cell_m: 0.05,
            join_gap_m: 0.25,
        }
    }
}

/// The upright description of what a region holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Descriptor {
    /// Observed footprint length ≥ width (m): a lower bound on the object's.
    pub length_m: f64,
    pub width_m: f64,
    /// Observed top above the floor (m).
    pub height_m: f64,
    /// Direction of the observed length side, degrees.
    pub yaw_deg: f64,
    /// Centre of the observed footprint rectangle (region frame).
    pub center_xy: [f64; 2],
    /// The view's extents at every yaw: what a model must hold at its yaw.
    pub profile: ExtentProfile,
}

impl Descriptor {
    /// How the view sits in a model's `length_m` × `width_m` footprint: along
    /// the view's own rectangle, unless another yaw holds it better (a square
    /// cell seen along its diagonal, [`super::extent_profile`]).
    pub fn seen_in(&self, length_m: f64, width_m: f64) -> ProfileFit {
        let own = ProfileFit {
            length_m: self.length_m,
            width_m: self.width_m,
            yaw_deg: self.yaw_deg,
            center_xy: self.center_xy,
            ratio: (self.length_m / length_m.max(1e-6)).max(self.width_m / width_m.max(1e-6)),
        };
        let other = self.profile.best_fit(length_m, width_m);
        // Only a clearly better yaw: the profile's 2° steps are coarser than the rectangle.
        if other.ratio < own.ratio - 0.02 {
            other
        } else {
            own
        }
    }
}

/// A region's points in its own frame.
#[derive(Debug, Clone)]
pub struct RegionCloud {
    /// Cloud-local position of the region frame's zero.
    pub frame_origin: [f64; 3],
    /// Object points (region frame), floor and strays removed.
    pub points: Vec<[f32; 3]>,
    /// Floor height (region frame); the region's lowest point when no floor was found.
    pub floor_z: f64,
    pub floor_found: bool,
    /// Scanner stations (region frame).
    pub stations: Vec<[f32; 3]>,
    pub descriptor: Descriptor,
    /// The region box (region frame).
    pub bounds: Aabb,
}

impl RegionCloud {
    /// The floor the region's object stands on, as scoring reads it.
    pub fn floor(&self) -> super::score::Floor {
        super::score::Floor {
            z_m: self.floor_z,
            found: self.floor_found,
        }
    }
}

/// Crops `cloud` to `region` (world corners) and prepares the points: a
/// region drawn around a machine may catch a neighbour's corner, so only the
/// main object and what stands close to it are kept.
/// `None` when the region holds no object points.
pub fn prepare_region(
    cloud: &PointCloud,
    region: &Aabb,
    params: &RegionParams,
) -> Option<RegionCloud> {
    prepare(cloud, region, params, None)
}

/// [`prepare_region`] of a cloud that holds only one cluster's own points,
/// after its first `floor_points` points, the floor under the region's box:
/// segmentation already decided what belongs together (the far panel of a
/// fenced cell, the sides of a machine taller than the scanners), so every
/// part of the cluster is kept. The floor points help find the floor plane;
/// of those left above it only the ones touching the cluster stay (a low fork
/// the segmentation counted as floor): a floor's noise elsewhere under a long
/// diagonal box would otherwise widen the view.
pub fn prepare_cluster(
    cloud: &PointCloud,
    region: &Aabb,
    params: &RegionParams,
    floor_points: usize,
) -> Option<RegionCloud> {
    prepare(cloud, region, params, Some(floor_points))
}

/// `floor_only`: `None` for a region's crop (only its main object is kept),
/// `Some(n)` for a cluster whose first `n` points are the floor's.
fn prepare(
    cloud: &PointCloud,
    region: &Aabb,
    params: &RegionParams,
    floor_only: Option<usize>,
) -> Option<RegionCloud> {
    let main_only = floor_only.is_none();
    let local = Aabb {
        min: sub3(region.min, cloud.origin),
        max: sub3(region.max, cloud.origin),
    };
    let c = local.center();
    let frame = [c[0] as f32, c[1] as f32, c[2] as f32];
    let (lo, hi) = (local.min.map(|v| v as f32), local.max.map(|v| v as f32));
    let floor_count = floor_only.unwrap_or(0);
    let (mut pts, mut from_floor): (Vec<[f32; 3]>, Vec<bool>) = cloud
        .points
        .iter()
        .enumerate()
        .filter(|(_, p)| (0..3).all(|k| p[k] >= lo[k] && p[k] <= hi[k]))
        .map(|(i, p)| {
            (
                [p[0] - frame[0], p[1] - frame[1], p[2] - frame[2]],
                i < floor_count,
            )
        })
        .unzip();
    if pts.is_empty() {
        return None;
    }
    let min_z = pts.iter().map(|p| p[2]).fold(f32::INFINITY, f32::min) as f64;
    let (mut floor_z, mut floor_found) = (min_z, false);
    if params.remove_floor {
        let band: Vec<usize> = (0..pts.len())
            .filter(|&i| (pts[i][2] as f64) <= min_z + params.floor_band_m)
            .collect();
        let band = thin(band, 20_000);
        let horizontal = Orientation::Horizontal { max_tilt_deg: 2.0 };
        if let Some(plane) = best_plane(&pts, &band, horizontal, 0.01, 200, 50, 7) {
            floor_found = true;
            floor_z = plane.z_at(0.0, 0.0);
            let (mut kept, mut flags) = (Vec::with_capacity(pts.len()), Vec::new());
            for (p, &f) in pts.iter().zip(&from_floor) {
                if plane.distance(*p) > params.floor_margin_m {
                    kept.push(*p);
                    flags.push(f);
                }
            }
            pts = kept;
            from_floor = flags;
        }
    }
    if floor_count > 0 && floor_found {
        pts = attached_to_cluster(&pts, &from_floor, params.stray_radius_m);
    } else if floor_count > 0 {
        // No floor plane to measure from: the floor's points all go.
        let mut floor = from_floor.iter();
        pts.retain(|_| !floor.next().copied().unwrap_or(false));
    }
    remove_strays(&mut pts, params.stray_radius_m);
    // Groups of strays that kept each other (a few points in the air beside a scanner).
    let speck = (pts.len() / 400).max(12);
    drop_specks(&mut pts, params.stray_radius_m, speck);
    if params.remove_floor && main_only {
        keep_main_cluster(&mut pts, params.cluster_cell_m, params.join_gap_m);
    }
    if pts.is_empty() {
        return None;
    }
    let descriptor = describe(&pts, floor_z);
    let stations = cloud
        .sensor_origins
        .iter()
        .map(|s| {
            let l = sub3(s.position, cloud.origin);
            [
                (l[0] - c[0]) as f32,
                (l[1] - c[1]) as f32,
                (l[2] - c[2]) as f32,
            ]
        })
        .collect();
    let bounds = Aabb {
        min: sub3(local.min, c),
        max: sub3(local.max, c),
    };
    Some(RegionCloud {
        frame_origin: c,
        points: pts,
        floor_z,
        floor_found,
        stations,
        descriptor,
        bounds,
    })
}

/// The cluster's own points (`from_floor` false) and those of the floor's
/// points left above the floor plane that reach them through neighbours within
/// `radius_m` (a low fork the segmentation counted as floor); a floor's noise
/// elsewhere under the box goes.
fn attached_to_cluster(pts: &[[f32; 3]], from_floor: &[bool], radius_m: f32) -> Vec<[f32; 3]> {
    let floor: Vec<[f32; 3]> = pts
        .iter()
        .zip(from_floor)
        .filter(|(_, &f)| f)
        .map(|(p, _)| *p)
        .collect();
    let mut out: Vec<[f32; 3]> = pts
        .iter()
        .zip(from_floor)
        .filter(|(_, &f)| !f)
        .map(|(p, _)| *p)
        .collect();
    if floor.is_empty() {
        return out;
    }
    let tree = KdTree::build(&floor);
    let mut taken = vec![false; floor.len()];
    let mut frontier: Vec<[f32; 3]> = out.clone();
    while let Some(q) = frontier.pop() {
        for nb in tree.within_radius(&q, radius_m) {
            if !taken[nb.index] {
                taken[nb.index] = true;
                frontier.push(floor[nb.index]);
                out.push(floor[nb.index]);
            }
        }
    }
    out
}

/// Fewer points than this per metre of a footprint cell's height is a
/// sparsely seen surface (a densely seen one at the 2 cm ingest has over 100).
const SPARSE_POINTS_PER_M: f64 = 40.0;

/// `occupied` with every cell next to a `from` cell (8-neighbourhood) set too.
fn reach_from(occupied: &[bool], from: &[bool], grid: &Grid) -> Vec<bool> {
    let mut out = occupied.to_vec();
    for (c, _) in from.iter().enumerate().filter(|(_, &f)| f) {
        let (i, j) = ((c % grid.nx) as i64, (c / grid.nx) as i64);
        for dj in -1..=1 {
            for di in -1..=1 {
                let (a, b) = (i + di, j + dj);
                if a >= 0 && b >= 0 && a < grid.nx as i64 && b < grid.ny as i64 {
                    out[b as usize * grid.nx + a as usize] = true;
                }
            }
        }
    }
    out
}

fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Drops points with fewer than three others within `radius_m`: stray returns
/// come alone or in pairs, while even a far, sparsely scanned surface has a
/// dozen neighbours at 10 cm. One stray left in the air would raise the
/// region's height or widen its footprint past every right candidate.
fn remove_strays(pts: &mut Vec<[f32; 3]>, radius_m: f32) {
    if pts.len() < 4 {
        return;
    }
    let keep = has_neighbours(pts, radius_m, 3);
    let mut k = keep.iter();
    pts.retain(|_| *k.next().unwrap_or(&true));
}

/// Keeps the region's main object: the footprint component with the most points
/// and those within `join_gap_m` of it. A box drawn around a turned machine also
/// catches corners of its neighbours; they would spoil the descriptor and the fit.
fn keep_main_cluster(pts: &mut Vec<[f32; 3]>, cell_m: f64, join_gap_m: f64) {
    if pts.is_empty() {
        return;
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in pts.iter() {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k] as f64);
            hi[k] = hi[k].max(p[k] as f64);
        }
    }
    let grid = Grid::new(lo, hi, cell_m);
    let cells: Vec<usize> = pts
        .iter()
        .map(|p| grid.index(p[0] as f64, p[1] as f64).unwrap_or(0))
        .collect();
    let mut occupied = vec![false; grid.nx * grid.ny];
    let mut per_cell = vec![0u32; grid.nx * grid.ny];
    let (mut z_lo, mut z_hi) = (
        vec![f32::INFINITY; grid.nx * grid.ny],
        vec![f32::NEG_INFINITY; grid.nx * grid.ny],
    );
    for (p, &c) in pts.iter().zip(&cells) {
        occupied[c] = true;
        per_cell[c] += 1;
        z_lo[c] = z_lo[c].min(p[2]);
        z_hi[c] = z_hi[c].max(p[2]);
    }
    // A far surface seen at a grazing angle (a fence panel across the hall) has
    // points a cell or more apart: its sparse cells reach one cell further, so
    // it stays one component rather than specks that each fall below
    // `min_points`. Densely seen surfaces (a neighbour close by) do not reach.
    let sparse: Vec<bool> = (0..occupied.len())
        .map(|c| {
            occupied[c]
                && (per_cell[c] as f64)
                    < SPARSE_POINTS_PER_M * (z_hi[c] - z_lo[c]).max(0.0) as f64 + 1.0
        })
        .collect();
    let occupied = reach_from(&occupied, &sparse, &grid);
    let (label, count) = components(&occupied, &grid);
    if count <= 1 {
        return;
    }
    let mut points_per = vec![0usize; count as usize + 1];
    for &c in &cells {
        points_per[label[c] as usize] += 1;
    }
    let main = (1..=count as usize)
        .max_by_key(|&k| (points_per[k], std::cmp::Reverse(k)))
        .unwrap_or(1);
    let boxes = cell_boxes(&label, count, &grid);
    let reach = (join_gap_m / cell_m).ceil() as usize;
    // Specks (a stray with a neighbour, a glint) never join, however close:
    // a box gap says little next to a turned machine, whose box covers the region.
    let min_points = (points_per[main] / 100).max(20);
    let keep: Vec<bool> = (0..=count as usize)
        .map(|k| match (boxes[k], boxes[main]) {
            (Some(b), Some(m)) => {
                k == main || (points_per[k] >= min_points && b.gap_cells(&m) <= reach)
            }
            _ => false,
        })
        .collect();
    let mut i = 0;
    pts.retain(|_| {
        let k = keep[label[cells[i]] as usize];
        i += 1;
        k
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fence panel seen from across the hall, its points a cell or more
    /// apart, stays with the cell it belongs to; a densely seen neighbour a
    /// few centimetres away does not join.
    #[test]
    fn a_sparsely_seen_panel_stays_with_its_machine() {
        let mut pts = Vec::new();
        for k in 0..300 {
            for h in 0..40 {
                let z = 0.05 * h as f32;
                pts.push([0.01 * k as f32, 0.0, z]); // dense panel along x
                pts.push([0.0, 0.01 * k as f32, z]); // dense panel along y
            }
        }
        let dense = pts.len();
        for k in 0..43 {
            for h in 0..10 {
                // The far panel at x = 3 m: 7 cm between points, as seen grazing.
                pts.push([3.0, 0.07 * k as f32, 0.2 * h as f32]);
            }
        }
        keep_main_cluster(&mut pts, 0.05, 0.25);
        assert_eq!(pts.len(), dense + 430, "the sparse panel was dropped");
        // A speck of a densely seen neighbour 8 cm beside the dense panel (too
        // few points to keep on its own) is still cut off.
        for k in 0..10 {
            for h in 0..10 {
                pts.push([-0.08 - 0.01 * k as f32, 1.5, 0.02 * h as f32]);
            }
        }
        keep_main_cluster(&mut pts, 0.05, 0.25);
        assert_eq!(pts.len(), dense + 430);
    }

    /// A cluster's floor points only find the floor: a patch of floor noise
    /// above the plane's margin, far from the machine under a large box, does
    /// not widen the view (a long conveyor standing diagonally).
    #[test]
    fn a_clusters_floor_noise_does_not_widen_its_view() {
        let mut points = Vec::new();
        for i in 0..120 {
            for j in 0..120 {
                let (x, y) = (i as f32 * 0.05, j as f32 * 0.05);
                // A dense bump of 3.5 cm over 1 × 1 m far from the machine.
                let z = if x > 4.5 && y < 1.0 { 0.035 } else { 0.0 };
                points.push([x, y, z]);
            }
        }
        let floor_points = points.len();
        for i in 0..=60 {
            for k in 0..=20 {
                let (x, z) = (1.0 + i as f32 * 0.05, k as f32 * 0.05);
                points.extend([[x, 3.0, z], [x, 3.5, z]]);
            }
        }
        let cloud = PointCloud::from_points([0.0; 3], points);
        let region = Aabb {
            min: [0.0, 0.0, -0.1],
            max: [6.0, 6.0, 2.0],
        };
        let rc = prepare_cluster(&cloud, &region, &RegionParams::default(), floor_points)
            .expect("a cluster");
        let d = rc.descriptor;
        assert!((d.length_m - 3.0).abs() < 0.1, "{d:?}");
        assert!((d.width_m - 0.5).abs() < 0.1, "{d:?}");
        assert!(rc.floor_found && (rc.floor_z + rc.frame_origin[2]).abs() < 0.01);
        // Counted as the cluster's own, the bump would have joined it.
        let all = prepare_cluster(&cloud, &region, &RegionParams::default(), 0).expect("a cluster");
        assert!(all.descriptor.width_m > 1.0, "{:?}", all.descriptor);
    }
}
