//! SLAM drift of a mobile scanner's map: each station's pose error grows with
//! the distance travelled along its path, as a real AGV's or mobile mapper's
//! odometry and scan matching accumulate it.
//!
//! This module owns the error model. [`DriftParams`] states the error at the
//! path's end (all zero by default: no drift); [`station_errors`] gives each
//! station the transform the drifted map applies to what the station saw: the
//! points of station k are written where the drifted map puts them, while the
//! truth stays the undrifted scene.
//!
//! The error at the share `u` of the path travelled is `end · g(u)` per
//! component, with `g(u) = u^1.5` for positions (a heading error carries the
//! position away ever faster) and `g(u) = u` for angles, plus a smooth random
//! wander `wander · Σₖ aₖ sin(kπu)/k` (k = 1..3) that is zero at both ends: the
//! error bends along the path and is exactly what was asked at its end.

use serde::{Deserialize, Serialize};

use scan2twin_geom::rng::Rng;

use super::pose::{self, RowMajor4};

/// The drift at the end of the path (scene file: `drift`; every field 0 by default).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DriftParams {
    /// Horizontal position error at the last station, metres (in a random direction).
    pub end_m: f64,
    /// Heading error at the last station, degrees (random sign).
    pub end_yaw_deg: f64,
    /// Height error at the last station, metres (random sign).
    pub end_z_m: f64,
    /// Tilt (roll and pitch together) at the last station, degrees.
    pub end_tilt_deg: f64,
    /// Amplitude of the smooth wander on the way, as a share of the end error
    /// (default 0.3; 0 = the error grows without bending).
    pub wander: f64,
}

impl Default for DriftParams {
    fn default() -> Self {
        DriftParams {
            end_m: 0.0,
            end_yaw_deg: 0.0,
            end_z_m: 0.0,
            end_tilt_deg: 0.0,
            wander: 0.3,
        }
    }
}

impl DriftParams {
    /// No drift at all (the scanner's poses are exact).
    pub fn is_off(&self) -> bool {
        self.end_m == 0.0
            && self.end_yaw_deg == 0.0
            && self.end_z_m == 0.0
            && self.end_tilt_deg == 0.0
    }

    /// What is out of range, if anything.
    pub fn problem(&self) -> Option<String> {
        let all = [
            self.end_m,
            self.end_yaw_deg,
            self.end_z_m,
            self.end_tilt_deg,
            self.wander,
        ];
        if all.iter().any(|v| !v.is_finite()) {
            return Some("every field must be a finite number".into());
        }
        if self.end_m < 0.0 || self.end_tilt_deg < 0.0 || self.wander < 0.0 {
            return Some("end_m, end_tilt_deg and wander must not be negative".into());
        }
        if self.end_yaw_deg.abs() > 45.0 || self.end_tilt_deg > 45.0 {
            return Some("a drift of more than 45° is not a map".into());
        }
        None
    }
}

/// One component's profile: the end value, the growth exponent and the wander.
struct Profile {
    end: f64,
    power: f64,
    wiggle: [f64; 3],
}

impl Profile {
    fn new(end: f64, power: f64, wander: f64, rng: &mut Rng) -> Profile {
        let wiggle = std::array::from_fn(|_| wander * rng.range(-1.0, 1.0));
        Profile { end, power, wiggle }
    }

    fn at(&self, u: f64) -> f64 {
        let bend: f64 = self
            .wiggle
            .iter()
            .enumerate()
            .map(|(k, a)| a * ((k + 1) as f64 * std::f64::consts::PI * u).sin() / (k + 1) as f64)
            .sum();
        self.end * (u.powf(self.power) + bend)
    }
}

