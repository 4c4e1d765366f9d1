//! Step 3 of tracking: was a missing facility's former place seen empty, or not seen?
//!
//! A facility counts as `removed` only when the scan saw through its former
//! place. With scanner stations known, every station gets a range image (the
//! nearest return per angular bin); a sample of the model's surface at the old
//! pose is *seen through* when a station's ray towards it returned from well
//! beyond it, *blocked* when it returned well before it (something in front),
//! *occupied* when it returned at the sample (a surface is there), and unknown
//! without a return (out of range, sky). The place is empty when most samples
//! are seen through and almost none are occupied.
//!
//! Without stations the floor decides: the old footprint is empty when the floor
//! inside it was seen in most cells and hardly any object points stand on it.

use super::crop::CropIndex;
use crate::register::bank::ModelEntry;
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::Pose;

/// Settings of the visibility test, with defaults for terrestrial scans.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VisibilityParams {
    /// Angular bin of the range images (degrees). Default 0.5.
    pub bin_deg: f64,
    /// A return this much beyond / before a sample passes / blocks it (m). Default 0.15.
    pub range_tolerance_m: f64,
    /// Stations farther than this from a sample say nothing about it (m). Default 40.
    pub max_range_m: f64,
    /// Samples this close above the model's base are not tested (floor contact). Default 0.1.
    pub floor_clearance_m: f64,
    /// Model samples tested, at most. Default 400.
    pub max_samples: usize,
    /// The place is empty when at least this share of the samples is seen through … Default 0.5.
    pub min_seen_through: f64,
    /// … and at most this share is occupied. Default 0.1.
    pub max_occupied: f64,
    /// Without stations: footprint cell (m). Default 0.2.
    pub floor_cell_m: f64,
    /// Without stations: a cell is occupied with at least this many points on it. Default 3.
    pub floor_min_object_points: usize,
    /// Without stations: a point within this of the old base is floor (m). Default 0.05.
    pub floor_band_m: f64,
    /// Without stations: the scan is read in the old place's world box grown by this (m). Default 0.1.
    pub floor_crop_grow_m: f64,
}

impl Default for VisibilityParams {
    fn default() -> Self {
        VisibilityParams {
            bin_deg: 0.5,
            range_tolerance_m: 0.15,
            max_range_m: 40.0,
            floor_clearance_m: 0.1,
            max_samples: 400,
            min_seen_through: 0.5,
            max_occupied: 0.1,
            floor_cell_m: 0.2,
            floor_min_object_points: 3,
            floor_band_m: 0.05,
            floor_crop_grow_m: 0.1,
        }
    }
}

/// What the scan says about a former place.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlaceEvidence {
    pub samples: usize,
    pub seen_through: usize,
    pub blocked: usize,
    pub occupied: usize,
    /// Seen empty: the facility is gone.
    pub empty: bool,
}

use serde::Serialize;

pub use scan2twin_geom::cloud::range_images::RangeImages;

/// Model samples at the old pose that a scan could test (cloud-local), strided.
fn place_samples(
    samples: &[[f32; 3]],
    entry: &ModelEntry,
    old: &Pose,
    origin: [f64; 3],
    params: &VisibilityParams,
) -> Vec<[f64; 3]> {
    let above: Vec<&[f32; 3]> = samples
        .iter()
        .filter(|s| s[2] as f64 >= entry.min[2] + params.floor_clearance_m)
        .collect();
    let stride = above.len().div_ceil(params.max_samples.max(1)).max(1);
    above
        .into_iter()
        .step_by(stride)
        .map(|s| {
            let w = old.apply([s[0] as f64, s[1] as f64, s[2] as f64]);
            [w[0] - origin[0], w[1] - origin[1], w[2] - origin[2]]
        })
        .collect()
}

