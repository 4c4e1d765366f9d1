//! A move needs evidence: a facility found again close to its last pose keeps
//! that pose when the new scan fits it there as well as where it was found.
//!
//! A sparse, noisy or one-sided view (an AGV's low lidar) places a small
//! object a centimetre or two off wherever it stands, and a fixed move
//! threshold cannot tell that from a creep. The scan can: scored on the same
//! points (those around the last pose), a pose off by the view's bias fits
//! no better than the last pose, while a true creep leaves the last pose's
//! faces where no point is.

use super::Tracker;
use crate::register::score::Fit;
use crate::track::refine::fits_near;
use crate::track::seen;
use scan2twin_geom::layout::diff::pose_change;
use scan2twin_geom::layout::{AxisShift, Layout, Placement, Pose, Status};

impl Tracker<'_> {
    /// Puts back the last pose of every facility found within step 1's margin
    /// of it (same model; the move measured as the diff does) where the scan
    /// fits the last pose about as well: fitness at most `hold_last_pose[0]`
    /// lower (or, on a view of few points, within the noise of a share of
    /// them, [`share_noise`]), RMSE at most a share `hold_last_pose[1]` higher.
    /// First, where the last scan's points' box is known ([`seen`]), the new
    /// scan's box at the last pose decides: still → the last pose; crept alike
    /// at both ends → the last pose moved by that (when the model fits there
    /// as well as at the last pose); views too unlike → the fits decide.
    pub(super) fn hold_unmoved(&mut self) {
        for k in 0..self.placements.len() {
            let Some(before) = self
                .previous
                .facility(&self.placements[k].facility)
                .cloned()
            else {
                continue;
            };
            if !comparable(&before, &self.placements[k]) {
                continue;
            }
            let (moved_m, turned_deg) = pose_change(&before, &self.placements[k]);
            if moved_m > self.params.margin_m || turned_deg > self.params.max_turn_deg {
                continue;
            }
            let Some(i) = self
                .bank
                .entries()
                .iter()
                .position(|e| e.name == before.model)
            else {
                continue;
            };
            if self.by_points_seen(k, i, &before, [moved_m, turned_deg]) {
                continue;
            }
            if self.placements[k].world_from_model != before.world_from_model {
                self.hold_by_fits(k, i, &before, moved_m, turned_deg);
            }
        }
    }

    /// The seen boxes' verdict on placement `k` (module doc of [`seen`]);
    /// false when they give none and the fits must decide. Along an axis
    /// where the machine is longer than its model in both scans the model
    /// fits anywhere along the difference: ICP's slide there is no evidence,
    /// and the points' shift is taken as it is.
    fn by_points_seen(&mut self, k: usize, i: usize, before: &Placement, moved: [f64; 2]) -> bool {
        let [moved_m, turned_deg] = moved;
        let p = self.params.seen;
        if turned_deg > p.max_turn_deg {
            return false;
        }
        let (Some(was), entry) = (before.seen_m, &self.bank.entries()[i]) else {
            return false;
        };
        let last = before.pose();
        let Some(now) = seen::seen_at(self.cloud, &self.index, entry, &last, self.params) else {
            return false;
        };
        let axes = was.shift_to(&now, p.tolerance_m);
        let slack = [0, 1].map(|a| {
            was.length_m(a).min(now.length_m(a)) > entry.max[a] - entry.min[a] + p.tolerance_m
        });
        tracing::debug!(facility = %before.facility, model = %before.model, ?axes, ?slack, was = ?was, now = ?now, "the scan's points against the last scan's");
        let slide = moved_m <= p.max_slide_m;
        let mut shift = [0.0; 2];
        for a in 0..2 {
            match axes[a] {
                AxisShift::Still => {}
                AxisShift::Shifted(s) => shift[a] = s,
                AxisShift::Unclear(_) if slack[a] => {}
                AxisShift::Unclear(middle_m) if slide && middle_m.abs() <= p.tolerance_m => {}
                AxisShift::Unclear(_) => return false,
            }
        }
        if shift != [0.0; 2] {
            return self.shift_by_points(k, i, before, shift, slack);
        }
        if self.placements[k].world_from_model == before.world_from_model {
            return true;
        }
        // A move ICP found beyond a slide stands on its fits: a wall beside
        // the machine keeps one end of its box where it was.
        if !slide {
            return false;
        }
        let at_last = self.fits_at(i, &last, &[last]).map(|(f, _)| f[0]);
        put_back(&mut self.placements[k], before, at_last);
        true
    }

    /// Placement `k` set to its last pose moved by `shift` (model frame, m).
    /// Along an axis without slack the model decides: the shift is taken only
    /// when the model fits there as well as at the best of the last pose and
    /// ICP's (within the noise of a share of the points, [`share_noise`]). A
    /// view that sees one end of an exact model further than before moves
    /// its box, not the machine, and the moved pose then leaves points
    /// unexplained.
    fn shift_by_points(
        &mut self,
        k: usize,
        i: usize,
        before: &Placement,
        shift: [f64; 2],
        slack: [bool; 2],
    ) -> bool {
        let last = before.pose();
        let moved = Pose(last.0 * nalgebra::Translation3::new(shift[0], shift[1], 0.0));
        let now = self.placements[k].pose();
        if now.translation_to(&moved) <= self.params.seen.tolerance_m {
            return true;
        }
        let Some((fits, points)) = self.fits_at(i, &last, &[last, now, moved]) else {
            return false;
        };
        let best = fits[0].fitness.max(fits[1].fitness);
        let noise = share_noise(best, points, self.params.hold_std_errors);
        let pinned = (0..2).any(|a| shift[a] != 0.0 && !slack[a]);
        let takes = !pinned || fits[2].fitness >= best - noise;
        tracing::debug!(facility = %before.facility, ?shift, fitness_last = fits[0].fitness, fitness_now = fits[1].fitness, fitness_moved = fits[2].fitness, noise, takes, "a creep the points show");
        if takes {
            let p = &mut self.placements[k];
            p.world_from_model = moved.to_rows();
            p.position_mm = moved.translation().map(|v| v * 1000.0);
            p.yaw_deg = moved.yaw_deg();
            set_fit(p, &fits[2]);
        }
        takes
    }

    /// The fits of bank model `i` at `poses` on the points around `last`,
    /// and how many points they were scored on.
    fn fits_at(&self, i: usize, last: &Pose, poses: &[Pose]) -> Option<(Vec<Fit>, usize)> {
        let (cloud, index, bank, params) = (self.cloud, &self.index, self.bank, self.params);
        match fits_near(cloud, index, i, last, poses, bank, params) {
            Ok(fits) => Some(fits),
            Err(e) => {
                tracing::debug!(why = ?e, "the last pose cannot be scored");
                None
            }
        }
    }

    /// The last pose put back where the scan fits it about as well as the new one.
    fn hold_by_fits(
        &mut self,
        k: usize,
        i: usize,
        before: &Placement,
        moved_m: f64,
        turned_deg: f64,
    ) {
        let (last, now) = (before.pose(), self.placements[k].pose());
        let (cloud, index, bank, params) = (self.cloud, &self.index, self.bank, self.params);
        let [fitness_slack, rmse_slack] = params.hold_last_pose;
        let (fits, points) = match fits_near(cloud, index, i, &last, &[last, now], bank, params) {
            Ok(fits) => fits,
            Err(e) => {
                tracing::debug!(facility = %before.facility, why = ?e, "the last pose cannot be scored");
                return;
            }
        };
        let (at_last, at_now) = (fits[0], fits[1]);
        let slack = fitness_slack.max(share_noise(at_now.fitness, points, params.hold_std_errors));
        let holds = at_last.fitness >= at_now.fitness - slack
            && at_last.rmse_m <= at_now.rmse_m * (1.0 + rmse_slack);
        tracing::debug!(
            facility = %before.facility,
            model = %before.model,
            moved_m,
            turned_deg,
            fitness_last = at_last.fitness,
            fitness_now = at_now.fitness,
            points,
            slack,
            rmse_last_mm = at_last.rmse_m * 1000.0,
            rmse_now_mm = at_now.rmse_m * 1000.0,
            holds,
            "the last pose against the new one"
        );
        if holds {
            put_back(&mut self.placements[k], before, Some(at_last));
        }
    }
}

