//! Tracking: a previous layout carried onto a new scan, facility ids kept.
//!
//! Owns the `register --initial` step of DESIGN.md ("Tracking"); registration
//! itself, segmentation and the diff are left to `register`, `segment` and `layout`.
//!
//! 1. [`refine`]: every known facility is re-registered from its last pose, by
//!    ICP inside a margin around it (in parallel). Most machines do not move, so
//!    this is the cheap common case; it is accepted when the score holds.
//! 2. [`search`]: the scan is segmented and clusters the accepted facilities do
//!    not explain are registered; a facility step 1 lost is matched to a cluster
//!    its own model fits (moved across the hall, same id); failing that, its
//!    model is tried on the leftover clusters' boxes and turned at its old place.
//!    A dummy claims the cluster standing where it stood.
//! 3. [`visibility`]: a facility still missing is `removed` only when the scan
//!    saw its former place empty; occluded or out of range it is `not_observed`
//!    and keeps its last pose.
//! 4. Clusters nobody explains become new facilities, `F-<highest + 1>`, ….
//!
//! A refined pose whose change the model's surface does not show (a round bin
//! turning under ICP) keeps the last pose, so noise never becomes a move.
//! The diff ([`crate::layout::diff`]) then compares the layouts by facility id.

pub mod crop;
pub mod refine;
pub mod search;
pub mod visibility;

use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

use crate::cloud::PointCloud;
use crate::layout::{CandidateScore, FacilityId, Layout, Placement, Pose, ScanRef, Status};
use crate::register::bank::{Levels, ModelBank, ModelEntry};
use crate::register::layout::to_layout;
use crate::register::pipeline::{register_regions, RegisterParams};
use crate::register::score::Verdict;
use crate::segment::{segment, SegmentParams};
use crop::CropIndex;
use refine::{refine, Unrefined};
use search::{match_lost, search_by_hypotheses, search_turned, unexplained_regions, PlacedBox};
use visibility::{judge_by_floor, judge_by_rays, PlaceEvidence, RangeImages, VisibilityParams};

/// Everything tracking can be told, with defaults for factory halls.
#[derive(Debug, Clone)]
pub struct TrackParams {
    /// The box around a last pose is the model's box grown by this (m); a refined
    /// pose that moved farther is not accepted. Default 0.3.
    pub margin_m: f64,
    /// ICP correspondence distances at the middle and the fine level (m). Default [0.15, 0.03].
    pub icp_distances_m: [f64; 2],
    /// Step 1 accepts a refined pose with at least this fitness … Default 0.8.
    pub min_fitness: f64,
    /// … and this coverage. Default 0.15.
    pub min_coverage: f64,
    /// … turned by at most this (degrees). Default 15.
    pub max_turn_deg: f64,
    /// A refined pose that moves the model's surface less than this on average
    /// (point to plane, m) keeps the last pose: the change is not observable (symmetric
    /// models turn freely under ICP). Default 0.003.
    pub same_surface_m: f64,
    /// A facility lost near its old place is tried turned by multiples of this (degrees). Default 15.
    pub turn_step_deg: f64,
    /// A cluster is explained when this share of its points lies in tracked boxes. Default 0.7.
    pub explained_share: f64,
    /// Tracked boxes are grown by this for explaining clusters (m). Default 0.15.
    pub explain_grow_m: f64,
    /// Fewer unexplained points than this in a cluster make no new facility. Default 300.
    pub min_new_points: usize,
    /// A lost facility claims a cluster where its model's score is at least this
    /// share of the cluster's best. Default 0.8.
    pub claim_share: f64,
    /// Registration of unexplained clusters (also dof, score and region settings of step 1).
    pub register: RegisterParams,
    pub segment: SegmentParams,
    pub visibility: VisibilityParams,
}

impl Default for TrackParams {
    fn default() -> Self {
        TrackParams {
            margin_m: 0.3,
            icp_distances_m: [0.15, 0.03],
            min_fitness: 0.8,
            min_coverage: 0.15,
            max_turn_deg: 15.0,
            same_surface_m: 0.003,
            turn_step_deg: 15.0,
            explained_share: 0.7,
            explain_grow_m: 0.15,
            min_new_points: 300,
            claim_share: 0.8,
            register: RegisterParams::default(),
            segment: SegmentParams::default(),
            visibility: VisibilityParams::default(),
        }
    }
}

