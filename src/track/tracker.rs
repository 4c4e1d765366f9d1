//! The tracking steps of the module doc, as methods of one [`Tracker`] that
//! holds what the steps hand each other: the placements so far, which known
//! facilities are still lost, and which unexplained clusters are taken.

use std::time::Instant;

use rayon::prelude::*;

use super::crop::CropIndex;
use super::refine::{refine, Refined, Unrefined};
use super::search::{
    match_lost, search_by_hypotheses, search_turned, unexplained_regions, PlacedBox, WellSeen,
};
use super::shapes::{keep_unmoved_poses, placement_of, shape_of};
use super::visibility::{judge_by_floor, judge_by_rays, RangeImages};
use super::{FacilityTrack, Resolution, SearchedRegion, TrackOutcome, TrackParams, TrackTimings};
use crate::cloud::{Aabb, PointCloud};
use crate::layout::{CandidateScore, FacilityId, Layout, Placement, Pose, Status};
use crate::register::bank::ModelBank;
use crate::register::pipeline::{register_regions_with, RegionInput, RegionOutcome};
use crate::register::score::Verdict;
use crate::segment::segment;

/// One tracking run (see [`super::track`]).
pub(super) struct Tracker<'a> {
    cloud: &'a PointCloud,
    previous: &'a Layout,
    bank: &'a ModelBank,
    params: &'a TrackParams,
    index: CropIndex,
    started: Instant,
    timings: TrackTimings,
    /// One per previous facility (in its order), then the added ones.
    facilities: Vec<FacilityTrack>,
    placements: Vec<Placement>,
    /// Boxes of the facilities step 1 accepted (they explain clusters).
    tracked_boxes: Vec<PlacedBox>,
    /// Previous facilities (indices) step 1 lost, and those still lost now.
    lost: Vec<usize>,
    still_lost: Vec<usize>,
    /// The unexplained clusters, registered, and whether one is taken.
    outcomes: Vec<RegionOutcome>,
    outcome_used: Vec<bool>,
    /// Per outcome: mostly inside tracked boxes, so only a lost facility may take it.
    claim_only: Vec<bool>,
    /// Per outcome: the region it was registered from.
    inputs: Vec<RegionInput>,
    /// Per outcome: a residual of a claimed cluster, which becomes a facility
    /// only when a library model fits it.
    residual: Vec<bool>,
    /// Boxes of facilities kept at their last pose (not observed).
    kept_boxes: Vec<PlacedBox>,
}

impl<'a> Tracker<'a> {
    pub fn new(
        cloud: &'a PointCloud,
        previous: &'a Layout,
        bank: &'a ModelBank,
        params: &'a TrackParams,
    ) -> Self {
        let started = Instant::now();
        Tracker {
            cloud,
            previous,
            bank,
            params,
            index: CropIndex::build(cloud, 1.0),
            started,
            timings: TrackTimings::default(),
            facilities: Vec::new(),
            placements: Vec::new(),
            tracked_boxes: Vec::new(),
            lost: Vec::new(),
            still_lost: Vec::new(),
            outcomes: Vec::new(),
            outcome_used: Vec::new(),
            claim_only: Vec::new(),
            inputs: Vec::new(),
            residual: Vec::new(),
            kept_boxes: Vec::new(),
        }
    }

    /// Step 1 only: how many known facilities re-register from their last poses
    /// (what confirms a site alignment).
    pub fn count_tracked(mut self) -> usize {
        self.refine_known();
        self.placements.len()
    }

    pub fn run(mut self) -> TrackOutcome {
        self.refine_known();
        self.register_unexplained();
        self.claim_registered();
        self.claim_for_dummies();
        self.search_by_hypotheses();
        self.search_turned();
        self.register_residuals();
        self.judge_still_lost();
        self.add_new();
        self.finish()
    }

