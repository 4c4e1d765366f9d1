//! Floor and ceiling heights of a scan, by how much of the plan a level covers.
//!
//! A floor is the lowest level surface that spreads over the plan; counting
//! points instead of plan cells is fooled by what a scanner samples densely —
//! a ceiling right above it, or the ring a 2-D lidar's horizontal sweep leaves
//! on the walls at its own height (PCL's room scans hold 20 000 points in one
//! 5 cm band of walls, against 5 500 on the floor). So each 5 cm height band
//! is scored by the distinct `PLAN_CELL_M` cells its points fall in.

use std::collections::HashSet;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::segment::planes::{best_plane, Orientation};
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::Pose;

/// At most ~500 000 of `cloud`'s points, evenly strided (enough for levels).
pub(super) fn sample_of(cloud: &PointCloud) -> Vec<[f32; 3]> {
    let stride = cloud.len().div_ceil(500_000).max(1);
    cloud.points.iter().step_by(stride).copied().collect()
}

/// Height bands (m).
const BAND_M: f64 = 0.05;
/// Plan cells a band's cover is counted in (m).
const PLAN_CELL_M: f64 = 0.25;
/// A level covers at least this share of the most covering band's cells.
const COVER_SHARE: f64 = 0.3;

/// The floor of `points` (x, y, z in one frame, a stride of the scan is
/// enough): the lowest band covering at least 30 % as many plan cells as the
/// most covering one, refined to the mean height of its points and its upper
/// neighbour's. `None` without points.
pub fn floor_height(points: &[[f32; 3]]) -> Option<f64> {
    level_height(points, false)
}

/// The ceiling of `points` when one stands at least `min_above_m` over
/// `floor_z` (the highest band covering 30 % of what the most covering one
/// does), else `None` (an open hall's roof out of the scanner's reach).
pub fn ceiling_height(points: &[[f32; 3]], floor_z: f64, min_above_m: f64) -> Option<f64> {
    level_height(points, true).filter(|c| *c > floor_z + min_above_m)
}

/// The unit normal (z up) of the floor of `points` near `floor_z`: RANSAC over
/// the points within 0.5 m of it, the plane at most 5° from level, refined by
/// least squares on its inliers. `None` when no such plane holds 500 points.
pub fn floor_normal(points: &[[f32; 3]], floor_z: f64) -> Option<[f64; 3]> {
    let near: Vec<usize> = (0..points.len())
        .filter(|&i| (points[i][2] as f64 - floor_z).abs() <= 0.5)
        .collect();
    let tilt = Orientation::Horizontal { max_tilt_deg: 5.0 };
    let plane = best_plane(points, &near, tilt, 0.03, 300, 500, 0x5eed)?;
    Some(plane.normal)
}

/// The rotation, about `pivot` (world), that turns a floor of normal `from` to
/// normal `to`; `None` when they are within `min_deg` (level enough as it is).
pub fn levelling(from: [f64; 3], to: [f64; 3], pivot: [f64; 3], min_deg: f64) -> Option<Pose> {
    let (a, b) = (Vector3::from(from), Vector3::from(to));
    let turn = UnitQuaternion::rotation_between(&a, &b)?;
    if turn.angle().to_degrees() < min_deg {
        return None;
    }
    let p = Vector3::from(pivot);
    let about = Translation3::from(p)
        * Isometry3::from_parts(Translation3::identity(), turn)
        * Translation3::from(-p);
    Some(Pose(about))
}

/// The levelling of `cloud` onto a site whose floor has normal `site_up`
/// (from [`floor_normal`] of a stride of its points); `None` when the scan's
/// floor is within `min_deg` of it or shows no plane.
pub fn scan_levelling(cloud: &PointCloud, site_up: [f64; 3], min_deg: f64) -> Option<Pose> {
    let sample = sample_of(cloud);
    let floor_z = floor_height(&sample)?;
    let normal = floor_normal(&sample, floor_z)?;
    let o = cloud.origin;
    let pose = levelling(normal, site_up, [o[0], o[1], o[2] + floor_z], min_deg)?;
    tracing::info!(
        tilt_deg = Vector3::from(normal)
            .angle(&Vector3::from(site_up))
            .to_degrees(),
        "the scan's floor is tilted against the site's: levelled before the upright search"
    );
    Some(pose)
}