/// How tracking resolved one facility.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "how")]
pub enum Resolution {
    /// Re-registered from its last pose (step 1).
    Tracked,
    /// Lost in step 1, found in an unexplained cluster (step 2).
    Found { region: String },
    /// Its former place was seen empty (step 3): not in the new layout.
    Removed { evidence: PlaceEvidence },
    /// Its former place was not seen well enough (step 3): kept at its last pose.
    NotObserved { evidence: Option<PlaceEvidence> },
    /// A cluster nobody explained (step 4).
    Added { region: String },
}

/// One facility's tracking result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FacilityTrack {
    pub facility: String,
    pub model: String,
    pub resolution: Resolution,
    /// Step 1's score at the refined pose (zero when the box was empty).
    pub step1_fitness: f64,
    pub step1_coverage: f64,
    /// Step 1's pose change (m, degrees), when it ran.
    pub step1_translation_m: Option<f64>,
    pub step1_rotation_deg: Option<f64>,
    /// Step 1's mean surface motion (point to plane from the last pose, m), when it ran.
    pub step1_moved_surface_m: Option<f64>,
    pub step1_secs: f64,
}

/// An unexplained cluster registered in step 2, and who took it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SearchedRegion {
    pub region: String,
    pub points: usize,
    /// The registration's best model and its fit (none when nothing fitted).
    pub best_model: Option<String>,
    pub fitness: f64,
    pub coverage: f64,
    /// The facility that claimed it (a lost one or a new one), if any.
    pub facility: Option<String>,
}

/// Seconds per step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct TrackTimings {
    /// Step 1 for every facility, including the crop index.
    pub refine_secs: f64,
    pub segment_secs: f64,
    /// Registration of the unexplained clusters (steps 2 and 4).
    pub search_secs: f64,
    pub visibility_secs: f64,
    pub total_secs: f64,
}

/// The new layout and how each facility got there.
#[derive(Debug, Clone)]
pub struct TrackOutcome {
    /// Sorted by facility id; `scan` is left empty for the caller to fill.
    pub layout: Layout,
    /// Previous facilities in their order, then the added ones.
    pub facilities: Vec<FacilityTrack>,
    /// The clusters step 1 left unexplained, in segmentation order.
    pub searched: Vec<SearchedRegion>,
    pub timings: TrackTimings,
}

