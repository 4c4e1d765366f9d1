//! Range images: per scanner station, the nearest return per angular bin.
//!
//! A station's ray towards a point tells what the scan knows about it: a
//! return well beyond the point means the station saw through it, a return well
//! before it means something stood in front (the point was hidden), a return at
//! it means a surface is there, and no return says nothing (out of range, an
//! opening). Tracking asks this of a missing facility's former place
//! (`track::visibility`); scoring asks it of a model's samples, so a side that
//! no station could have seen is not held against the model (`register::score`).
//!
//! The images need the stations' own point ranges
//! ([`crate::cloud::SensorOrigin::points`]): a merged scan without stations has none.

use rayon::prelude::*;

use super::PointCloud;

/// The angular bin scoring uses when nothing else is asked (degrees).
pub const DEFAULT_BIN_DEG: f64 = 0.5;

/// Nearest return per angular bin, per station (cloud-local coordinates).
#[derive(Debug, Clone)]
pub struct RangeImages {
    bin_rad: f64,
    n_el: usize,
    n_az: usize,
    stations: Vec<StationImage>,
}

#[derive(Debug, Clone)]
struct StationImage {
    /// Cloud-local position.
    position: [f64; 3],
    /// Nearest range per bin (m); infinite where nothing returned.
    ranges: Vec<f32>,
}

/// What one station's ray towards a point returned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Look {
    /// The point's range from the station (m).
    pub range_m: f64,
    /// The nearest return in the point's bin (m); `None` when nothing returned.
    pub returned_m: Option<f64>,
}

impl RangeImages {
    /// The images of every station that recorded points, at `bin_deg`; `None`
    /// when the cloud records no station with points.
    pub fn build(cloud: &PointCloud, bin_deg: f64) -> Option<RangeImages> {
        let bin_rad = bin_deg.max(0.01).to_radians();
        let n_az = (std::f64::consts::TAU / bin_rad).ceil() as usize;
        let n_el = (std::f64::consts::PI / bin_rad).ceil() as usize + 1;
        let stations: Vec<StationImage> = cloud
            .sensor_origins
            .par_iter()
            .filter(|s| !s.points.is_empty() && s.points.end <= cloud.len())
            .map(|s| {
                let o: [f64; 3] = std::array::from_fn(|k| s.position[k] - cloud.origin[k]);
                let o32 = o.map(|c| c as f32);
                let mut ranges = vec![f32::INFINITY; n_az * n_el];
                for p in &cloud.points[s.points.clone()] {
                    let d = [p[0] - o32[0], p[1] - o32[1], p[2] - o32[2]];
                    if let Some((bin, r)) = bin_of(d, bin_rad, n_az, n_el) {
                        let slot = &mut ranges[bin];
                        *slot = slot.min(r);
                    }
                }
                StationImage {
                    position: o,
                    ranges,
                }
            })
            .collect();
        (!stations.is_empty()).then_some(RangeImages {
            bin_rad,
            n_el,
            n_az,
            stations,
        })
    }

    /// The stations' cloud-local positions, in image order.
    pub fn stations(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        self.stations.iter().map(|s| s.position)
    }

    /// How many stations have an image.
    pub fn len(&self) -> usize {
        self.stations.len()
    }

    pub fn is_empty(&self) -> bool {
        self.stations.is_empty()
    }

    /// What station `station`'s ray towards `q` (cloud-local) returned; `None`
    /// for an unknown station or a point at the station itself.
    pub fn look(&self, station: usize, q: [f64; 3]) -> Option<Look> {
        let s = self.stations.get(station)?;
        let d = [
            q[0] - s.position[0],
            q[1] - s.position[1],
            q[2] - s.position[2],
        ];
        let d = d.map(|c| c as f32);
        let (bin, r) = bin_of(d, self.bin_rad, self.n_az, self.n_el)?;
        let r = r as f64;
        let got = s.ranges[bin] as f64;
        Some(Look {
            range_m: r,
            returned_m: got.is_finite().then_some(got),
        })
    }
}

