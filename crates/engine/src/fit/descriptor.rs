//! What a view measures: the footprint rectangle and height of a region's
//! object points, robust to the few strays and mixed pixels the region's
//! filters let through (one return 8 cm beside a parts bin made it 0.75 m
//! long for a 0.67 m model, and its 10 %-stretched variants ranked ahead of it).

use super::extent_profile::{ExtentProfile, ProfileFit};
use scan2twin_geom::footprint::min_area_footprint;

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

/// The share of a view's points that may lie above the height it is given,
/// and beyond each end of its footprint's length and width: strays and mixed
/// pixels the filters let through (a few returns above a trash can made it
/// 8 cm taller than its model, and a 5 %-larger variant ranked ahead of it
/// in a 1 000-model library).
const STRAY_SHARE: f64 = 0.002;

/// The height below which all but [`STRAY_SHARE`] of `pts` lie
/// (`-inf` for none).
fn top_z(pts: &[[f32; 3]]) -> f64 {
    let mut zs: Vec<f32> = pts.iter().map(|p| p[2]).collect();
    if zs.is_empty() {
        return f64::NEG_INFINITY;
    }
    let k = ((zs.len() as f64 * (1.0 - STRAY_SHARE)) as usize).min(zs.len() - 1);
    *zs.select_nth_unstable_by(k, f32::total_cmp).1 as f64
}

/// The footprint rectangle and height of object points standing on `floor_z`.
pub fn describe(pts: &[[f32; 3]], floor_z: f64) -> Descriptor {
    // A few thousand evenly strided points give the same hull at a fraction of the cost.
    let stride = (pts.len() / 20_000).max(1);
    let mut xy: Vec<[f64; 2]> = pts
        .iter()
        .step_by(stride)
        .map(|p| [p[0] as f64, p[1] as f64])
        .collect();
    // The strays beyond the edges of the rectangle they skew go; the rest decide it.
    let rough_yaw_rad = min_area_footprint(&xy).yaw_deg.to_radians();
    trim_edges(&mut xy, rough_yaw_rad);
    let f = min_area_footprint(&xy);
    let (_, center_xy) = super::extent_profile::box_at_yaw(&xy, f.yaw_deg.to_radians());
    let top = top_z(pts);
    Descriptor {
        length_m: f.length_m,
        width_m: f.width_m,
        height_m: top - floor_z,
        yaw_deg: f.yaw_deg,
        center_xy,
        profile: ExtentProfile::of_points(&xy),
    }
}

/// Drops the points beyond the [`STRAY_SHARE`] quantiles at both ends
/// of the footprint's axes at `yaw_rad`: a face seen densely loses a
/// millimetre, a lone stray beyond it goes. Fewer than 1 / share points are
/// kept whole.
fn trim_edges(xy: &mut Vec<[f64; 2]>, yaw_rad: f64) {
    let k = (xy.len() as f64 * STRAY_SHARE) as usize;
    if k == 0 {
        return;
    }
    let (c, s) = (yaw_rad.cos(), yaw_rad.sin());
    let along = |p: &[f64; 2], axis: usize| {
        if axis == 0 {
            p[0] * c + p[1] * s
        } else {
            -p[0] * s + p[1] * c
        }
    };
    let bounds = [0, 1].map(|axis| {
        let mut t: Vec<f64> = xy.iter().map(|p| along(p, axis)).collect();
        let n = t.len();
        let lo = *t.select_nth_unstable_by(k, f64::total_cmp).1;
        let hi = *t.select_nth_unstable_by(n - 1 - k, f64::total_cmp).1;
        (lo, hi)
    });
    xy.retain(|p| {
        (0..2).all(|axis| {
            let t = along(p, axis);
            t >= bounds[axis].0 && t <= bounds[axis].1
        })
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_few_returns_above_an_object_do_not_make_it_taller() {
        let mut pts: Vec<[f32; 3]> = (0..10_000)
            .map(|i| [(i % 100) as f32 * 0.01, (i / 100) as f32 * 0.01, 1.0])
            .collect();
        pts.extend([[0.5, 0.5, 1.3], [0.2, 0.4, 1.2]]);
        let d = describe(&pts, 0.0);
        assert!((d.height_m - 1.0).abs() < 1e-6, "{}", d.height_m);
        assert_eq!(top_z(&[]), f64::NEG_INFINITY);
        assert_eq!(top_z(&[[0.0, 0.0, 2.0]]), 2.0);
    }

    #[test]
    fn a_stray_beside_an_object_does_not_make_it_longer() {
        let mut pts: Vec<[f32; 3]> = (0..10_000)
            .map(|i| [(i % 100) as f32 * 0.006, (i / 100) as f32 * 0.005, 0.5])
            .collect();
        pts.push([-0.08, 0.2, 0.3]);
        let d = describe(&pts, 0.0);
        assert!((d.length_m - 0.594).abs() < 0.01, "{d:?}");
        assert!((d.width_m - 0.495).abs() < 0.01, "{d:?}");
        let few: Vec<[f32; 3]> = pts[..300].to_vec();
        let mut xy: Vec<[f64; 2]> = few.iter().map(|p| [p[0] as f64, p[1] as f64]).collect();
        trim_edges(&mut xy, 0.0);
        assert_eq!(xy.len(), 300, "too few points to trim");
    }
}
