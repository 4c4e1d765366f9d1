//! What footprint a view needs at every yaw.
//!
//! A view's minimum-area rectangle is the right size test for most views, but
//! not for all: a square robot cell seen as two opposite corners of its fence
//! has a minimum-area rectangle along the diagonal, 4.2 × 2.1 m for a 3 × 3 m
//! cell, longer than the cell, though the cell holds the view at its own yaw.
//! [`ExtentProfile`] keeps the view's extents (and box centre) at every yaw
//! step, so the size filter asks the right question — is there a yaw at which
//! the model's footprint holds what was seen — and the footprint hypotheses
//! start from that yaw.

/// Yaw steps over a half turn (2° each): a rectangle's extents repeat after 180°.
const STEPS: usize = 90;
const STEP_DEG: f64 = 180.0 / STEPS as f64;

/// The view's footprint box at every yaw step: along u (at the step's yaw)
/// and v (90° further) the extent and the centre, in metres.
#[derive(Clone, Copy, PartialEq)]
pub struct ExtentProfile {
    steps: [[f32; 4]; STEPS],
}

impl std::fmt::Debug for ExtentProfile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ExtentProfile { .. }")
    }
}

/// How a view sits in a length × width rectangle at its best yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileFit {
    /// The view's extents along the rectangle's length and width (m).
    pub length_m: f64,
    pub width_m: f64,
    /// The yaw of the rectangle's length side (degrees).
    pub yaw_deg: f64,
    /// The centre of the view's box at that yaw (the view's frame, m).
    pub center_xy: [f64; 2],
    /// max(length / rectangle length, width / rectangle width): ≤ 1 holds the view.
    pub ratio: f64,
}

/// The box of `xy` along u (at `yaw_rad`) and v (90° further): its extents
/// along u and v and its centre in the points' frame (m).
pub fn box_at_yaw(xy: &[[f64; 2]], yaw_rad: f64) -> ([f64; 2], [f64; 2]) {
    let (u, v) = (
        [yaw_rad.cos(), yaw_rad.sin()],
        [-yaw_rad.sin(), yaw_rad.cos()],
    );
    let (mut umin, mut umax, mut vmin, mut vmax) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in xy {
        let (a, b) = (p[0] * u[0] + p[1] * u[1], p[0] * v[0] + p[1] * v[1]);
        umin = umin.min(a);
        umax = umax.max(a);
        vmin = vmin.min(b);
        vmax = vmax.max(b);
    }
    let (cu, cv) = (0.5 * (umin + umax), 0.5 * (vmin + vmax));
    (
        [umax - umin, vmax - vmin],
        [cu * u[0] + cv * v[0], cu * u[1] + cv * v[1]],
    )
}

impl ExtentProfile {
    /// The profile of an xy point set (its convex hull decides it).
    pub fn of_points(xy: &[[f64; 2]]) -> ExtentProfile {
        let mut steps = [[0.0f32; 4]; STEPS];
        if xy.is_empty() {
            return ExtentProfile { steps };
        }
        let n = xy.len() as f64;
        let c = xy
            .iter()
            .fold([0.0, 0.0], |s, p| [s[0] + p[0] / n, s[1] + p[1] / n]);
        let centred: Vec<[f64; 2]> = xy.iter().map(|p| [p[0] - c[0], p[1] - c[1]]).collect();
        let hull = scan2twin_geom::footprint::convex_hull(&centred);
        let hull = if hull.is_empty() { centred } else { hull };
        for (k, step) in steps.iter_mut().enumerate() {
            let (extent, centre) = box_at_yaw(&hull, (k as f64 * STEP_DEG).to_radians());
            *step = [
                extent[0] as f32,
                extent[1] as f32,
                (c[0] + centre[0]) as f32,
                (c[1] + centre[1]) as f32,
            ];
        }
        ExtentProfile { steps }
    }

    /// The yaw step at which the view fits a `length_m` × `width_m`
    /// rectangle best (the smallest [`ProfileFit::ratio`]).
    pub fn best_fit(&self, length_m: f64, width_m: f64) -> ProfileFit {
        let (l, w) = (length_m.max(1e-6), width_m.max(1e-6));
        let fit = |k: usize| {
            let s = self.steps[k];
            ProfileFit {
                length_m: s[0] as f64,
                width_m: s[1] as f64,
                yaw_deg: k as f64 * STEP_DEG,
                center_xy: [s[2] as f64, s[3] as f64],
                ratio: (s[0] as f64 / l).max(s[1] as f64 / w),
            }
        };
        (0..STEPS)
            .map(fit)
            .min_by(|a, b| a.ratio.total_cmp(&b.ratio))
            .unwrap_or(ProfileFit {
                length_m: 0.0,
                width_m: 0.0,
                yaw_deg: 0.0,
                center_xy: [0.0, 0.0],
                ratio: 0.0,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two opposite corners of a 3 × 3 m fence turned by 30°: the
    /// minimum-area rectangle lies along the diagonal and is longer than 3 m,
    /// yet at 30° the view fits the 3 × 3 m square.
    #[test]
    fn a_square_seen_at_two_opposite_corners_fits_at_its_own_yaw() {
        let yaw = 30f64.to_radians();
        let (u, v) = ([yaw.cos(), yaw.sin()], [-yaw.sin(), yaw.cos()]);
        let mut local = Vec::new();
        for k in 0..=10 {
            let t = 0.1 * k as f64;
            local.extend([[t, 0.0], [0.0, t], [3.0 - t, 3.0], [3.0, 3.0 - t]]);
        }
        let xy: Vec<[f64; 2]> = local
            .iter()
            .map(|p| {
                [
                    5.0 + p[0] * u[0] + p[1] * v[0],
                    2.0 + p[0] * u[1] + p[1] * v[1],
                ]
            })
            .collect();
        let obb = scan2twin_geom::footprint::min_area_footprint(&xy);
        assert!(obb.length_m > 3.5, "the diagonal rectangle: {obb:?}");
        let fit = ExtentProfile::of_points(&xy).best_fit(3.0, 3.0);
        assert!(fit.ratio <= 1.0 + 1e-6, "{fit:?}");
        assert!(
            (fit.yaw_deg - 30.0).abs() < 1e-9 || (fit.yaw_deg - 120.0).abs() < 1e-9,
            "{fit:?}"
        );
        let centre = [5.0 + 1.5 * (u[0] + v[0]), 2.0 + 1.5 * (u[1] + v[1])];
        assert!((fit.center_xy[0] - centre[0]).hypot(fit.center_xy[1] - centre[1]) < 1e-4);
    }
}