/// Judges the former place of a model (its `samples`, model frame) at `old`
/// against the stations' range images.
pub fn judge_by_rays(
    images: &RangeImages,
    samples: &[[f32; 3]],
    entry: &ModelEntry,
    old: &Pose,
    origin: [f64; 3],
    params: &VisibilityParams,
) -> PlaceEvidence {
    let pts = place_samples(samples, entry, old, origin, params);
    let tol = params.range_tolerance_m;
    let (mut through, mut blocked, mut occupied) = (0, 0, 0);
    for q in &pts {
        let (mut t, mut b, mut o) = (false, false, false);
        for k in 0..images.len() {
            let Some(look) = images.look(k, *q) else {
                continue;
            };
            let r = look.range_m;
            if r > params.max_range_m {
                continue;
            }
            let Some(got) = look.returned_m else {
                continue;
            };
            if got > r + tol {
                t = true;
            } else if got < r - tol {
                b = true;
            } else {
                o = true;
            }
        }
        if o {
            occupied += 1;
        } else if t {
            through += 1;
        } else if b {
            blocked += 1;
        }
    }
    let n = pts.len();
    let empty = n > 0
        && through as f64 >= params.min_seen_through * n as f64
        && occupied as f64 <= params.max_occupied * n as f64;
    PlaceEvidence {
        samples: n,
        seen_through: through,
        blocked,
        occupied,
        empty,
    }
}

