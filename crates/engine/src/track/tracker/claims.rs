//! Tracking's steps on the scan's unexplained clusters: register them, let
//! lost facilities claim what their own model fits (or what a dummy's box
//! covers), register what is left of a claimed cluster, and make new
//! facilities of the rest.

use std::time::Instant;

use super::Tracker;
use crate::register::pipeline::{register_clusters, register_regions_with, Clusters, RegionInput};
use crate::register::score::Verdict;
use crate::segment::segment;
use crate::track::boxes::PlacedBox;
use crate::track::building::Building;
use crate::track::search::{match_lost, unexplained_regions, Lost, WellSeen};
use crate::track::shapes::{placement_of, shape_of};
use crate::track::{FacilityTrack, Resolution};
use scan2twin_geom::cloud::Aabb;
use scan2twin_geom::layout::{CandidateScore, FacilityId, Placement, Pose, Status, DUMMY_MODEL};

impl Tracker<'_> {
    /// Step 2: the scan segmented; clusters the accepted facilities do not explain, registered.
    pub(super) fn register_unexplained(&mut self) {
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
            self.params.residual_grow_m,
        );
        for r in &regions {
            let b = &r.region.bounds;
            tracing::debug!(region = %r.region.id, min = ?b.min, max = ?b.max, claim_only = r.claim_only, points = r.points, outside = r.outside, "unexplained cluster");
        }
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
        let images = if inputs.is_empty() {
            None
        } else {
            self.images()
        };
        // Each cluster on its own points (outside the tracked boxes): a fenced
        // cell seen as two far panels stays whole, and no neighbour's corner joins.
        let members: Vec<Vec<usize>> = regions.iter().map(|r| r.members.clone()).collect();
        let clusters = Clusters {
            regions: &inputs,
            members: &members,
            floor_points: &seg.floor_points,
        };
        self.outcomes = register_clusters(
            self.cloud,
            images.as_deref(),
            &clusters,
            self.bank,
            &self.params.register,
            &lost_models,
        );
        self.outcome_used = vec![false; self.outcomes.len()];
        self.claim_only = regions.iter().map(|r| r.claim_only).collect();
        self.timings.search_secs = t.elapsed().as_secs_f64();
    }

    /// Step 2: a lost facility claims the cluster its own model fits.
    pub(super) fn claim_registered(&mut self) {
        let lost_models: Vec<Lost> = self
            .lost
            .iter()
            .map(|&k| {
                let p = &self.previous.placements[k];
                Lost {
                    model: p.model.clone(),
                    last: p.pose(),
                    partial: self
                        .bank
                        .entries()
                        .iter()
                        .any(|e| e.name == p.model && e.partial),
                }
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
    pub(super) fn claimable(&self, o: usize, coverage: f64) -> bool {
        let min = if self.claim_only.get(o).copied().unwrap_or(false) {
            self.params.claim_only_min_coverage
        } else {
            self.params.min_coverage
        };
        coverage >= min
    }

    /// A lost dummy (no library model fitted) is the cluster standing where it stood.
    pub(super) fn claim_for_dummies(&mut self) {
        for k in self.still_lost.clone() {
            let p = &self.previous.placements[k];
            if p.status != Status::Dummy {
                continue;
            }
            let Some((entry, _)) = shape_of(p, self.bank, self.params.dummy_sample_step_m) else {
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
                // Still no model fits and each box holds the other's centre: the
                // same unknown object, its box only drawn from another view.
                let same_box = np.status == Status::Dummy
                    && shape_of(&np, self.bank, self.params.dummy_sample_step_m).is_some_and(
                        |(e, _)| {
                            PlacedBox::new(&e, &np.pose(), self.params.margin_m)
                                .contains(p.pose().translation())
                        },
                    );
                if same_box {
                    tracing::debug!(facility = %p.facility, "a dummy re-found in its own box keeps its pose");
                    np = Placement {
                        region: np.region,
                        ..p.clone()
                    };
                }
                self.placements.push(np);
            }
            self.facilities[k].resolution = Resolution::Found {
                region: self.outcomes[o].region.clone(),
            };
        }
    }

    /// Step 2d: a claimed cluster can hold more than the facility that took it
    /// (an arrival beside a moved machine, merged into one cluster): its points
    /// outside every placed facility's box, when at least `min_new_points`, are
    /// registered as a region of their own. Such a residual becomes a new
    /// facility only when a library model fits it (no sliver dummies).
    pub(super) fn register_residuals(&mut self) {
        let grow = self.params.explain_grow_m;
        let boxes: Vec<PlacedBox> = self
            .placements
            .iter()
            .filter_map(|p| {
                let (entry, _) = shape_of(p, self.bank, self.params.dummy_sample_step_m)?;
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
                bounds: Aabb { min: lo, max: hi }.expanded(self.params.residual_grow_m),
            });
        }
        if residuals.is_empty() {
            return;
        }
        tracing::debug!(
            regions = residuals.len(),
            "step 2d: residuals of claimed clusters registered"
        );
        let images = self.images();
        // The residual's box holds the claimed facility's own points whole:
        // only what joins the residual's main part is registered.
        let mut register = self.params.register;
        register.region.keep_inside_box = false;
        let more = register_regions_with(
            self.cloud,
            images.as_deref(),
            &residuals,
            self.bank,
            &register,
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

    /// Whether outcome `o`'s cluster lies where the last site map saw the
    /// building ([`Building`], `new_objects.building_share`).
    fn is_building(&self, building: Option<&Building>, o: usize) -> bool {
        let (Some(b), Some(input)) = (building, self.inputs.get(o)) else {
            return false;
        };
        let p = &self.params.new_objects;
        let slack_m = self.params.explain_grow_m;
        let share = b.share_in(
            self.cloud,
            &self.index,
            &input.bounds,
            slack_m,
            p.building_min_points,
        );
        let is = share.is_some_and(|s| s >= p.building_share);
        tracing::debug!(region = %input.id, ?share, is, "a new dummy where the last site map saw the building");
        is
    }

    /// Step 4: clusters nobody explains are new facilities, `F-<highest + 1>`, ….
    /// One standing inside a facility kept at its last pose is that facility,
    /// seen too poorly to be sure, not an arrival.
    pub(super) fn add_new(&mut self) {
        let mut next =
            FacilityId::next_after(self.previous.placements.iter().map(|p| p.facility.as_str()));
        // Every facility placed so far: a new one standing inside one of them is
        // that facility seen again, never an arrival beside its own copy.
        let mut taken: Vec<PlacedBox> = self
            .placements
            .iter()
            .filter_map(|p| {
                shape_of(p, self.bank, self.params.dummy_sample_step_m)
                    .map(|(e, _)| PlacedBox::new(&e, &p.pose(), 0.0))
            })
            .collect();
        taken.extend(self.kept_boxes.iter().cloned());
        let building = Building::of(self.previous, self.bank, self.params.explain_grow_m);
        for (o, raw) in self.outcomes.iter().enumerate() {
            if self.outcome_used[o] || raw.points < self.params.min_new_points {
                continue;
            }
            let residual = self.residual.get(o).copied().unwrap_or(false);
            let claim_only = self.claim_only.get(o).copied().unwrap_or(false);
            let out = &raw.preselected_only(&self.params.register.score);
            // A claim-only cluster (mostly inside tracked boxes) or a residual
            // makes a new facility only where a library model fits what lies
            // outside them, well seen: no sliver dummies.
            if (residual || claim_only) && out.verdict != Verdict::Placed {
                continue;
            }
            if claim_only
                && out
                    .candidates
                    .first()
                    .is_none_or(|c| c.fit.coverage < self.params.claim_only_min_coverage)
            {
                continue;
            }
            let Some(mut np) = placement_of(out, self.bank, &self.params.register.score) else {
                continue;
            };
            if np.model == DUMMY_MODEL && self.is_building(building.as_ref(), o) {
                continue;
            }
            // Its box centre, not its model origin: an origin on the edge of the
            // box (a machine's foot at z = 0) is outside a copy of itself.
            let shape = shape_of(&np, self.bank, self.params.dummy_sample_step_m);
            let centre = shape.as_ref().map_or(np.pose().translation(), |(e, _)| {
                np.pose().apply(e.box_centre_m())
            });
            if taken.iter().any(|b| b.contains(centre)) {
                tracing::debug!(region = %out.region, model = %np.model, "a new facility inside a placed one's box is not added");
                continue;
            }
            if let Some((e, _)) = shape {
                taken.push(PlacedBox::new(&e, &np.pose(), 0.0));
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
}
