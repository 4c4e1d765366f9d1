//! How the simulated scanner samples (the part of a scene file that is not
//! geometry), the defaults of the scene file's optional fields, and the
//! checks that refuse a pattern no real scanner has.

use super::drift::DriftParams;
use super::scene_error::{invalid, SceneError};

/// Defaults of the optional scene fields, in one place.
pub mod defaults {
    pub fn step_deg() -> f64 {
        0.2
    }
    pub fn range_noise_m() -> f64 {
        0.003
    }
    pub fn max_range_m() -> f64 {
        40.0
    }
    pub fn seed() -> u64 {
        1
    }
    /// Typical steel column of a hall, 40 cm square.
    pub fn column_size_m() -> f64 {
        0.4
    }
    /// Terrestrial scanners do not see their own tripod: about −60° is their lower limit.
    pub fn elevation_min_deg() -> f64 {
        -60.0
    }
    pub fn elevation_max_deg() -> f64 {
        80.0
    }
    /// One point in a thousand: dust, edge mixed pixels, people walking by.
    pub fn stray_share() -> f64 {
        0.001
    }
}

/// How the scanner samples: the part of a scene file that is not geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScannerParams {
    /// Angular step in azimuth and elevation, degrees.
    pub step_deg: f64,
    pub elevation_min_deg: f64,
    pub elevation_max_deg: f64,
    /// Standard deviation of the Gaussian range noise, metres.
    pub range_noise_m: f64,
    /// Hits farther than this give no point.
    pub max_range_m: f64,
    /// Share of rays that return a stray point at a random range short of the hit.
    pub stray_share: f64,
    /// SLAM drift of the stations' poses along their path (default: none).
    pub drift: DriftParams,
}

impl Default for ScannerParams {
    fn default() -> Self {
        ScannerParams {
            step_deg: defaults::step_deg(),
            elevation_min_deg: defaults::elevation_min_deg(),
            elevation_max_deg: defaults::elevation_max_deg(),
            range_noise_m: defaults::range_noise_m(),
            max_range_m: defaults::max_range_m(),
            stray_share: defaults::stray_share(),
            drift: DriftParams::default(),
        }
    }
}

/// More rays than this per station is a typo (0.002°), not a scan: refuse it
/// rather than allocate tens of gigabytes.
pub const MAX_RAYS_PER_STATION: u64 = 200_000_000;

impl ScannerParams {
    /// Azimuth columns and elevation rows of the spherical pattern.
    ///
    /// Azimuth covers the full turn in `round(360 / step)` equal steps so the
    /// pattern closes without a doubled column; elevation runs from the minimum
    /// in `step_deg` steps up to and including the maximum when it falls on a step.
    pub fn pattern(&self) -> (usize, usize) {
        let n_az = (360.0 / self.step_deg).round().max(1.0) as usize;
        let span = self.elevation_max_deg - self.elevation_min_deg;
        let n_el = (span / self.step_deg + 1e-9).floor() as usize + 1;
        (n_az, n_el)
    }

    pub fn rays_per_station(&self) -> u64 {
        let (a, e) = self.pattern();
        a as u64 * e as u64
    }

    /// The first field that is out of range, if any.
    pub fn check(&self) -> Result<(), SceneError> {
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(invalid(name, "must be a finite number"))
            }
        };
        finite("step_deg", self.step_deg)?;
        finite("elevation_min_deg", self.elevation_min_deg)?;
        finite("elevation_max_deg", self.elevation_max_deg)?;
        finite("range_noise_m", self.range_noise_m)?;
        finite("max_range_m", self.max_range_m)?;
        finite("stray_share", self.stray_share)?;
        if !(self.step_deg > 0.0 && self.step_deg <= 90.0) {
            return Err(invalid(
                "step_deg",
                format!("{} is outside (0, 90]", self.step_deg),
            ));
        }
        if !(-90.0..=90.0).contains(&self.elevation_min_deg)
            || !(-90.0..=90.0).contains(&self.elevation_max_deg)
        {
            return Err(invalid(
                "elevation_min_deg",
                "elevations must lie in [−90, 90]",
            ));
        }
        if self.elevation_min_deg > self.elevation_max_deg {
            return Err(invalid("elevation_min_deg", "is above elevation_max_deg"));
        }
        if self.range_noise_m < 0.0 {
            return Err(invalid("range_noise_m", "must not be negative"));
        }
        if self.max_range_m <= 0.0 {
            return Err(invalid("max_range_m", "must be positive"));
        }
        if !(0.0..=1.0).contains(&self.stray_share) {
            return Err(invalid("stray_share", "must lie in [0, 1]"));
        }
        if let Some(p) = self.drift.problem() {
            return Err(invalid("drift", p));
        }
        let rays = self.rays_per_station();
        if rays > MAX_RAYS_PER_STATION {
            return Err(invalid(
                "step_deg",
                format!(
                    "{} gives {rays} rays per station, more than {MAX_RAYS_PER_STATION}",
                    self.step_deg
                ),
            ));
        }
        Ok(())
    }
}
