//! A drifting map drifts smoothly along its path, and a straight map does not
//! bend: what station alignment may conclude from the stations' fits together.
//!
//! An AGV records its stops in the order it drove them, and SLAM error grows
//! along that path, so neighbouring stops carry nearly the same correction.
//! A stop's own fit can still be pulled away — by a machine that moved since
//! the last scan (its old surface is in the map), by a stop that sees little
//! but one wall. So every stop's correction is compared with the median of its
//! path window (the stops up to `half_window` before and after it, each
//! correction taken at this stop's position, component by component): a fit
//! farther than the tolerance from it is replaced by it. The median keeps a
//! step in the drift (a loop closure, a new session) and ignores up to
//! `half_window` astray fits in the window; a stop with too few points gets
//! the window's median too, so it is not left behind its corrected neighbours.
//!
//! And when (nearly) every station's correction agrees with the scan's common
//! one, the map is straight: what they found is the site alignment's residual, left to
//! settling on the facilities (rigid, as the whole scan is) — a tripod survey
//! stays exactly as it was read.

use scan2twin_geom::layout::Pose;

/// What station alignment found for one station.
#[derive(Debug, Clone, PartialEq)]
pub struct StationShift {
    /// Index into the cloud's `sensor_origins`.
    pub station: usize,
    /// The world correction found (site frame).
    pub correction: Pose,
    /// How far it moves the station's position (m).
    pub shift_m: f64,
    /// Share of the station's points the map explains before and after the fit.
    pub explained_before: f64,
    pub explained: f64,
    /// Whether the station's points were moved by it.
    pub applied: bool,
    /// Whether `correction` is its path window's median rather than its own
    /// fit's (this module).
    pub from_neighbours: bool,
}

/// At least this many fitted stations for a window's median, and for telling
/// a straight map from a bent one.
const MIN_FITS: usize = 3;

/// Tolerances of the comparisons (`[align.stations] path_*`).
#[derive(Debug, Clone, Copy)]
pub(super) struct PathTolerance {
    pub agree_m: f64,
    pub agree_deg: f64,
    pub half_window: usize,
    pub straight_share: f64,
}

/// Replaces each station's correction in `fits` (one entry per station, in the
/// file's order; `None` where a station had too few points) that its path
/// window's median contradicts (module doc), and fills the stations without a
/// fit with it. `positions` are where the corrections act. Returns the
/// stations whose correction is now their neighbours'.
pub(super) fn reconcile_path(
    fits: &mut [Option<StationShift>],
    positions: &[[f64; 3]],
    tol: PathTolerance,
) -> Vec<usize> {
    let medians: Vec<Option<Pose>> = (0..fits.len())
        .map(|k| {
            let lo = k.saturating_sub(tol.half_window);
            let hi = (k + tol.half_window + 1).min(fits.len());
            let window: Vec<&Pose> = fits[lo..hi]
                .iter()
                .flatten()
                .map(|f| &f.correction)
                .collect();
            (window.len() >= MIN_FITS).then(|| median_at(&window, positions[k]))
        })
        .collect();
    let mut replaced = Vec::new();
    for (k, median) in medians.into_iter().enumerate() {
        let Some(median) = median else { continue };
        match &mut fits[k] {
            Some(fit) if agree(&fit.correction, &median, positions[k], tol) => {}
            Some(fit) => {
                fit.correction = median;
                fit.from_neighbours = true;
                replaced.push(k);
            }
            None => {
                fits[k] = Some(StationShift {
                    station: k,
                    correction: median,
                    shift_m: 0.0,
                    explained_before: 0.0,
                    explained: 0.0,
                    applied: false,
                    from_neighbours: true,
                });
                replaced.push(k);
            }
        }
    }
    replaced
}

/// Whether at least `straight_share` of the stations' corrections agree with
/// their common one (each taken at its own station): a straight map, a stop
/// astray here and there (module doc). Needs
/// [`MIN_FITS`] fitted stations; fewer cannot tell.
pub(super) fn is_straight(
    fits: &[Option<StationShift>],
    positions: &[[f64; 3]],
    tol: PathTolerance,
) -> bool {
    let fitted: Vec<&StationShift> = fits.iter().flatten().collect();
    if fitted.len() < MIN_FITS {
        return false;
    }
    let n = positions.len().max(1) as f64;
    let centre = [0, 1, 2].map(|i| positions.iter().map(|p| p[i]).sum::<f64>() / n);
    let all: Vec<&Pose> = fitted.iter().map(|f| &f.correction).collect();
    let common = median_at(&all, centre);
    let agreeing = fitted
        .iter()
        .filter(|f| agree(&f.correction, &common, positions[f.station], tol))
        .count();
    agreeing as f64 >= tol.straight_share * fitted.len() as f64
}