/// The placements of `by_icp` that the hold step put back to their pose in
/// `previous` (their pose in `held` is exactly the last one, and ICP's was not).
pub(super) fn held_back(
    by_icp: &[Placement],
    held: &[Placement],
    previous: &Layout,
) -> Vec<Placement> {
    by_icp
        .iter()
        .zip(held)
        .filter(|(icp, now)| {
            let last = previous.facility(&now.facility).map(|p| p.world_from_model);
            last == Some(now.world_from_model) && icp.world_from_model != now.world_from_model
        })
        .map(|(icp, _)| icp.clone())
        .collect()
}

/// The previous pose exactly as it was written, not re-derived, with the
/// scan's figures there (when scored).
fn put_back(p: &mut Placement, before: &Placement, at_last: Option<Fit>) {
    p.world_from_model = before.world_from_model;
    p.position_mm = before.position_mm;
    p.yaw_deg = before.yaw_deg;
    if let Some(f) = at_last {
        set_fit(p, &f);
    }
}

fn set_fit(p: &mut Placement, f: &Fit) {
    p.rmse_m = f.rmse_m;
    p.fitness = f.fitness;
    p.coverage = f.coverage;
}

/// `std_errors` standard errors (three by default) of a share `fitness` of
/// `points` points (binomial):
/// on a sparse view (an AGV's 800 points around a pallet) a pose a
/// centimetre or two along a flat object explains a few dozen points more or
/// fewer whether it moved or not, and a difference within this is no evidence
/// of a move (a 10 cm move of a trash can on such a view explains 46 % more).
/// A dense view's is below `hold_last_pose[0]`, which then stands.
fn share_noise(fitness: f64, points: usize, std_errors: f64) -> f64 {
    let f = fitness.clamp(0.0, 1.0);
    std_errors * (f * (1.0 - f) / points.max(1) as f64).sqrt()
}

/// The same model, seen both times (a dummy's box or a facility kept unseen is
/// not a pose the scan can confirm).
fn comparable(before: &Placement, after: &Placement) -> bool {
    let seen = |s: Status| !matches!(s, Status::NotObserved | Status::Dummy);
    before.model == after.model && seen(before.status) && seen(after.status)
}

#[cfg(test)]
mod tests {
    use super::share_noise;

    #[test]
    fn a_share_of_few_points_is_rough_and_of_many_fine() {
        assert!((share_noise(0.7, 800, 3.0) - 0.0486).abs() < 1e-3);
        assert!(
            share_noise(0.7, 5000, 3.0) < 0.02,
            "a dense view keeps the fixed slack"
        );
        assert_eq!(share_noise(1.0, 10, 3.0), 0.0);
        assert!(share_noise(0.5, 0, 3.0).is_finite());
    }
}
