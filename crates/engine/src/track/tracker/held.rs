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
use crate::track::refine::fits_near;
use scan2twin_geom::layout::diff::pose_change;
use scan2twin_geom::layout::{Placement, Status};

impl Tracker<'_> {
    /// Puts back the last pose of every facility found within step 1's margin
    /// of it (same model; the move measured as the diff does) where the scan
    /// fits the last pose about as well: fitness at most `hold_last_pose[0]`
    /// lower (or, on a view of few points, within the noise of a share of
    /// them, [`share_noise`]), RMSE at most a share `hold_last_pose[1]` higher.
    pub(super) fn hold_unmoved(&mut self) {
        let (cloud, index, bank, params) = (self.cloud, &self.index, self.bank, self.params);
        let [fitness_slack, rmse_slack] = params.hold_last_pose;
        for p in self.placements.iter_mut() {
            let Some(before) = self.previous.facility(&p.facility) else {
                continue;
            };
            if !comparable(before, p) || p.world_from_model == before.world_from_model {
                continue;
            }
            let (last, now) = (before.pose(), p.pose());
            // As the diff measures it: between box centres, a turn by the
            // model's symmetry (a pallet found the other way round) is none.
            let (moved_m, turned_deg) = pose_change(before, p);
            if moved_m > params.margin_m || turned_deg > params.max_turn_deg {
                continue;
            }
            let Some(i) = bank.entries().iter().position(|e| e.name == p.model) else {
                continue;
            };
            let (fits, points) = match fits_near(cloud, index, i, &last, &[last, now], bank, params)
            {
                Ok(fits) => fits,
                Err(e) => {
                    tracing::debug!(facility = %p.facility, why = ?e, "the last pose cannot be scored");
                    continue;
                }
            };
            let (at_last, at_now) = (fits[0], fits[1]);
            let slack =
                fitness_slack.max(share_noise(at_now.fitness, points, params.hold_std_errors));
            let holds = at_last.fitness >= at_now.fitness - slack
                && at_last.rmse_m <= at_now.rmse_m * (1.0 + rmse_slack);
            tracing::debug!(
                facility = %p.facility,
                model = %p.model,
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
                // The previous pose exactly as it was written, not re-derived.
                p.world_from_model = before.world_from_model;
                p.position_mm = before.position_mm;
                p.yaw_deg = before.yaw_deg;
                p.rmse_m = at_last.rmse_m;
                p.fitness = at_last.fitness;
                p.coverage = at_last.coverage;
            }
        }
    }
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