    /// Step 1: every known facility from its last pose (in parallel); accepted
    /// when the score holds and it did not move beyond the margin.
    fn refine_known(&mut self) {
        let (cloud, index, bank, params) = (self.cloud, &self.index, self.bank, self.params);
        let step1: Vec<(Result<Refined, Unrefined>, f64)> = self
            .previous
            .placements
            .par_iter()
            .map(|p| {
                let t = Instant::now();
                let r = if p.status == Status::Dummy {
                    Err(Unrefined::NoModel)
                } else {
                    refine(cloud, index, p, bank, params)
                };
                (r, t.elapsed().as_secs_f64())
            })
            .collect();
        self.timings.refine_secs = self.started.elapsed().as_secs_f64();
        for (k, (p, (r, secs))) in self.previous.placements.iter().zip(&step1).enumerate() {
            let mut f = FacilityTrack::new(&p.facility, &p.model, Resolution::Tracked);
            f.step1_secs = *secs;
            if let Ok(r) = r {
                f.step1_fitness = r.fit.fitness;
                f.step1_coverage = r.fit.coverage;
                f.step1_translation_m = Some(r.translation_m);
                f.step1_rotation_deg = Some(r.rotation_deg);
                f.step1_moved_surface_m = Some(r.moved_surface_m);
                if self.holds(r) {
                    self.accept_refined(p, r);
                    self.facilities.push(f);
                    continue;
                }
            }
            self.lost.push(k);
            self.facilities.push(f);
        }
        tracing::info!(
            tracked = self.placements.len(),
            lost = self.lost.len(),
            refine_secs = self.timings.refine_secs,
            "step 1: facilities re-registered from their last poses"
        );
    }

    fn holds(&self, r: &Refined) -> bool {
        let params = self.params;
        r.fit.fitness >= params.min_fitness
            && r.fit.coverage >= params.min_coverage
            && r.translation_m < params.margin_m
            && r.rotation_deg < params.max_turn_deg
    }

    fn accept_refined(&mut self, p: &Placement, r: &Refined) {
        let pose = Pose(r.world_from_model);
        let status = match p.status {
            Status::Uncertain => Status::Uncertain,
            _ => Status::Placed,
        };
        let mut np = Placement::new(
            p.facility.clone(),
            p.model.clone(),
            status,
            &pose,
            p.extent_m,
        )
        .with_fit(&p.region, r.fit.rmse_m, r.fit.fitness, r.fit.coverage);
        np.candidates = vec![CandidateScore {
            model: p.model.clone(),
            rmse_m: r.fit.rmse_m,
            fitness: r.fit.fitness,
            coverage: r.fit.coverage,
            rejected: None,
        }];
        let entry = &self.bank.entries()[r.model_index];
        self.tracked_boxes
            .push(PlacedBox::new(entry, &pose, self.params.explain_grow_m));
        self.placements.push(np);
    }

    /// Step 2: the scan segmented; clusters the accepted facilities do not explain, registered.
    fn register_unexplained(&mut self) {
        let t = Instant::now();
        let seg = segment(self.cloud, &self.params.segment);
        self.timings.segment_secs = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let regions = unexplained_regions(
            self.cloud,
            &seg,
            &self.tracked_boxes,
            self.params.explained_share,
            // Barely seen clusters only matter when a facility is to be found.
            [
                if self.lost.is_empty() {
                    self.params.min_new_points
                } else {
                    self.params.min_claim_points.min(self.params.min_new_points)
                },
                self.params.min_new_points,
            ],
        );
        let inputs: Vec<RegionInput> = regions.iter().map(|r| r.region.clone()).collect();
        self.inputs = inputs.clone();
        // The lost facilities' own models are tried on every region.
        let entries = self.bank.entries();
        let lost_models: Vec<usize> = self
            .lost
            .iter()
            .filter_map(|&k| {
                let model = &self.previous.placements[k].model;
                entries.iter().position(|e| &e.name == model)
            })
            .collect();
        self.outcomes = register_regions_with(
            self.cloud,
            &inputs,
            self.bank,
            &self.params.register,
            &lost_models,
        );
        self.outcome_used = vec![false; self.outcomes.len()];
        self.claim_only = regions.iter().map(|r| r.claim_only).collect();
        self.timings.search_secs = t.elapsed().as_secs_f64();
    }

