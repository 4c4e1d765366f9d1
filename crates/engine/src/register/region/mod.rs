//! One region of a scan made ready for registration: cropped, the wall through
//! a hand-drawn box ([`walls`]), floor and stray points removed, described by
//! its upright footprint and height.
//!
//! Coordinates are relative to the region's centre (`frame_origin`, cloud-local),
//! so a region of a georeferenced scan works in small `f32` numbers.

mod main_object;
mod specks;
mod walls;

pub use crate::fit::descriptor::{describe, Descriptor};
use crate::segment::planes::{best_plane, Orientation};
use crate::segment::structure::thin;
use main_object::keep_main_object;
use scan2twin_geom::cloud::filters::has_neighbours;
use scan2twin_geom::cloud::kdtree::KdTree;
use scan2twin_geom::cloud::{Aabb, PointCloud};
use specks::drop_specks;
pub use walls::WallParams;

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
    /// ones are a neighbour's corner caught by a rough region, unless they lie
    /// wholly inside the region box ([`main_object`]). Default 0.25.
    pub join_gap_m: f64,
    /// Parts standing wholly inside the region box belong to its object: the
    /// box was drawn around one object, so what a rough box cut is a
    /// neighbour's and what it holds whole is the object's. Tracking turns it
    /// off for the boxes it computes around what a claimed cluster left (a
    /// facility's own points stand inside those). Default true.
    pub keep_inside_box: bool,
    /// A footprint component whose points come this close to a side of the
    /// region box was cut by it: a neighbour's corner, not a part of the
    /// object (m). Default 0.03.
    pub cut_by_box_m: f32,
    /// Fewer points than this per metre of a footprint cell's height is a
    /// sparsely seen surface (a densely seen one at the 2 cm ingest has over
    /// 100; points per m). Default 40.
    pub sparse_points_per_m: f64,
    /// Points of the floor band the floor plane is fitted to, at most (evenly
    /// thinned). Default 20 000.
    pub floor_fit_points: usize,
    /// The floor plane may tilt this much from horizontal (degrees). Default 2.
    pub floor_max_tilt_deg: f64,
    /// A point this close to a floor plane hypothesis supports it (m); the
    /// region's own, finer than segmentation's `plane_inlier_m`. Default 0.01.
    pub floor_inlier_m: f64,
    /// RANSAC hypotheses of the floor plane. Default 200.
    pub floor_iterations: usize,
    /// A floor plane needs at least this many supporting points. Default 50.
    pub floor_min_inliers: usize,
    /// Seed of the floor plane's RANSAC. Default 7.
    pub floor_seed: u64,
    /// A group of strays that kept each other is a speck, and dropped, when it
    /// has fewer points than the region's divided by this … Default 400.
    pub speck_divisor: usize,
    /// … or fewer than this many points. Default 12.
    pub speck_min_points: usize,
    /// Walls through a region drawn by hand ([`walls`]).
    pub walls: WallParams,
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
            keep_inside_box: true,
            cut_by_box_m: 0.03,
            sparse_points_per_m: 40.0,
            floor_fit_points: 20_000,
            floor_max_tilt_deg: 2.0,
            floor_inlier_m: 0.01,
            floor_iterations: 200,
            floor_min_inliers: 50,
            floor_seed: 7,
            speck_divisor: 400,
            speck_min_points: 12,
            walls: WallParams::default(),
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
    pub fn floor(&self) -> crate::register::score::Floor {
        crate::register::score::Floor {
            z_m: self.floor_z,
            found: self.floor_found,
        }
    }
}