/// Carries `previous` onto `cloud` (module doc). Never panics on an empty cloud
/// or layout: every known facility then ends `not_observed`.
pub fn track(
    cloud: &PointCloud,
    previous: &Layout,
    bank: &ModelBank,
    params: &TrackParams,
) -> TrackOutcome {
    let span = tracing::info_span!("track", facilities = previous.placements.len());
    let _enter = span.enter();
    let started = Instant::now();
    let mut timings = TrackTimings::default();

    // Step 1: every known facility from its last pose.
    let index = CropIndex::build(cloud, 1.0);
    let step1: Vec<(Result<refine::Refined, Unrefined>, f64)> = previous
        .placements
        .par_iter()
        .map(|p| {
            let t = Instant::now();
            let r = if p.status == Status::Dummy {
                Err(Unrefined::NoModel)
            } else {
                refine(cloud, &index, p, bank, params)
            };
            (r, t.elapsed().as_secs_f64())
        })
        .collect();
    timings.refine_secs = started.elapsed().as_secs_f64();

    let mut facilities: Vec<FacilityTrack> = Vec::new();
    let mut placements: Vec<Placement> = Vec::new();
    let mut tracked_boxes: Vec<PlacedBox> = Vec::new();
    let mut lost: Vec<usize> = Vec::new();
    for (k, (p, (r, secs))) in previous.placements.iter().zip(&step1).enumerate() {
        let mut f = FacilityTrack {
            facility: p.facility.clone(),
            model: p.model.clone(),
            resolution: Resolution::Tracked,
            step1_fitness: 0.0,
            step1_coverage: 0.0,
            step1_translation_m: None,
            step1_rotation_deg: None,
            step1_moved_surface_m: None,
            step1_secs: *secs,
        };
        if let Ok(r) = r {
            f.step1_fitness = r.fit.fitness;
            f.step1_coverage = r.fit.coverage;
            f.step1_translation_m = Some(r.translation_m);
            f.step1_rotation_deg = Some(r.rotation_deg);
            f.step1_moved_surface_m = Some(r.moved_surface_m);
            let holds = r.fit.fitness >= params.min_fitness
                && r.fit.coverage >= params.min_coverage
                && r.translation_m < params.margin_m
                && r.rotation_deg < params.max_turn_deg;
            if holds {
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
                );
                np.region = p.region.clone();
                np.rmse_m = r.fit.rmse_m;
                np.fitness = r.fit.fitness;
                np.coverage = r.fit.coverage;
                np.candidates = vec![CandidateScore {
                    model: p.model.clone(),
                    rmse_m: r.fit.rmse_m,
                    fitness: r.fit.fitness,
                    coverage: r.fit.coverage,
                }];
                let entry = &bank.entries()[r.model_index];
                tracked_boxes.push(PlacedBox::new(entry, &pose, params.explain_grow_m));
                placements.push(np);
                facilities.push(f);
                continue;
            }
        }
        lost.push(k);
        facilities.push(f);
    }
    tracing::info!(
        tracked = placements.len(),
        lost = lost.len(),
        refine_secs = timings.refine_secs,
        "step 1: facilities re-registered from their last poses"
    );

    // Step 2: unexplained clusters, registered; lost facilities claim theirs.
    let t = Instant::now();
    let seg = segment(cloud, &params.segment);
    timings.segment_secs = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let regions = unexplained_regions(
        cloud,
        &seg,
        &tracked_boxes,
        params.explained_share,
        params.min_new_points,
    );
    let outcomes = register_regions(cloud, &regions, bank, &params.register);
    timings.search_secs = t.elapsed().as_secs_f64();
    let lost_models: Vec<(String, Pose)> = lost
        .iter()
        .map(|&k| {
            let p = &previous.placements[k];
            (p.model.clone(), p.pose())
        })
        .collect();
    let claims = match_lost(
        &lost_models,
        &outcomes,
        params.register.score.min_fitness,
        params.claim_share,
    );
    let mut outcome_used = vec![false; outcomes.len()];
    let mut still_lost: Vec<usize> = Vec::new();
    for (l, &k) in lost.iter().enumerate() {
        let p = &previous.placements[k];
        let Some(c) = claims.iter().find(|c| c.lost == l) else {
            still_lost.push(k);
            continue;
        };
        outcome_used[c.outcome] = true;
        let out = &outcomes[c.outcome];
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
        );
        np.region = out.region.clone();
        np.rmse_m = cand.fit.rmse_m;
        np.fitness = cand.fit.fitness;
        np.coverage = cand.fit.coverage;
        np.candidates = out
            .candidates
            .iter()
            .map(|c| CandidateScore {
                model: c.model.clone(),
                rmse_m: c.fit.rmse_m,
                fitness: c.fit.fitness,
                coverage: c.fit.coverage,
            })
            .collect();
        placements.push(np);
        facilities[k].resolution = Resolution::Found {
            region: out.region.clone(),
        };
    }

    // A dummy (no library model fitted) is the cluster that stands where it stood.
    for (l, &k) in lost.iter().enumerate() {
        let p = &previous.placements[k];
        if p.status != Status::Dummy || claims.iter().any(|c| c.lost == l) {
            continue;
        }
        let Some((entry, _)) = shape_of(p, bank) else {
            continue;
        };
        let own = PlacedBox::new(&entry, &p.pose(), params.margin_m);
        let Some(o) = (0..outcomes.len()).find(|&o| {
            !outcome_used[o] && own.contains(Pose(outcomes[o].box_world_from_model).translation())
        }) else {
            continue;
        };
        outcome_used[o] = true;
        still_lost.retain(|&j| j != k);
        if let Some(mut np) = placement_of(&outcomes[o], bank) {
            np.facility = p.facility.clone();
            placements.push(np);
        }
        facilities[k].resolution = Resolution::Found {
            region: outcomes[o].region.clone(),
        };
    }

    // Step 2b: a lost facility whose model the registration did not rank (a
    // look-alike won, or nothing fitted well enough) is tried on the clusters left,
    // from each cluster's box in four quarter turns.
    let found = search_by_hypotheses(
        cloud,
        &index,
        previous,
        &still_lost,
        &outcomes,
        &outcome_used,
        bank,
        params,
    );
    for (k, o, r) in found {
        let p = &previous.placements[k];
        outcome_used[o] = true;
        still_lost.retain(|&j| j != k);
        let status = if r.fit.coverage >= params.register.score.min_coverage {
            Status::Placed
        } else {
            Status::Uncertain
        };
        let mut np = Placement::new(
            p.facility.clone(),
            p.model.clone(),
            status,
            &Pose(r.world_from_model),
            p.extent_m,
        );
        np.region = outcomes[o].region.clone();
        np.rmse_m = r.fit.rmse_m;
        np.fitness = r.fit.fitness;
        np.coverage = r.fit.coverage;
        placements.push(np);
        facilities[k].resolution = Resolution::Found {
            region: outcomes[o].region.clone(),
        };
    }

    // Step 2c: turned in place. Quarter-turn guesses from a cluster's box miss a
    // machine whose cluster was not registered (too odd a shape to preselect);
    // its old place is tried in turns of `turn_step_deg` about its own centre.
    let turned = search_turned(cloud, &index, previous, &still_lost, bank, params);
    for (k, r) in turned {
        let p = &previous.placements[k];
        still_lost.retain(|&j| j != k);
        let pose = Pose(r.world_from_model);
        let entry = &bank.entries()[r.model_index];
        let now = PlacedBox::new(entry, &pose, params.explain_grow_m);
        let region = (0..outcomes.len())
            .find(|&o| {
                !outcome_used[o]
                    && now.contains(Pose(outcomes[o].box_world_from_model).translation())
            })
            .map(|o| {
                outcome_used[o] = true;
                outcomes[o].region.clone()
            })
            .unwrap_or_else(|| p.region.clone());
        let mut np = Placement::new(
            p.facility.clone(),
            p.model.clone(),
            Status::Placed,
            &pose,
            p.extent_m,
        );
        np.region = region.clone();
        np.rmse_m = r.fit.rmse_m;
        np.fitness = r.fit.fitness;
        np.coverage = r.fit.coverage;
        placements.push(np);
        facilities[k].resolution = Resolution::Found { region };
    }

    // Step 3: removed only when the former place was seen empty.
    let t = Instant::now();
    let images = if still_lost.is_empty() {
        None
    } else {
        RangeImages::build(cloud, &params.visibility)
    };
    let mut kept_boxes: Vec<PlacedBox> = Vec::new();
    for &k in &still_lost {
        let p = &previous.placements[k];
        let old = p.pose();
        let shape = shape_of(p, bank);
        let evidence = shape.as_ref().map(|(entry, samples)| match &images {
            Some(images) => judge_by_rays(
                images,
                samples,
                entry,
                &old,
                cloud.origin,
                &params.visibility,
            ),
            None => judge_by_floor(cloud, &index, entry, &old, &params.visibility),
        });
        match evidence {
            Some(e) if e.empty => {
                facilities[k].resolution = Resolution::Removed { evidence: e };
            }
            _ => {
                let mut np = p.clone();
                np.status = Status::NotObserved;
                if let Some((entry, _)) = &shape {
                    kept_boxes.push(PlacedBox::new(entry, &old, params.explain_grow_m));
                }
                placements.push(np);
                facilities[k].resolution = Resolution::NotObserved { evidence };
            }
        }
    }
    timings.visibility_secs = t.elapsed().as_secs_f64();

    // Step 4: clusters nobody explains are new facilities. One whose placement
    // stands inside a facility kept at its last pose is that facility, seen too
    // poorly to be sure, not an arrival.
    let mut next = FacilityId::next_after(previous.placements.iter().map(|p| p.facility.as_str()));
    for (o, out) in outcomes.iter().enumerate() {
        if outcome_used[o] || out.points < params.min_new_points {
            continue;
        }
        let Some(mut np) = placement_of(out, bank) else {
            continue;
        };
        let centre = np.pose().translation();
        if kept_boxes.iter().any(|b| b.contains(centre)) {
            continue;
        }
        np.facility = next.to_string();
        next.0 += 1;
        facilities.push(FacilityTrack {
            facility: np.facility.clone(),
            model: np.model.clone(),
            resolution: Resolution::Added {
                region: out.region.clone(),
            },
            step1_fitness: 0.0,
            step1_coverage: 0.0,
            step1_translation_m: None,
            step1_rotation_deg: None,
            step1_moved_surface_m: None,
            step1_secs: 0.0,
        });
        placements.push(np);
    }

    let searched = outcomes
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
            facility: facilities
                .iter()
                .find(|f| match &f.resolution {
                    Resolution::Found { region } | Resolution::Added { region } => {
                        *region == o.region
                    }
                    _ => false,
                })
                .map(|f| f.facility.clone()),
        })
        .collect();
    keep_unmoved_poses(&mut placements, previous, bank, params);
    placements.sort_by(|a, b| a.facility.cmp(&b.facility));
    timings.total_secs = started.elapsed().as_secs_f64();
    tracing::info!(?timings, "tracking done");
    TrackOutcome {
        layout: Layout {
            units: previous.units.clone(),
            scan: ScanRef::default(),
            placements,
        },
        searched,
        facilities,
        timings,
    }
}

