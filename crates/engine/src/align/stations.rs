//! Station alignment: each station of a rescan settled on the site map before
//! anything is tracked.
//!
//! An AGV's SLAM (or a survey registered station by station) places each of
//! its stops with an error that grows along its path: by the end of a hall a
//! few centimetres and tenths of a degree. Within one stop the points are
//! rigid — the lidar measured them together — so the map is piecewise rigid,
//! one piece per station. Site alignment moved the scan as a whole; here each
//! station's points are refined once more, alone, by robust upright GICP onto
//! the last layout's site map (walls, columns and everything else the last scan
//! saw — what moved since falls out of the shrinking correspondence distance),
//! and moved by what that finds. Tracking then sees a straight map, and a
//! machine's move is measured against the building, not against the drift.
//!
//! A station whose points the map does not explain better after the fit, or
//! whose correction exceeds what a map plausibly drifts, keeps its points: the
//! later steps (settling, local alignment) handle it. A correction within the
//! noise is not applied, so a tripod scan stays exactly as it was read.
//!
//! The stations are then judged together ([`super::station_path`]): a fit its
//! path window's median contradicts is replaced by that median, and when
//! nearly every station agrees with the scan's common correction the map is
//! straight and nothing is moved.
//!
//! On by default (`[align.stations] enabled`). Measured on
//! `benches/rescan.rs --seeds 2 --align-stations` (sessions 20–21, bench
//! profile): the drift it finds is right (agv_drift seed 1: the last stop
//! 5.2 cm and 0.30° against a simulated 5.0 cm and 0.30°); agv_drift 0/2 →
//! 1/2 (seed 2: one false `appeared`), and every other kind as right as with
//! it off: identical, tls, merged, agv, own_frame (site frame within 7.9 mm),
//! people_tls, people_agv, half and formats 2/2 each (approximate 0/2 either
//! way: its misses are tracking's, not alignment's). What is left: the
//! streaming ingest gives a voxel seen by several stations to the one that saw
//! most of it, with the centroid of all, so a station's points are not wholly
//! its own.

use nalgebra::{Isometry3, Translation3, Vector3};

use super::fine::refine_upright;
use super::static_surface::StaticSurface;
use super::station_path::{is_straight, reconcile_path, PathTolerance, StationShift};
use super::AlignParams;
use crate::fit::bank::ModelBank;
use crate::fit::icp;
use crate::fit::prepared::{PrepareParams, PreparedCloud};
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::{Layout, Pose};

/// Settings of station alignment (`[align.stations]`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StationParams {
    /// Settle each station of a multi-station rescan on the site map. Default
    /// true (the module doc has the figures).
    pub enabled: bool,
    /// Correspondence distances of the fit, coarse to fine (m); the last is
    /// below a creeping machine's few centimetres. Default [0.15, 0.08, 0.04].
    pub distances_m: [f64; 3],
    /// A station needs at least this many points above the floor band's
    /// bottom, after the fit's voxel grid. Default 500.
    pub min_points: usize,
    /// At most this many of them are fitted (evenly strided). Default 8 000.
    pub max_points: usize,
    /// The fitted station must have at least this share of its points within
    /// `explained_m` of the map, and no fewer than before the fit. Default 0.3.
    pub min_explained: f64,
    /// The distance for that: about the map's cell, as the map holds one
    /// column of points per cell (m). Default 0.1.
    pub explained_m: f64,
    /// A correction that moves the station's position farther than this, or
    /// turns it more than `max_turn_deg`, is no drift: the points stay (m). Default 0.3.
    pub max_shift_m: f64,
    /// Default 1.0.
    pub max_turn_deg: f64,
    /// Corrections below this shift and `min_turn_deg` are noise, not applied (m). Default 0.004.
    pub min_shift_m: f64,
    /// Default 0.02.
    pub min_turn_deg: f64,
    /// A station's correction farther than this at its position from the median
    /// of its path window is a fit gone astray: the median is taken; and when
    /// every station is within this of the scan's common correction, the map is
    /// straight and none is applied ([`super::station_path`]) (m). Default 0.015.
    pub path_agree_m: f64,
    /// The same in heading (degrees). Default 0.1.
    pub path_agree_deg: f64,
    /// The path window: the stations up to this many before and after one, in
    /// the file's order. Default 3.
    pub path_half_window: usize,
    /// The map is straight when at least this share of the stations agree with
    /// the scan's common correction (within `path_agree_*`). Default 0.8.
    pub straight_share: f64,
}