/// Crops `cloud` to `region` (world corners) and prepares the points: a
/// region drawn around a machine may catch a neighbour's corner, so only the
/// main object, what stands close to it and what stands wholly inside the box
/// are kept ([`main_object`]). `None` when the region holds no object
/// points.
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
    let floor_count = floor_only.unwrap_or(0);
    let (mut pts, mut from_floor) = crop(cloud, &local, floor_count);
    if params.remove_floor && main_only && params.walls.enabled {
        drop_walls(cloud, &local, &params.walls, &mut pts, &mut from_floor);
    }
    if pts.is_empty() {
        return None;
    }
    let (floor_z, floor_found) = drop_floor(&mut pts, &mut from_floor, params);
    if floor_count > 0 && floor_found {
        pts = attached_to_cluster(&pts, &from_floor, params.stray_radius_m);
    } else if floor_count > 0 {
        // No floor plane to measure from: the floor's points all go.
        let mut floor = from_floor.iter();
        pts.retain(|_| !floor.next().copied().unwrap_or(false));
    }
    remove_strays(&mut pts, params.stray_radius_m);
    // Groups of strays that kept each other (a few points in the air beside a scanner).
    let speck = (pts.len() / params.speck_divisor).max(params.speck_min_points);
    drop_specks(&mut pts, params.stray_radius_m, speck);
    if params.remove_floor && main_only {
        let half = [
            (local.max[0] - local.min[0]) as f32 / 2.0,
            (local.max[1] - local.min[1]) as f32 / 2.0,
        ];
        let box_xy = params
            .keep_inside_box
            .then_some(([-half[0], -half[1]], half));
        keep_main_object(&mut pts, box_xy, params);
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

/// Drops the points (relative to `local`'s centre) that lie on a wall through
/// the box ([`walls`]), with their flags.
fn drop_walls(
    cloud: &PointCloud,
    local: &Aabb,
    params: &WallParams,
    pts: &mut Vec<[f32; 3]>,
    from_floor: &mut Vec<bool>,
) {
    let walls = walls::walls_through(cloud, local, params);
    if walls.is_empty() {
        return;
    }
    let c = local.center();
    let off_walls = |p: &[f32; 3]| {
        let xy = [p[0] as f64 + c[0], p[1] as f64 + c[1]];
        walls.iter().all(|w| w.distance(xy) > params.margin_m)
    };
    let keep: Vec<bool> = pts.iter().map(off_walls).collect();
    let before = pts.len();
    let mut k = keep.iter();
    pts.retain(|_| k.next().copied().unwrap_or(true));
    let mut k = keep.iter();
    from_floor.retain(|_| k.next().copied().unwrap_or(true));
    tracing::debug!(
        walls = walls.len(),
        dropped = before - pts.len(),
        "wall points dropped from a region"
    );
}

/// The points of `cloud` inside `local` (cloud-local box), relative to its
/// centre, and for each whether it is one of the first `floor_count` (the floor's).
fn crop(cloud: &PointCloud, local: &Aabb, floor_count: usize) -> (Vec<[f32; 3]>, Vec<bool>) {
    let c = local.center();
    let frame = [c[0] as f32, c[1] as f32, c[2] as f32];
    let (lo, hi) = (local.min.map(|v| v as f32), local.max.map(|v| v as f32));
    cloud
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
        .unzip()
}

/// Finds the floor plane among the points near the lowest (when
/// [`RegionParams::remove_floor`]) and drops the points on it with their
/// flags; the floor height, and whether a plane was found (else the lowest point's).
fn drop_floor(
    pts: &mut Vec<[f32; 3]>,
    from_floor: &mut Vec<bool>,
    params: &RegionParams,
) -> (f64, bool) {
    let min_z = pts.iter().map(|p| p[2]).fold(f32::INFINITY, f32::min) as f64;
    let (mut floor_z, mut floor_found) = (min_z, false);
    if params.remove_floor {
        let band: Vec<usize> = (0..pts.len())
            .filter(|&i| (pts[i][2] as f64) <= min_z + params.floor_band_m)
            .collect();
        let band = thin(band, params.floor_fit_points);
        let horizontal = Orientation::Horizontal {
            max_tilt_deg: params.floor_max_tilt_deg,
        };
        if let Some(plane) = best_plane(
            pts,
            &band,
            horizontal,
            params.floor_inlier_m,
            params.floor_iterations,
            params.floor_min_inliers,
            params.floor_seed,
        ) {
            floor_found = true;
            floor_z = plane.z_at(0.0, 0.0);
            let (mut kept, mut flags) = (Vec::with_capacity(pts.len()), Vec::new());
            for (p, &f) in pts.iter().zip(from_floor.iter()) {
                if plane.distance(*p) > params.floor_margin_m {
                    kept.push(*p);
                    flags.push(f);
                }
            }
            *pts = kept;
            *from_floor = flags;
        }
    }
    (floor_z, floor_found)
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

#[cfg(test)]
mod tests {
    use super::*;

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
