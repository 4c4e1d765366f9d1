//! Tracking's searches for facilities still lost after the clusters were
//! claimed: footprint hypotheses near the old place, quarter and finer turns,
//! and the verdict on those never found (removed, or not observed).

use std::time::Instant;

use super::Tracker;
use crate::track::boxes::PlacedBox;
use crate::track::search::{search_by_hypotheses, search_turned};
use crate::track::shapes::shape_of;
use crate::track::visibility::{judge_by_floor, judge_by_rays};
use crate::track::Resolution;
use scan2twin_geom::layout::{Placement, Pose, Status};

impl Tracker<'_> {
    /// Step 2b: a lost facility whose model the registration did not rank (a
    /// look-alike won, or nothing fitted well enough) is tried on the clusters
    /// left, from each cluster's box in four quarter turns.
    pub(super) fn search_by_hypotheses(&mut self) {
        let found = search_by_hypotheses(
            self.cloud,
            &self.index,
            self.previous,
            &self.still_lost,
            &self.outcomes,
            &self.outcome_used,
            self.bank,
            self.params,
        );
        for (k, o, r) in found {
            if !self.claimable(o, r.fit.coverage) {
                continue;
            }
            let p = &self.previous.placements[k];
            self.outcome_used[o] = true;
            self.still_lost.retain(|&j| j != k);
            let status = if r.fit.coverage >= self.params.register.score.min_coverage {
                Status::Placed
            } else {
                Status::Uncertain
            };
            let region = self.outcomes[o].region.clone();
            let np = Placement::new(
                p.facility.clone(),
                p.model.clone(),
                status,
                &Pose(r.world_from_model),
                p.extent_m,
            )
            .with_fit(&region, r.fit.rmse_m, r.fit.fitness, r.fit.coverage);
            self.placements.push(np);
            self.facilities[k].resolution = Resolution::Found { region };
        }
    }

    /// Step 2c: turned in place. Quarter-turn guesses from a cluster's box miss a
    /// machine whose cluster was not registered (too odd a shape to preselect);
    /// its old place is tried in turns of `turn_step_deg` about its own centre.
    pub(super) fn search_turned(&mut self) {
        let turned = search_turned(
            self.cloud,
            &self.index,
            self.previous,
            &self.still_lost,
            self.bank,
            self.params,
        );
        for (k, r) in turned {
            let p = &self.previous.placements[k];
            self.still_lost.retain(|&j| j != k);
            let pose = Pose(r.world_from_model);
            let entry = &self.bank.entries()[r.model_index];
            let now = PlacedBox::new(entry, &pose, self.params.explain_grow_m);
            let taken = (0..self.outcomes.len()).find(|&o| {
                !self.outcome_used[o]
                    && now.contains(Pose(self.outcomes[o].box_world_from_model).translation())
            });
            let region = match taken {
                Some(o) => {
                    self.outcome_used[o] = true;
                    self.outcomes[o].region.clone()
                }
                None => p.region.clone(),
            };
            let np = Placement::new(
                p.facility.clone(),
                p.model.clone(),
                Status::Placed,
                &pose,
                p.extent_m,
            )
            .with_fit(&region, r.fit.rmse_m, r.fit.fitness, r.fit.coverage);
            self.placements.push(np);
            self.facilities[k].resolution = Resolution::Found { region };
        }
    }

    /// Step 3: a facility still lost is removed only when its former place was
    /// seen empty; otherwise it is kept at its last pose, `not_observed`.
    pub(super) fn judge_still_lost(&mut self) {
        let t = Instant::now();
        let params = self.params;
        let images = if self.still_lost.is_empty() {
            None
        } else {
            self.images()
        };
        for &k in &self.still_lost {
            let p = &self.previous.placements[k];
            let old = p.pose();
            let shape = shape_of(p, self.bank, self.params.dummy_sample_step_m);
            let evidence = shape
                .as_ref()
                .map(|(entry, samples)| match images.as_deref() {
                    Some(images) => judge_by_rays(
                        images,
                        samples,
                        entry,
                        &old,
                        self.cloud.origin,
                        &params.visibility,
                    ),
                    None => judge_by_floor(
                        self.cloud,
                        &self.index,
                        samples,
                        entry,
                        &old,
                        &params.visibility,
                    ),
                });
            match evidence {
                Some(e) if e.empty => {
                    self.facilities[k].resolution = Resolution::Removed { evidence: e };
                }
                _ => {
                    let mut np = p.clone();
                    np.status = Status::NotObserved;
                    if let Some((entry, _)) = &shape {
                        self.kept_boxes
                            .push(PlacedBox::new(entry, &old, params.explain_grow_m));
                    }
                    self.placements.push(np);
                    self.facilities[k].resolution = Resolution::NotObserved { evidence };
                }
            }
        }
        self.timings.visibility_secs = t.elapsed().as_secs_f64();
    }
}
