//! How far a motion moves a model's surface, and the turns that leave it the
//! same (a square bin looks the same every 90°, a plain box every 180°).
//!
//! A pose a symmetric model takes after such a turn is as right as the old
//! one: the scan cannot tell them apart, so neither tracking nor the diff may
//! call it a change. [`turn_symmetry_deg`] finds the smallest such turn about
//! the model's upright box axis; [`surface_motion_m`] is the measure for both.
//! The diff reduces turns by it ([`scan2twin_geom::layout::diff`]).

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::prepared::PreparedCloud;

/// Each sample's distance is capped here (m), so a few far points do not dominate.
const CAP_M: f32 = 0.2;

/// How far `delta` (model frame to model frame) moves the model's surface: the
/// mean point-to-plane distance of (at most 1 000 of) the `samples`, moved, to
/// the `surface` (its KD-tree and normals), each capped at 0.2 m. Unlike ADD-S
/// on discrete samples, sliding along the surface (a round bin turning) counts nothing.
pub fn surface_motion_m(
    samples: &PreparedCloud,
    surface: &PreparedCloud,
    delta: &Isometry3<f64>,
) -> f64 {
    let stride = (samples.len() / 1000).max(1);
    let (mut sum, mut n) = (0.0f64, 0usize);
    for p in samples.points.iter().step_by(stride) {
        let q = delta.transform_point(&Point3::new(p[0] as f64, p[1] as f64, p[2] as f64));
        let q32 = [q.x as f32, q.y as f32, q.z as f32];
        let d = match surface.tree.nearest_within(&q32, CAP_M) {
            Some(nb) => {
                let (s, nrm) = (surface.points[nb.index], surface.normals[nb.index]);
                ((q32[0] - s[0]) * nrm[0] + (q32[1] - s[1]) * nrm[1] + (q32[2] - s[2]) * nrm[2])
                    .abs()
            }
            None => CAP_M,
        };
        sum += d as f64;
        n += 1;
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// The turn about the vertical axis through `centre` (model frame) by `deg`.
pub fn turn_about(centre: [f64; 3], deg: f64) -> Isometry3<f64> {
    let c = Vector3::new(centre[0], centre[1], 0.0);
    Isometry3::from_parts(Translation3::from(c), UnitQuaternion::identity())
        * Isometry3::rotation(Vector3::z() * deg.to_radians())
        * Isometry3::from_parts(Translation3::from(-c), UnitQuaternion::identity())
}

/// The smallest turn (90° or 180°) about the vertical axis through `centre`
/// that moves the surface by less than `tolerance_m` on average; `None` for a
/// model that only a full turn leaves the same.
pub fn turn_symmetry_deg(
    samples: &PreparedCloud,
    surface: &PreparedCloud,
    centre: [f64; 3],
    tolerance_m: f64,
) -> Option<f64> {
    if samples.is_empty() || surface.is_empty() {
        return None;
    }
    [90.0, 180.0]
        .into_iter()
        .find(|&deg| surface_motion_m(samples, surface, &turn_about(centre, deg)) < tolerance_m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::prepared::{PrepareParams, PreparedCloud};

    /// Samples of a closed box's surface, `step` apart.
    fn box_samples(size: [f64; 3], step: f64) -> Vec<[f32; 3]> {
        let mut out = Vec::new();
        let n = |l: f64| (l / step).round().max(1.0) as usize;
        let [nx, ny, nz] = [n(size[0]), n(size[1]), n(size[2])];
        let at = |i: usize, k: usize, l: f64| -0.5 * l + l * i as f64 / k as f64;
        for i in 0..=nx {
            for j in 0..=ny {
                for k in 0..=nz {
                    let on = i == 0 || i == nx || j == 0 || j == ny || k == 0 || k == nz;
                    if on {
                        out.push([
                            at(i, nx, size[0]) as f32,
                            at(j, ny, size[1]) as f32,
                            (size[2] * k as f64 / nz as f64) as f32,
                        ]);
                    }
                }
            }
        }
        out
    }

    fn prepared(points: &[[f32; 3]]) -> PreparedCloud {
        let params = PrepareParams {
            voxel_m: 0.02,
            ..Default::default()
        };
        PreparedCloud::new(points, None, &params)
    }

    #[test]
    fn a_square_box_is_symmetric_every_quarter_turn_and_a_long_one_every_half() {
        let square = prepared(&box_samples([1.0, 1.0, 1.2], 0.02));
        assert_eq!(
            turn_symmetry_deg(&square, &square, [0.0, 0.0, 0.6], 0.01),
            Some(90.0)
        );
        let long = prepared(&box_samples([2.0, 1.0, 1.2], 0.02));
        assert_eq!(
            turn_symmetry_deg(&long, &long, [0.0, 0.0, 0.6], 0.01),
            Some(180.0)
        );
        // A box with a block on one end is only the same after a full turn.
        let mut odd = box_samples([2.0, 1.0, 1.2], 0.02);
        odd.extend(
            box_samples([0.4, 0.4, 0.6], 0.02)
                .into_iter()
                .map(|p| [p[0] + 0.8, p[1], p[2] + 1.2]),
        );
        let odd = prepared(&odd);
        assert_eq!(turn_symmetry_deg(&odd, &odd, [0.0, 0.0, 0.6], 0.01), None);
    }
}
