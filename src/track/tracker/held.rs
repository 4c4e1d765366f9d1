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
use crate::layout::diff::pose_change;
use crate::layout::{Placement, Status};
use crate::track::refine::fits_near;

impl Tracker<'_> {
    /// Puts back the last pose of every facility found within step 1's margin
    /// of it (same model; the move measured as the diff does) where the scan
    /// fits the last pose about as well: fitness at most `hold_last_pose[0]`
    /// lower, RMSE at most a share `hold_last_pose[1]` higher.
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
            let fits = match fits_near(cloud, index, i, &last, &[last, now], bank, params) {
                Ok(fits) => fits,
                Err(e) => {
                    tracing::debug!(facility = %p.facility, why = ?e, "the last pose cannot be scored");
                    continue;
                }
            };
            let (at_last, at_now) = (fits[0], fits[1]);
            let holds = at_last.fitness >= at_now.fitness - fitness_slack
                && at_last.rmse_m <= at_now.rmse_m * (1.0 + rmse_slack);
            tracing::debug!(
                facility = %p.facility,
                model = %p.model,
                moved_m,
                turned_deg,
                fitness_last = at_last.fitness,
                fitness_now = at_now.fitness,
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

/// The same model, seen both times (a dummy's box or a facility kept unseen is
/// not a pose the scan can confirm).
fn comparable(before: &Placement, after: &Placement) -> bool {
    let seen = |s: Status| !matches!(s, Status::NotObserved | Status::Dummy);
    before.model == after.model && seen(before.status) && seen(after.status)
}