fn level_height(points: &[[f32; 3]], from_top: bool) -> Option<f64> {
    let sign = if from_top { -1.0 } else { 1.0 };
    let z = |p: &[f32; 3]| sign * p[2] as f64;
    let lo = points.iter().map(z).fold(f64::INFINITY, f64::min);
    let hi = points.iter().map(z).fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() || !hi.is_finite() {
        return None;
    }
    let bins = (((hi - lo) / BAND_M) as usize + 1).min(100_000);
    let bin_of = |p: &[f32; 3]| (((z(p) - lo) / BAND_M) as usize).min(bins - 1);
    let mut cells: Vec<HashSet<(i64, i64)>> = vec![HashSet::new(); bins];
    for p in points {
        let key = (
            (p[0] as f64 / PLAN_CELL_M).floor() as i64,
            (p[1] as f64 / PLAN_CELL_M).floor() as i64,
        );
        cells[bin_of(p)].insert(key);
    }
    let most = cells.iter().map(HashSet::len).max()?;
    let bin = cells
        .iter()
        .position(|c| c.len() as f64 >= COVER_SHARE * most as f64)?;
    let (a, b) = (
        lo + (bin as f64 - 0.5) * BAND_M,
        lo + (bin as f64 + 1.5) * BAND_M,
    );
    let near: Vec<f64> = points
        .iter()
        .map(z)
        .filter(|v| *v >= a && *v <= b)
        .collect();
    Some(sign * near.iter().sum::<f64>() / near.len().max(1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 10 × 10 m level at `z`, one point per `step_m`.
    fn level(z: f32, step_m: f32) -> Vec<[f32; 3]> {
        let n = (10.0 / step_m) as usize;
        (0..n * n)
            .map(|k| [(k % n) as f32 * step_m, (k / n) as f32 * step_m, z])
            .collect()
    }

    #[test]
    fn a_sparse_floor_under_a_dense_ceiling_and_a_dense_ring_is_the_floor() {
        let mut points = level(-1.3, 0.4); // 625 points on the floor
        points.extend(level(1.7, 0.05)); // 40 000 on the ceiling
                                         // A horizontal sweep on the walls: 20 000 points on the perimeter.
        points.extend((0..20_000).map(|k| {
            let t = k as f32 / 20_000.0 * 40.0;
            match (t / 10.0) as usize {
                0 => [t, 0.0, -0.15],
                1 => [10.0, t - 10.0, -0.15],
                2 => [30.0 - t, 10.0, -0.15],
                _ => [0.0, 40.0 - t, -0.15],
            }
        }));
        points.extend(vec![[5.0, 5.0, -2.5]; 30]); // strays below the floor
        let f = floor_height(&points).unwrap();
        assert!((f + 1.3).abs() < 0.01, "{f}");
        let c = ceiling_height(&points, f, 2.0).unwrap();
        assert!((c - 1.7).abs() < 0.01, "{c}");
    }

    #[test]
    fn a_tilted_floor_is_found_and_levelled() {
        let tilt = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 1.5f64.to_radians());
        let points: Vec<[f32; 3]> = level(0.0, 0.1)
            .into_iter()
            .map(|p| {
                let q = tilt * Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                [q.x as f32, q.y as f32, q.z as f32]
            })
            .collect();
        let f = floor_height(&points).unwrap();
        let n = floor_normal(&points, f).unwrap();
        let up = tilt * Vector3::z();
        assert!(Vector3::from(n).angle(&up).to_degrees() < 0.05, "{n:?}");
        let pose = levelling(n, [0.0, 0.0, 1.0], [5.0, 5.0, 0.0], 0.1).unwrap();
        let ends = [
            pose.apply([0.0, 10.0, 10.0 * 1.5f64.to_radians().sin()]),
            pose.apply([0.0, 0.0, 0.0]),
        ];
        assert!((ends[0][2] - ends[1][2]).abs() < 0.005, "{ends:?}");
        assert_eq!(
            levelling([0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0; 3], 0.1),
            None
        );
    }

    #[test]
    fn a_hall_without_a_ceiling_in_reach_has_none() {
        let mut points = level(0.0, 0.1);
        points.extend(level(0.9, 0.2).into_iter().take(500)); // a table top
        assert!(floor_height(&points).unwrap().abs() < 0.01);
        assert_eq!(ceiling_height(&points, 0.0, 2.0), None);
    }
}
