//! The tracking steps of the module doc, as methods of one [`Tracker`] that
//! holds what the steps hand each other: the placements so far, which known
//! facilities are still lost, and which unexplained clusters are taken.
//! Step 1 (re-registration from the last poses) and the outcome are here; the
//! clusters' steps in [`claims`], the searches for the still lost in [`lost`],
//! the last poses a scan does not reject in [`held`].

mod claims;
mod held;
mod lost;

use std::cell::OnceCell;
use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;

use super::boxes::PlacedBox;
use super::crop::CropIndex;
use super::refine::{refine, Refined, Unrefined};
use super::shapes::keep_unmoved_poses;
use super::{FacilityTrack, Resolution, SearchedRegion, TrackOutcome, TrackParams, TrackTimings};
use crate::register::bank::ModelBank;
use crate::register::pipeline::{RegionInput, RegionOutcome};
use crate::register::score::Verdict;
use held::held_back;
use scan2twin_geom::cloud::range_images::RangeImages;
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::{CandidateScore, Layout, Placement, Pose, Status};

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
    /// The scan's range images, built when first needed (`None` inside: no stations).
    images: OnceCell<Option<Arc<RangeImages>>>,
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
            index: CropIndex::build(cloud, params.crop_cell_m),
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
            images: OnceCell::new(),
        }
    }

    /// The scan's range images (built on first use), when it has stations.
    fn images(&self) -> Option<Arc<RangeImages>> {
        self.images
            .get_or_init(|| {
                RangeImages::build(self.cloud, self.params.visibility.bin_deg).map(Arc::new)
            })
            .clone()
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
                tracing::debug!(
                    facility = %p.facility,
                    fitness = r.fit.fitness,
                    coverage = r.fit.coverage,
                    rmse_m = r.fit.rmse_m,
                    points = r.points,
                    moved_m = r.translation_m,
                    turned_deg = r.rotation_deg,
                    "step 1: refined from the last pose"
                );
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

    fn finish(mut self) -> TrackOutcome {
        let searched = self.searched();
        keep_unmoved_poses(&mut self.placements, self.previous, self.bank, self.params);
        let by_icp = self.placements.clone();
        self.hold_unmoved();
        let held = held_back(&by_icp, &self.placements, self.previous);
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
            held,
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