/// A registration outcome as a placement (its facility id still to be set).
fn placement_of(
    out: &crate::register::pipeline::RegionOutcome,
    bank: &ModelBank,
) -> Option<Placement> {
    let mut one = to_layout(
        std::slice::from_ref(out),
        |i| {
            let e = &bank.entries()[i];
            [e.length_m, e.width_m, e.height_m]
        },
        ScanRef::default(),
    );
    one.placements.pop()
}

/// The box and surface samples (model frame) of a placement's model: the bank's
/// middle level, or for a dummy its box of `extent_m` (footprint centre on the floor).
/// A facility found again with the same model whose surface did not move (a
/// symmetric bin found turned by 180° in the search, say) keeps its last pose, as
/// step 1 does: a change the surface does not show is no change.
fn keep_unmoved_poses(
    placements: &mut [Placement],
    previous: &Layout,
    bank: &ModelBank,
    params: &TrackParams,
) {
    for p in placements.iter_mut() {
        if p.status == Status::NotObserved {
            continue;
        }
        let Some(before) = previous.facility(&p.facility) else {
            continue;
        };
        if before.model != p.model || before.status == Status::NotObserved {
            continue;
        }
        let Some(i) = bank.entries().iter().position(|e| e.name == p.model) else {
            continue;
        };
        let Some(model) = bank.prepared(i, Levels::for_size(bank.entries()[i].diagonal_m())) else {
            continue;
        };
        let delta = before.pose().0.inverse() * p.pose().0;
        let moved =
            refine::surface_motion_m(&model.pyramid.levels[1], &model.pyramid.levels[2], &delta);
        if moved < params.same_surface_m {
            // The previous pose exactly as it was written, not re-derived.
            p.world_from_model = before.world_from_model;
            p.position_mm = before.position_mm;
            p.yaw_deg = before.yaw_deg;
        }
    }
}