impl Default for StationParams {
    fn default() -> Self {
        StationParams {
            enabled: true,
            distances_m: [0.15, 0.08, 0.04],
            min_points: 500,
            max_points: 8000,
            min_explained: 0.3,
            explained_m: 0.1,
            max_shift_m: 0.3,
            max_turn_deg: 1.0,
            min_shift_m: 0.004,
            min_turn_deg: 0.02,
            path_agree_m: 0.015,
            path_agree_deg: 0.1,
            path_half_window: 3,
            straight_share: 0.8,
        }
    }
}

/// Settles every station of `cloud` (already in the site frame) on the
/// facilities and the site map of `site` (module doc), and says what it did per
/// station. Nothing when disabled, for a scan of one station, or a layout
/// without a site map.
pub fn settle_stations(
    cloud: &mut PointCloud,
    site: &Layout,
    bank: &ModelBank,
    params: &AlignParams,
) -> Vec<StationShift> {
    let p = &params.stations;
    if !p.enabled || cloud.sensor_origins.len() < 2 {
        return Vec::new();
    }
    let Some(map) = site.site_map.as_ref() else {
        return Vec::new();
    };
    let Some(target) = StaticSurface::of(site, map, bank, params.map.step_m, params.target_voxel_m)
    else {
        return Vec::new();
    };
    // What stands between the floor and the surface's top (a ceiling stays
    // out): the stations' points in that band are fitted.
    let band_z = [map.floor_z_m + params.band_m[0], target.top_z];
    let mut fits: Vec<Option<StationShift>> = (0..cloud.sensor_origins.len())
        .map(|k| fit_station(cloud, k, &target, band_z, params))
        .collect();
    let positions: Vec<[f64; 3]> = cloud.sensor_origins.iter().map(|s| s.position).collect();
    let tol = PathTolerance {
        agree_m: p.path_agree_m,
        agree_deg: p.path_agree_deg,
        half_window: p.path_half_window,
        straight_share: p.straight_share,
    };
    let replaced = reconcile_path(&mut fits, &positions, tol);
    if !replaced.is_empty() {
        tracing::debug!(stations = ?replaced, "station fits their path window contradicts: its median taken");
    }
    let straight = is_straight(&fits, &positions, tol);
    if straight {
        tracing::debug!(
            "nearly every station agrees with the scan's common correction: the map is straight"
        );
    }
    let mut out = Vec::new();
    for mut shift in fits.into_iter().flatten() {
        let k = shift.station;
        if shift.from_neighbours {
            judge(&mut shift, positions[k], p);
        }
        shift.applied &= !straight;
        if shift.applied {
            move_station(cloud, k, &shift.correction);
        }
        tracing::debug!(
            station = k,
            shift_m = shift.shift_m,
            yaw_deg = shift.correction.yaw_deg(),
            explained_before = shift.explained_before,
            explained = shift.explained,
            from_neighbours = shift.from_neighbours,
            applied = shift.applied,
            "station settled on the site map"
        );
        out.push(shift);
    }
    let applied = out.iter().filter(|s| s.applied).count();
    if applied > 0 {
        let worst = out
            .iter()
            .filter(|s| s.applied)
            .map(|s| s.shift_m)
            .fold(0.0, f64::max);
        tracing::info!(
            stations = out.len(),
            corrected = applied,
            worst_shift_m = worst,
            "stations settled on the site map (a drifting map straightened)"
        );
    }
    out
}