/// Per station (in path order), the transform from where a point really is to
/// where the drifted map puts it: about the station's true position, turned by
/// the station's angular error and moved by its position error. The first
/// station's is the identity; all are the identity when `drift` is off or the
/// path has no length. Deterministic for `seed`.
pub fn station_errors(stations: &[[f64; 3]], drift: &DriftParams, seed: u64) -> Vec<RowMajor4> {
    let mut along = Vec::with_capacity(stations.len());
    let mut d = 0.0;
    for (i, s) in stations.iter().enumerate() {
        if i > 0 {
            let p = stations[i - 1];
            d += (s[0] - p[0]).hypot(s[1] - p[1]);
        }
        along.push(d);
    }
    if drift.is_off() || d <= 0.0 {
        return vec![pose::IDENTITY; stations.len()];
    }
    let mut rng = Rng::derive(seed ^ 0xD21F_7000, 0);
    let heading = rng.range(0.0, std::f64::consts::TAU);
    let sign = |rng: &mut Rng| if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
    let tilt_dir = rng.range(0.0, std::f64::consts::TAU);
    let w = drift.wander;
    let x = Profile::new(drift.end_m * heading.cos(), 1.5, w, &mut rng);
    let y = Profile::new(drift.end_m * heading.sin(), 1.5, w, &mut rng);
    let z = Profile::new(drift.end_z_m * sign(&mut rng), 1.5, w, &mut rng);
    let yaw = Profile::new(drift.end_yaw_deg * sign(&mut rng), 1.0, w, &mut rng);
    let roll = Profile::new(drift.end_tilt_deg * tilt_dir.cos(), 1.0, w, &mut rng);
    let pitch = Profile::new(drift.end_tilt_deg * tilt_dir.sin(), 1.0, w, &mut rng);
    stations
        .iter()
        .zip(&along)
        .map(|(s, &a)| {
            let u = a / d;
            let r = nalgebra::Rotation3::from_euler_angles(
                roll.at(u).to_radians(),
                pitch.at(u).to_radians(),
                yaw.at(u).to_radians(),
            );
            let t = nalgebra::Vector3::new(x.at(u), y.at(u), z.at(u));
            let c = nalgebra::Vector3::from(*s);
            // p ↦ s + t + R (p − s)
            let m = nalgebra::Isometry3::from_parts(
                nalgebra::Translation3::from(c + t - r * c),
                nalgebra::UnitQuaternion::from_rotation_matrix(&r),
            );
            pose::from_matrix(&m.to_homogeneous())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path() -> Vec<[f64; 3]> {
        (0..12)
            .map(|i| [2.0 + 2.3 * i as f64, 2.0 + 0.5 * (i % 3) as f64, 0.7])
            .collect()
    }

    #[test]
    fn the_error_at_the_end_is_what_was_asked_and_starts_at_zero() {
        let drift = DriftParams {
            end_m: 0.05,
            end_yaw_deg: 0.3,
            end_z_m: 0.01,
            end_tilt_deg: 0.1,
            ..Default::default()
        };
        let st = path();
        let e = station_errors(&st, &drift, 7);
        assert_eq!(e.len(), st.len());
        assert_eq!(pose::translation_between_m(&e[0], &pose::IDENTITY), 0.0);
        let last = *st.last().unwrap();
        let moved = pose::apply(e.last().unwrap(), last);
        let horizontal = (moved[0] - last[0]).hypot(moved[1] - last[1]);
        assert!((horizontal - 0.05).abs() < 1e-9, "{horizontal}");
        assert!(((moved[2] - last[2]).abs() - 0.01).abs() < 1e-9);
        let angle = pose::rotation_between_deg(&pose::IDENTITY, e.last().unwrap());
        let want = (0.3f64.powi(2) + 0.1f64.powi(2)).sqrt();
        assert!((angle - want).abs() < 0.01, "{angle} vs {want}");
        // The error grows along the path (no station halfway has the end's error).
        let mid = pose::apply(&e[5], st[5]);
        assert!((mid[0] - st[5][0]).hypot(mid[1] - st[5][1]) < 0.05);
        assert_eq!(station_errors(&st, &drift, 7), e);
        assert_ne!(station_errors(&st, &drift, 8), e);
    }

    #[test]
    fn no_drift_is_the_identity_everywhere() {
        let e = station_errors(&path(), &DriftParams::default(), 1);
        assert!(e.iter().all(|m| *m == pose::IDENTITY));
        let one = station_errors(
            &[[1.0, 1.0, 1.0]],
            &DriftParams {
                end_m: 1.0,
                ..Default::default()
            },
            1,
        );
        assert_eq!(one, vec![pose::IDENTITY]);
        assert!(DriftParams {
            end_m: -1.0,
            ..Default::default()
        }
        .problem()
        .is_some());
    }
}