/// The bin of direction `d` (station to point, cloud-local, m) and its range.
/// In `f32`: a station's image bins every point of its scan, and single
/// precision square roots and divisions are half the cost of double ones;
/// a bin of 0.5° is 8.7 mrad, far above the error of either.
fn bin_of(d: [f32; 3], bin_rad: f64, n_az: usize, n_el: usize) -> Option<(usize, f32)> {
    let flat = (d[0] * d[0] + d[1] * d[1]).sqrt();
    let r = (flat * flat + d[2] * d[2]).sqrt();
    if r < 1e-6 {
        return None;
    }
    let per_bin = (1.0 / bin_rad) as f32;
    let az = atan2_approx(d[1], d[0]) + std::f32::consts::PI;
    let el = atan2_approx(d[2], flat) + std::f32::consts::FRAC_PI_2;
    let i = ((az * per_bin).max(0.0) as usize).min(n_az - 1);
    let j = ((el * per_bin).max(0.0) as usize).min(n_el - 1);
    Some((i * n_el + j, r))
}

/// `y.atan2(x)` within 1e-5 rad (Abramowitz & Stegun 4.4.47 on the octant),
/// a thousandth of the finest bin: building a station's image calls it for
/// every point, and libm's atan2 and asin were most of that time.
fn atan2_approx(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, PI};
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = if ax < ay { (ax, ay) } else { (ay, ax) };
    if hi == 0.0 {
        return 0.0;
    }
    let t = lo / hi;
    let t2 = t * t;
    let mut a = t
        * (0.999_866
            + t2 * (-0.330_299_5 + t2 * (0.180_141 + t2 * (-0.085_133 + t2 * 0.020_835_1))));
    if ay > ax {
        a = FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = PI - a;
    }
    if y < 0.0 {
        -a
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::cloud::SensorOrigin;

    #[test]
    fn the_approximate_atan2_is_within_a_thousandth_of_a_bin() {
        let mut worst = 0.0f64;
        for i in 0..=400 {
            for j in 0..=400 {
                let (x, y) = (i as f64 / 20.0 - 10.0, j as f64 / 20.0 - 10.0);
                let d = (atan2_approx(y as f32, x as f32) as f64 - y.atan2(x)).abs();
                worst = worst.max(d.min(std::f64::consts::TAU - d));
            }
        }
        assert!(worst < 2e-5, "{worst}");
        assert_eq!(atan2_approx(0.0, 0.0), 0.0);
    }

    /// A station at the zero seeing a wall at x = 5 (y, z within ±1).
    fn wall() -> PointCloud {
        let mut points = Vec::new();
        for i in -20..=20 {
            for j in -20..=20 {
                points.push([5.0, i as f32 * 0.05, j as f32 * 0.05]);
            }
        }
        let n = points.len();
        PointCloud {
            points,
            sensor_origins: vec![SensorOrigin {
                position: [0.0, 0.0, 0.0],
                world_from_sensor: None,
                points: 0..n,
            }],
            ..Default::default()
        }
    }

    #[test]
    fn a_point_behind_the_wall_is_hidden_and_one_before_it_is_seen_through() {
        let images = RangeImages::build(&wall(), 0.5).unwrap();
        let behind = images.look(0, [7.0, 0.1, 0.1]).unwrap();
        assert!(behind.returned_m.unwrap() < behind.range_m - 1.0);
        let before = images.look(0, [3.0, 0.1, 0.1]).unwrap();
        assert!(before.returned_m.unwrap() > before.range_m + 1.0);
        let beside = images.look(0, [5.0, 3.0, 0.0]).unwrap();
        assert_eq!(beside.returned_m, None);
    }

    #[test]
    fn a_merged_scan_has_no_images() {
        let mut cloud = wall();
        cloud.sensor_origins.clear();
        assert!(RangeImages::build(&cloud, 0.5).is_none());
    }
}