/// The fit of station `k`'s points within the heights `band_z` onto `target`,
/// and whether it is to be applied; `None` for a station with too few points.
fn fit_station(
    cloud: &PointCloud,
    k: usize,
    target: &StaticSurface,
    band_z: [f64; 2],
    params: &AlignParams,
) -> Option<StationShift> {
    let p = &params.stations;
    let station = &cloud.sensor_origins[k];
    let o_t = Vector3::from(target.origin);
    let to_target = Vector3::from(cloud.origin) - o_t;
    let points: Vec<[f32; 3]> = cloud.points[station.points.clone()]
        .iter()
        .filter(|q| {
            let z = q[2] as f64 + cloud.origin[2];
            z >= band_z[0] && z <= band_z[1]
        })
        .map(|q| {
            let l = Vector3::new(q[0] as f64, q[1] as f64, q[2] as f64) + to_target;
            [l.x as f32, l.y as f32, l.z as f32]
        })
        .collect();
    let source = PreparedCloud::new(
        &points,
        None,
        &PrepareParams {
            voxel_m: params.source_voxel_m,
            ..Default::default()
        },
    )
    .strided_source(p.max_points);
    if source.points.len() < p.min_points {
        return None;
    }
    let identity = Isometry3::identity();
    let (before, _) = icp::evaluate(&source.points, &target.surface, &identity, p.explained_m);
    let fit = refine_upright(
        &source,
        &target.surface,
        &identity,
        &p.distances_m,
        p.explained_m,
    );
    let world = Translation3::from(o_t) * fit.local * Translation3::from(-o_t);
    let mut shift = StationShift {
        station: k,
        correction: Pose(world),
        shift_m: 0.0,
        explained_before: before,
        explained: fit.explained,
        applied: false,
        from_neighbours: false,
    };
    judge(&mut shift, station.position, p);
    Some(shift)
}