/// Without stations: floor seen inside the old footprint and nothing standing on it.
///
/// The footprint is the model's own: the floor cells under its `samples`
/// (model frame), not its box, so a neighbour reaching into the box of an
/// L-shaped cell or an open rack does not count. A cell is floor when a point
/// lies within `floor_band_m` of the old base, occupied when at least
/// `floor_min_object_points` stand above the floor clearance and below the
/// model's top (a stray point or a cable is not a machine). Empty when the floor
/// was seen in at least `min_seen_through` of the cells and at most
/// `max_occupied` of them are occupied — the same shares the rays use.
pub fn judge_by_floor(
    cloud: &PointCloud,
    index: &CropIndex,
    samples: &[[f32; 3]],
    entry: &ModelEntry,
    old: &Pose,
    params: &VisibilityParams,
) -> PlaceEvidence {
    let bounds = super::boxes::world_box(entry, old);
    let cell = params.floor_cell_m.max(0.01);
    let nx = (((entry.max[0] - entry.min[0]) / cell).ceil() as usize).max(1);
    let ny = (((entry.max[1] - entry.min[1]) / cell).ceil() as usize).max(1);
    let cell_of = |x: f64, y: f64| -> Option<usize> {
        let (u, v) = ((x - entry.min[0]) / cell, (y - entry.min[1]) / cell);
        (u >= 0.0 && v >= 0.0 && u < nx as f64 && v < ny as f64)
            .then(|| v as usize * nx + u as usize)
    };
    let mut footprint = vec![false; nx * ny];
    for s in samples {
        if let Some(c) = cell_of(s[0] as f64, s[1] as f64) {
            footprint[c] = true;
        }
    }
    if samples.is_empty() {
        footprint.iter_mut().for_each(|f| *f = true);
    }
    let (mut floor, mut object) = (vec![false; nx * ny], vec![0usize; nx * ny]);
    let model_from_world = old.inverse();
    for i in index.indices(cloud, &bounds.expanded(params.floor_crop_grow_m)) {
        let m = model_from_world.apply(cloud.world(i));
        let Some(c) = cell_of(m[0], m[1]) else {
            continue;
        };
        let h = m[2] - entry.min[2];
        if h.abs() <= params.floor_band_m {
            floor[c] = true;
        } else if h > params.floor_clearance_m && m[2] <= entry.max[2] {
            object[c] += 1;
        }
    }
    let cells: Vec<usize> = (0..nx * ny).filter(|&c| footprint[c]).collect();
    let n = cells.len();
    let seen = cells.iter().filter(|&&c| floor[c]).count();
    let occupied = cells
        .iter()
        .filter(|&&c| object[c] >= params.floor_min_object_points)
        .count();
    PlaceEvidence {
        samples: n,
        seen_through: seen,
        blocked: 0,
        occupied,
        empty: n > 0
            && seen as f64 >= params.min_seen_through * n as f64
            && occupied as f64 <= params.max_occupied * n as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scan2twin_geom::cloud::SensorOrigin;

    /// A wall of points at x = `x_m` seen from the origin, as one station's scan.
    fn wall(x_m: f32, extra: &[[f32; 3]]) -> PointCloud {
        let mut pts = Vec::new();
        for i in 0..200 {
            for j in 0..100 {
                pts.push([x_m, -5.0 + i as f32 * 0.05, j as f32 * 0.05]);
            }
        }
        pts.extend_from_slice(extra);
        let n = pts.len();
        let mut cloud = PointCloud::from_points([0.0; 3], pts);
        cloud.sensor_origins = vec![SensorOrigin {
            position: [0.0, 0.0, 1.0],
            world_from_sensor: None,
            points: 0..n,
        }];
        cloud
    }

    fn cube() -> (ModelEntry, Vec<[f32; 3]>) {
        let entry = crate::track::tests::cube_entry();
        let mut s = Vec::new();
        for i in 0..10 {
            for j in 0..10 {
                let (u, v) = (-0.5 + i as f32 * 0.1, j as f32 * 0.1 + 0.05);
                s.push([-0.5, u, v]);
                s.push([0.5, u, v]);
            }
        }
        (entry, s)
    }

    fn judge(cloud: &PointCloud) -> PlaceEvidence {
        let params = VisibilityParams::default();
        let images = RangeImages::build(cloud, params.bin_deg).expect("stations");
        let (entry, samples) = cube();
        let old = Pose::from_xyz_yaw([5.0, 0.0, 0.0], 0.0);
        judge_by_rays(&images, &samples, &entry, &old, cloud.origin, &params)
    }

    #[test]
    fn a_place_seen_through_is_empty() {
        let e = judge(&wall(10.0, &[]));
        assert!(e.empty, "{e:?}");
    }

    #[test]
    fn a_place_behind_an_obstacle_is_not_empty() {
        // A screen at x = 2 in front of the old place.
        let mut screen = Vec::new();
        // As dense in angle as the wall behind it (a scan's step is angular).
        for i in 0..300 {
            for j in 0..300 {
                screen.push([2.0, -1.5 + i as f32 * 0.01, j as f32 * 0.01]);
            }
        }
        let e = judge(&wall(10.0, &screen));
        assert!(!e.empty && e.blocked > e.seen_through, "{e:?}");
    }

    #[test]
    fn a_place_still_occupied_is_not_empty() {
        // Its front face is still there.
        let mut face = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                face.push([4.5, -0.5 + i as f32 * 0.025, j as f32 * 0.025]);
            }
        }
        let e = judge(&wall(10.0, &face));
        assert!(!e.empty, "{e:?}");
    }

    #[test]
    fn no_return_says_nothing() {
        // Only a wall beside the line of sight: the old place's rays got no return.
        let mut cloud = wall(10.0, &[]);
        cloud.points.retain(|p| p[1] > 3.0);
        let n = cloud.points.len();
        cloud.sensor_origins[0].points = 0..n;
        let e = judge(&cloud);
        assert!(!e.empty && e.seen_through == 0, "{e:?}");
    }

    /// A merged scan (no stations): the floor around (5, 0) and `extra` points.
    fn floor_judged(extra: &[[f32; 3]]) -> PlaceEvidence {
        let mut pts = Vec::new();
        for i in 0..60 {
            for j in 0..60 {
                pts.push([3.5 + i as f32 * 0.05, -1.5 + j as f32 * 0.05, 0.0]);
            }
        }
        pts.extend_from_slice(extra);
        let cloud = PointCloud::from_points([0.0; 3], pts);
        let index = CropIndex::build(&cloud, 1.0);
        let (entry, samples) = cube();
        let old = Pose::from_xyz_yaw([5.0, 0.0, 0.0], 0.0);
        judge_by_floor(
            &cloud,
            &index,
            &samples,
            &entry,
            &old,
            &VisibilityParams::default(),
        )
    }

    #[test]
    fn without_stations_a_bare_floor_is_empty_even_with_stray_points() {
        let strays = [[4.5, 0.0, 0.5], [5.5, 0.3, 0.7], [4.52, -0.4, 0.2]];
        let e = floor_judged(&strays);
        assert!(e.empty && e.samples > 0, "{e:?}");
    }

    #[test]
    fn without_stations_a_standing_machine_is_not_empty() {
        let mut faces = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                let (u, v) = (-0.5 + i as f32 * 0.05, 0.1 + j as f32 * 0.045);
                faces.push([4.5, u, v]);
                faces.push([5.5, u, v]);
            }
        }
        let e = floor_judged(&faces);
        assert!(!e.empty, "{e:?}");
    }
}