    /// Step 2: a lost facility claims the cluster its own model fits.
    fn claim_registered(&mut self) {
        let lost_models: Vec<(String, Pose)> = self
            .lost
            .iter()
            .map(|&k| {
                let p = &self.previous.placements[k];
                (p.model.clone(), p.pose())
            })
            .collect();
        let claims = match_lost(
            &lost_models,
            &self.outcomes,
            self.params.register.score.min_fitness,
            WellSeen {
                min_fitness: self.params.claim_well_seen[0],
                min_coverage: self.params.claim_well_seen[1],
            },
            self.params.claim_share,
        );
        for (l, &k) in self.lost.iter().enumerate() {
            let p = &self.previous.placements[k];
            let Some(c) = claims.iter().find(|c| {
                c.lost == l
                    && self.claimable(
                        c.outcome,
                        self.outcomes[c.outcome].candidates[c.candidate]
                            .fit
                            .coverage,
                    )
            }) else {
                self.still_lost.push(k);
                continue;
            };
            self.outcome_used[c.outcome] = true;
            let out = &self.outcomes[c.outcome];
            let cand = &out.candidates[c.candidate];
            let status = if c.candidate == 0 && out.verdict == Verdict::Placed {
                Status::Placed
            } else {
                Status::Uncertain
            };
            let mut np = Placement::new(
                p.facility.clone(),
                p.model.clone(),
                status,
                &Pose(cand.world_from_model),
                p.extent_m,
            )
            .with_fit(
                &out.region,
                cand.fit.rmse_m,
                cand.fit.fitness,
                cand.fit.coverage,
            );
            np.candidates = out.candidates.iter().map(CandidateScore::from).collect();
            self.placements.push(np);
            self.facilities[k].resolution = Resolution::Found {
                region: out.region.clone(),
            };
        }
    }

    /// Whether outcome `o` may be taken by a lost facility whose model covers
    /// it this much: as much as step 1 asks (a small cluster that a big model
    /// explains is not that model), and a claim-only region (mostly inside
    /// tracked boxes, or barely seen) more, not a sliver of a neighbour.
    fn claimable(&self, o: usize, coverage: f64) -> bool {
        let min = if self.claim_only.get(o).copied().unwrap_or(false) {
            self.params.claim_only_min_coverage
        } else {
            self.params.min_coverage
        };
        coverage >= min
    }

    /// A lost dummy (no library model fitted) is the cluster standing where it stood.
    fn claim_for_dummies(&mut self) {
        for k in self.still_lost.clone() {
            let p = &self.previous.placements[k];
            if p.status != Status::Dummy {
                continue;
            }
            let Some((entry, _)) = shape_of(p, self.bank) else {
                continue;
            };
            let own = PlacedBox::new(&entry, &p.pose(), self.params.margin_m);
            let Some(o) = (0..self.outcomes.len()).find(|&o| {
                !self.outcome_used[o]
                    && own.contains(Pose(self.outcomes[o].box_world_from_model).translation())
            }) else {
                continue;
            };
            self.outcome_used[o] = true;
            self.still_lost.retain(|&j| j != k);
            if let Some(mut np) =
                placement_of(&self.outcomes[o], self.bank, &self.params.register.score)
            {
                np.facility = p.facility.clone();
                self.placements.push(np);
            }
            self.facilities[k].resolution = Resolution::Found {
                region: self.outcomes[o].region.clone(),
            };
        }
    }