/// Sets `shift_m` and whether the correction is applied: the map explains the
/// station at least as well after it, it is plausible drift, and beyond the noise.
fn judge(shift: &mut StationShift, at: [f64; 3], p: &StationParams) {
    let moved = shift.correction.apply(at);
    shift.shift_m = (0..3)
        .map(|i| (moved[i] - at[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    let turn_deg = shift.correction.yaw_deg().abs();
    // A correction taken from the path window is judged by its neighbours' fits.
    let better = shift.from_neighbours
        || (shift.explained >= p.min_explained && shift.explained >= shift.explained_before);
    let plausible = shift.shift_m <= p.max_shift_m && turn_deg <= p.max_turn_deg;
    let beyond_noise = shift.shift_m >= p.min_shift_m || turn_deg >= p.min_turn_deg;
    shift.applied = better && plausible && beyond_noise;
}

/// Moves station `k`'s points, normals and pose by the world `correction`.
fn move_station(cloud: &mut PointCloud, k: usize, correction: &Pose) {
    let range = cloud.sensor_origins[k].points.clone();
    let origin = Vector3::from(cloud.origin);
    let iso = correction.0;
    for q in &mut cloud.points[range.clone()] {
        let w = iso
            * nalgebra::Point3::from(Vector3::new(q[0] as f64, q[1] as f64, q[2] as f64) + origin);
        let l = w.coords - origin;
        *q = [l.x as f32, l.y as f32, l.z as f32];
    }
    if let Some(normals) = &mut cloud.normals {
        for n in &mut normals[range] {
            let r = iso.rotation * Vector3::new(n[0] as f64, n[1] as f64, n[2] as f64);
            *n = [r.x as f32, r.y as f32, r.z as f32];
        }
    }
    let s = &mut cloud.sensor_origins[k];
    s.position = correction.apply(s.position);
    if let Some(rows) = &s.world_from_sensor {
        s.world_from_sensor = Some(correction.compose(&Pose::from_rows(rows)).to_rows());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::align::site_map_of;
    use crate::fit::sources::MemorySamples;
    use scan2twin_geom::cloud::SensorOrigin;

    /// A 20 × 12 m hall 5 m high (floor, four walls, three machines as boxes),
    /// sampled every `step_m` from `offset_m` on.
    fn hall(step_m: f64, offset_m: f64) -> Vec<[f64; 3]> {
        let mut out = Vec::new();
        let range = |a: f64, b: f64| {
            let n = ((b - a - offset_m) / step_m).floor() as usize;
            (0..=n).map(move |i| a + offset_m + i as f64 * step_m)
        };
        for x in range(0.0, 20.0) {
            for y in range(0.0, 12.0) {
                out.push([x, y, 0.0]);
            }
            for z in range(0.0, 5.0) {
                out.push([x, 0.0, z]);
                out.push([x, 12.0, z]);
            }
        }
        for y in range(0.0, 12.0) {
            for z in range(0.0, 5.0) {
                out.push([0.0, y, z]);
                out.push([20.0, y, z]);
            }
        }
        for (cx, cy, w, d, h) in [
            (4.0, 4.0, 2.0, 1.0, 1.5),
            (10.0, 8.0, 1.5, 1.5, 2.0),
            (16.0, 3.0, 3.0, 1.2, 1.2),
        ] {
            for x in range(cx - w / 2.0, cx + w / 2.0) {
                for z in range(0.0, h) {
                    out.push([x, cy - d / 2.0, z]);
                    out.push([x, cy + d / 2.0, z]);
                }
                for y in range(cy - d / 2.0, cy + d / 2.0) {
                    out.push([x, y, h]);
                }
            }
            for y in range(cy - d / 2.0, cy + d / 2.0) {
                for z in range(0.0, h) {
                    out.push([cx - w / 2.0, y, z]);
                    out.push([cx + w / 2.0, y, z]);
                }
            }
        }
        out
    }

    fn cloud_of(points: &[[f64; 3]]) -> PointCloud {
        PointCloud::from_points(
            [100.0, 200.0, 10.0],
            points
                .iter()
                .map(|p| {
                    [
                        (p[0] - 100.0) as f32,
                        (p[1] - 200.0) as f32,
                        (p[2] - 10.0) as f32,
                    ]
                })
                .collect(),
        )
    }

    #[test]
    fn a_drifted_station_is_put_back_and_a_straight_one_left_exactly_as_read() {
        let params = AlignParams {
            stations: StationParams {
                enabled: true,
                ..StationParams::default()
            },
            ..AlignParams::default()
        };
        let first = cloud_of(&hall(0.05, 0.0));
        let site = Layout {
            site_map: site_map_of(&first, None, &params.map),
            ..Layout::default()
        };
        assert!(site.site_map.is_some(), "the hall has a floor");
        // The rescan: another sampling; the stops at x < 10 m are straight, the
        // others were put 3 cm and 0.2° off by the map.
        let truth: Vec<[f64; 3]> = hall(0.05, 0.021);
        let (left, right): (Vec<_>, Vec<_>) = truth.iter().partition(|p| p[0] < 10.0);
        let drift = Pose::from_xyz_yaw([0.0, 0.0, 0.0], 0.2)
            .compose(&Pose::from_xyz_yaw([0.025, -0.015, 0.0], 0.0));
        let at = [15.0, 6.0, 1.5];
        let about = |p: [f64; 3]| {
            let d = drift.apply([p[0] - at[0], p[1] - at[1], p[2] - at[2]]);
            [d[0] + at[0], d[1] + at[1], d[2] + at[2]]
        };
        let drifted: Vec<[f64; 3]> = right.iter().map(|p| about(*p)).collect();
        let mut all: Vec<[f64; 3]> = left.clone();
        all.extend(&drifted);
        let mut cloud = cloud_of(&all);
        cloud.sensor_origins = vec![
            SensorOrigin {
                position: [5.0, 6.0, 1.5],
                world_from_sensor: None,
                points: 0..left.len(),
            },
            SensorOrigin {
                position: about(at),
                world_from_sensor: None,
                points: left.len()..all.len(),
            },
        ];
        let read = cloud.clone();
        // No library model: the map alone (walls, and the boxes as dummies would be).
        let bank = ModelBank::new(Vec::new(), Box::new(MemorySamples(Default::default())));
        let shifts = settle_stations(&mut cloud, &site, &bank, &params);
        assert_eq!(shifts.len(), 2, "{shifts:?}");
        assert!(
            !shifts[0].applied,
            "the straight stop is noise: {:?}",
            shifts[0]
        );
        assert_eq!(cloud.points[..left.len()], read.points[..left.len()]);
        assert!(shifts[1].applied, "{:?}", shifts[1]);
        // Every point of the drifted stop back within 5 mm of the truth.
        let worst_m = right
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let q = cloud.world(left.len() + i);
                ((q[0] - t[0]).powi(2) + (q[1] - t[1]).powi(2) + (q[2] - t[2]).powi(2)).sqrt()
            })
            .fold(0.0, f64::max);
        assert!(worst_m < 0.005, "worst {:.1} mm", worst_m * 1e3);
    }
}