fn shape_of(p: &Placement, bank: &ModelBank) -> Option<(ModelEntry, Vec<[f32; 3]>)> {
    if let Some(i) = bank.entries().iter().position(|e| e.name == p.model) {
        let entry = bank.entries()[i].as_ref().clone();
        let model = bank.prepared(i, Levels::for_size(entry.diagonal_m()))?;
        return Some((entry, model.pyramid.levels[1].points.clone()));
    }
    if p.status != Status::Dummy {
        return None;
    }
    let [l, w, h] = p.extent_m;
    if !(l > 0.0 && w > 0.0 && h > 0.0) {
        return None;
    }
    let entry = ModelEntry {
        name: p.model.clone(),
        length_m: l,
        width_m: w,
        height_m: h,
        footprint_yaw_deg: 0.0,
        min: [-0.5 * l, -0.5 * w, 0.0],
        max: [0.5 * l, 0.5 * w, h],
    };
    // The box's four sides and top on a 10 cm grid.
    let step = 0.1;
    let grid = |a: f64, b: f64| -> Vec<(f64, f64)> {
        let (na, nb) = ((a / step).ceil() as usize, (b / step).ceil() as usize);
        (0..=na)
            .flat_map(|i| {
                (0..=nb).map(move |j| {
                    (
                        a * i as f64 / na.max(1) as f64,
                        b * j as f64 / nb.max(1) as f64,
                    )
                })
            })
            .collect()
    };
    let mut s = Vec::new();
    for (u, z) in grid(l, h) {
        s.push([(u - 0.5 * l) as f32, (-0.5 * w) as f32, z as f32]);
        s.push([(u - 0.5 * l) as f32, (0.5 * w) as f32, z as f32]);
    }
    for (v, z) in grid(w, h) {
        s.push([(-0.5 * l) as f32, (v - 0.5 * w) as f32, z as f32]);
        s.push([(0.5 * l) as f32, (v - 0.5 * w) as f32, z as f32]);
    }
    for (u, v) in grid(l, w) {
        s.push([(u - 0.5 * l) as f32, (v - 0.5 * w) as f32, h as f32]);
    }
    Some((entry, s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::register::bank::{MemorySamples, ModelSamples};

    fn cube_bank() -> ModelBank {
        let entry = ModelEntry {
            name: "cube".into(),
            length_m: 1.0,
            width_m: 1.0,
            height_m: 1.0,
            footprint_yaw_deg: 0.0,
            min: [-0.5, -0.5, 0.0],
            max: [0.5, 0.5, 1.0],
        };
        let mut points = Vec::new();
        for i in 0..=20 {
            for j in 0..=20 {
                let (u, v) = (-0.5 + i as f32 * 0.05, j as f32 * 0.05);
                points.extend([[u, -0.5, v], [u, 0.5, v], [-0.5, u, v], [0.5, u, v]]);
            }
        }
        let samples = MemorySamples(
            [(
                "cube".to_string(),
                ModelSamples {
                    points,
                    normals: None,
                },
            )]
            .into_iter()
            .collect(),
        );
        ModelBank::new(vec![entry], Box::new(samples))
    }

    fn layout() -> Layout {
        let mut dummy = Placement::new(
            "F-0002".into(),
            "dummy".into(),
            Status::Dummy,
            &Pose::from_xyz_yaw([5.0, 5.0, 0.0], 0.0),
            [1.0, 1.0, 1.0],
        );
        dummy.region = "R2".into();
        Layout {
            placements: vec![
                Placement::new(
                    "F-0001".into(),
                    "cube".into(),
                    Status::Placed,
                    &Pose::from_xyz_yaw([1.0, 2.0, 0.0], 30.0),
                    [1.0, 1.0, 1.0],
                ),
                dummy,
            ],
            ..Default::default()
        }
    }

    #[test]
    fn an_empty_scan_observes_nothing_and_removes_nothing() {
        let previous = layout();
        let out = track(
            &PointCloud::default(),
            &previous,
            &cube_bank(),
            &TrackParams::default(),
        );
        assert_eq!(out.layout.placements.len(), 2);
        assert!(out
            .layout
            .placements
            .iter()
            .all(|p| p.status == Status::NotObserved));
        for (a, b) in previous.placements.iter().zip(&out.layout.placements) {
            assert_eq!(a.facility, b.facility);
            assert_eq!(a.world_from_model, b.world_from_model);
        }
        let d = crate::layout::diff(&previous, &out.layout, &Default::default());
        assert!(d.changes.is_empty(), "{:?}", d.changes);
    }

    #[test]
    fn an_empty_layout_tracks_nothing() {
        let out = track(
            &PointCloud::default(),
            &Layout::default(),
            &cube_bank(),
            &TrackParams::default(),
        );
        assert!(out.layout.placements.is_empty() && out.facilities.is_empty());
    }
}