    /// Step 2b: a lost facility whose model the registration did not rank (a
    /// look-alike won, or nothing fitted well enough) is tried on the clusters
    /// left, from each cluster's box in four quarter turns.
    fn search_by_hypotheses(&mut self) {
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
    fn search_turned(&mut self) {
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
    fn judge_still_lost(&mut self) {
        let t = Instant::now();
        let params = self.params;
        let images = if self.still_lost.is_empty() {
            None
        } else {
            RangeImages::build(self.cloud, &params.visibility)
        };
        for &k in &self.still_lost {
            let p = &self.previous.placements[k];
            let old = p.pose();
            let shape = shape_of(p, self.bank);
            let evidence = shape.as_ref().map(|(entry, samples)| match &images {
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

    /// Step 2d: a claimed cluster can hold more than the facility that took it
    /// (an arrival beside a moved machine, merged into one cluster): its points
    /// outside every placed facility's box, when at least `min_new_points`, are
    /// registered as a region of their own. Such a residual becomes a new
    /// facility only when a library model fits it (no sliver dummies).
    fn register_residuals(&mut self) {
        let grow = self.params.explain_grow_m;
        let boxes: Vec<PlacedBox> = self
            .placements
            .iter()
            .filter_map(|p| {
                let (entry, _) = shape_of(p, self.bank)?;
                Some(PlacedBox::new(&entry, &p.pose(), grow))
            })
            .collect();
        let mut residuals = Vec::new();
        for (o, input) in self.inputs.iter().enumerate() {
            if !self.outcome_used.get(o).copied().unwrap_or(false) {
                continue;
            }
            let b = &input.bounds;
            let floor = b.min[2] + self.params.segment.min_height_m;
            let rest: Vec<[f64; 3]> = self
                .index
                .indices(self.cloud, b)
                .into_iter()
                .map(|i| self.cloud.world(i))
                .filter(|w| w[2] > floor && !boxes.iter().any(|x| x.contains(*w)))
                .collect();
            if rest.len() < self.params.min_new_points {
                continue;
            }
            let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            for w in &rest {
                for k in 0..3 {
                    lo[k] = lo[k].min(w[k]);
                    hi[k] = hi[k].max(w[k]);
                }
            }
            lo[2] = b.min[2];
            residuals.push(RegionInput {
                id: format!("{}+", input.id),
                bounds: Aabb { min: lo, max: hi }.expanded(0.1),
            });
        }
        if residuals.is_empty() {
            return;
        }
        tracing::debug!(
            regions = residuals.len(),
            "step 2d: residuals of claimed clusters registered"
        );
        let more = register_regions_with(
            self.cloud,
            &residuals,
            self.bank,
            &self.params.register,
            &[],
        );
        let n = more.len();
        self.outcomes.extend(more);
        self.outcome_used.extend(std::iter::repeat_n(false, n));
        self.claim_only.extend(std::iter::repeat_n(false, n));
        self.residual.resize(self.outcomes.len() - n, false);
        self.residual.extend(std::iter::repeat_n(true, n));
        self.inputs.extend(residuals);
    }

    /// Step 4: clusters nobody explains are new facilities, `F-<highest + 1>`, ….
    /// One standing inside a facility kept at its last pose is that facility,
    /// seen too poorly to be sure, not an arrival.
    fn add_new(&mut self) {
        let mut next =
            FacilityId::next_after(self.previous.placements.iter().map(|p| p.facility.as_str()));
        for (o, out) in self.outcomes.iter().enumerate() {
            if self.outcome_used[o]
                || self.claim_only.get(o).copied().unwrap_or(false)
                || out.points < self.params.min_new_points
            {
                continue;
            }
            if self.residual.get(o).copied().unwrap_or(false) && out.verdict == Verdict::Dummy {
                continue;
            }
            let out = &out.preselected_only(&self.params.register.score);
            let Some(mut np) = placement_of(out, self.bank, &self.params.register.score) else {
                continue;
            };
            let centre = np.pose().translation();
            if self.kept_boxes.iter().any(|b| b.contains(centre)) {
                continue;
            }
            np.facility = next.to_string();
            next.0 += 1;
            self.facilities.push(FacilityTrack::new(
                &np.facility,
                &np.model,
                Resolution::Added {
                    region: out.region.clone(),
                },
            ));
            self.placements.push(np);
        }
    }

    fn finish(mut self) -> TrackOutcome {
        let searched = self.searched();
        keep_unmoved_poses(&mut self.placements, self.previous, self.bank, self.params);
        self.placements.sort_by(|a, b| a.facility.cmp(&b.facility));
        self.timings.total_secs = self.started.elapsed().as_secs_f64();
        tracing::info!(timings = ?self.timings, "tracking done");
        TrackOutcome {
            layout: Layout {
                units: self.previous.units.clone(),
                placements: self.placements,
                ..Layout::default()
            },
            searched,
            facilities: self.facilities,
            timings: self.timings,
        }
    }

    /// Every registered cluster, its best model and who took it.
    fn searched(&self) -> Vec<SearchedRegion> {
        self.outcomes
            .iter()
            .map(|o| SearchedRegion {
                region: o.region.clone(),
                points: o.points,
                best_model: o
                    .candidates
                    .first()
                    .filter(|_| o.verdict != Verdict::Dummy)
                    .map(|c| c.model.clone()),
                fitness: o.candidates.first().map_or(0.0, |c| c.fit.fitness),
                coverage: o.candidates.first().map_or(0.0, |c| c.fit.coverage),
                facility: self
                    .facilities
                    .iter()
                    .find(|f| match &f.resolution {
                        Resolution::Found { region } | Resolution::Added { region } => {
                            *region == o.region
                        }
                        _ => false,
                    })
                    .map(|f| f.facility.clone()),
            })
            .collect()
    }
}