/// Whether `a` and `b` move `at` to within `agree_m` of each other and differ
/// in heading by at most `agree_deg`.
fn agree(a: &Pose, b: &Pose, at: [f64; 3], tol: PathTolerance) -> bool {
    let (p, q) = (a.apply(at), b.apply(at));
    let d = (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f64>().sqrt();
    d <= tol.agree_m && yaw_gap_deg(a, b) <= tol.agree_deg
}

/// Heading difference of two upright corrections, degrees in [0, 180].
fn yaw_gap_deg(a: &Pose, b: &Pose) -> f64 {
    let d = (a.yaw_deg() - b.yaw_deg()).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// The upright correction that moves `at` by the component-wise median of how
/// far `poses` move it, turned about `at` by the median of their headings
/// (corrections are tenths of a degree: headings do not wrap).
fn median_at(poses: &[&Pose], at: [f64; 3]) -> Pose {
    let moved: Vec<[f64; 3]> = poses.iter().map(|p| p.apply(at)).collect();
    let to = [0, 1, 2].map(|i| median(moved.iter().map(|m| m[i]).collect()));
    let yaw = median(poses.iter().map(|p| p.yaw_deg()).collect());
    Pose::from_xyz_yaw(to, yaw).compose(&Pose::from_xyz_yaw([-at[0], -at[1], -at[2]], 0.0))
}

/// The median (the mean of the middle two for an even count); 0 for none.
fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        (v[m - 1] + v[m]) / 2.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOL: PathTolerance = PathTolerance {
        agree_m: 0.015,
        agree_deg: 0.1,
        half_window: 3,
        straight_share: 0.8,
    };

    fn fit(station: usize, dx_m: f64, yaw_deg: f64, at: [f64; 3]) -> Option<StationShift> {
        let correction = Pose::from_xyz_yaw([at[0] + dx_m, at[1], at[2]], yaw_deg)
            .compose(&Pose::from_xyz_yaw([-at[0], -at[1], -at[2]], 0.0));
        Some(StationShift {
            station,
            correction,
            shift_m: dx_m.abs(),
            explained_before: 0.8,
            explained: 0.9,
            applied: true,
            from_neighbours: false,
        })
    }

    fn path(n: usize) -> Vec<[f64; 3]> {
        (0..n).map(|k| [k as f64 * 5.0, 2.0, 0.7]).collect()
    }

    #[test]
    fn astray_fits_take_their_windows_median_and_smooth_drift_stays() {
        let positions = path(12);
        // Drift growing 0.5 cm a stop; stops 6 and 7 pulled 4–6 cm off it, stop 3 without a fit.
        let mut fits: Vec<_> = (0..12)
            .map(|k| {
                let dx = 0.005 * k as f64
                    + [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.04, 0.06][..]
                        .get(k)
                        .copied()
                        .unwrap_or(0.0);
                fit(k, dx, 0.0, positions[k])
            })
            .collect();
        fits[3] = None;
        let replaced = reconcile_path(&mut fits, &positions, TOL);
        assert_eq!(replaced, vec![3, 6, 7]);
        for k in [3, 6, 7] {
            let f = fits[k].as_ref().unwrap();
            assert!(f.from_neighbours);
            let dx = f.correction.apply(positions[k])[0] - positions[k][0];
            assert!(
                (dx - 0.005 * k as f64).abs() < TOL.agree_m,
                "stop {k}: {dx}"
            );
        }
        assert!(
            !is_straight(&fits, &positions, TOL),
            "5.5 cm of drift is a bent map"
        );
    }

    #[test]
    fn a_step_in_the_drift_is_kept_and_a_straight_map_recognised() {
        let positions = path(8);
        let mut step: Vec<_> = (0..8)
            .map(|k| fit(k, if k < 4 { 0.0 } else { 0.03 }, 0.0, positions[k]))
            .collect();
        assert!(reconcile_path(&mut step, &positions, TOL).is_empty());
        assert!(!is_straight(&step, &positions, TOL));
        // Every stop 2 cm and 0.09° off alike: the site alignment's residual.
        let common = Pose::from_xyz_yaw([0.02, 0.0, 0.0], 0.09);
        let same: Vec<_> = (0..8)
            .map(|k| {
                let mut f = fit(k, 0.0, 0.0, positions[k]);
                f.as_mut().unwrap().correction = common;
                f
            })
            .collect();
        assert!(is_straight(&same, &positions, TOL));
        // Two stations cannot tell.
        assert!(!is_straight(&same[..2], &positions[..2], TOL));
    }
}
