//! The paper's registration, per region: candidates from the library → coarse
//! hypotheses → fine ICP → score → decision. Regions × candidates run in parallel
//! (rayon) and the result is deterministic for a given seed.
//!
//! Frames: ICP aligns the region's points (source) onto the model's samples
//! (target), so the model's KD-trees, built once in the [`ModelBank`], serve
//! every region; the result `model_from_region` is inverted into `world_from_model`.
//!
//! Upright mode (4-DOF, default): yaw hypotheses come from the footprint
//! rectangles (region vs model, four quarter turns, centre and corner anchors,
//! model base on the floor) and from FPFH correspondences under one-point
//! RANSAC; each is refined by 4-DOF GICP at the coarse level, the best two go
//! through the finer levels and are scored. 6-DOF mode uses three-point RANSAC
//! on FPFH correspondences and 6-DOF GICP, and keeps the floor.

use std::time::Instant;

use nalgebra::Isometry3;
use rayon::prelude::*;

use super::attempts::register_one;
use super::bank::ModelBank;
use super::candidates::CandidateParams;
use super::fragments::join_dummy_fragments;
use super::icp::Dof;
use super::per_region::RegionAt;
use super::refine::Schedule;
use super::region::{prepare_cluster, prepare_region, RegionParams};
use super::score::{decide, Fit, ScoreParams, Verdict};
use crate::cloud::range_images::{self, RangeImages};
use crate::cloud::{Aabb, PointCloud};

/// Everything a registration run can be told.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RegisterParams {
    /// Four (upright machines, default) or six degrees of freedom (`dof = 4|6`).
    pub dof: Dof,
    pub seed: u64,
    pub region: RegionParams,
    pub candidates: CandidateParams,
    pub score: ScoreParams,
    /// How many of the initial hypotheses (scored as they stand) get coarse ICP. Default 6.
    pub coarse_hypotheses: usize,
    /// How many of the best coarse results get the fine stages. Default 2.
    pub refine_hypotheses: usize,
    /// Region features matched against each candidate's, at most. Default 300.
    pub max_features: usize,
    /// Candidates whose coarse fitness is below this share of the region's best
    /// coarse fitness are not refined. Default 0.8.
    pub refine_share: f64,
    /// Every region is registered with this model only (a bank index; the
    /// CLI's `--model NAME`, see [`crate::twin::Twin::force_model`]). Default none.
    #[serde(skip)]
    pub forced_model: Option<usize>,
    /// Models set aside by size listed per region, at most. Default 5.
    pub max_set_aside: usize,
    /// Two segmented regions that no model fits alone, at most this far apart
    /// on the plan, are registered once more as one (metres; 0 = never;
    /// [`super::fragments`]). Default 0.5.
    pub join_fragments_m: f64,
    /// The numbers of the coarse and fine phases.
    pub schedule: Schedule,
}

impl Default for RegisterParams {
    fn default() -> Self {
        RegisterParams {
            dof: Dof::Four,
            seed: 1,
            region: RegionParams::default(),
            candidates: CandidateParams::default(),
            score: ScoreParams::default(),
            coarse_hypotheses: 6,
            refine_hypotheses: 2,
            refine_share: 0.8,
            max_features: 300,
            forced_model: None,
            max_set_aside: 5,
            join_fragments_m: 0.5,
            schedule: Schedule::default(),
        }
    }
}

/// A region to register: an id and its box in world coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionInput {
    pub id: String,
    pub bounds: Aabb,
}

/// One candidate's best placement in a region.
#[derive(Debug, Clone, PartialEq)]
pub struct CandidateFit {
    pub model: String,
    /// Index into the bank's entries.
    pub model_index: usize,
    pub world_from_model: Isometry3<f64>,
    pub fit: Fit,
}

/// What registration concluded for one region.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionOutcome {
    pub region: String,
    pub verdict: Verdict,
    /// Candidates best first; the first is the placement unless the verdict is `Dummy`.
    /// Only candidates that reached the fine stage are scored and listed.
    pub candidates: Vec<CandidateFit>,
    /// Every model the size filter preselected for this region (best size match first).
    pub considered: Vec<String>,
    /// The closest models the size (and shape) ranking set aside, with why.
    pub set_aside: Vec<(String, String)>,
    /// How many more models in service were not tried than are listed in
    /// `set_aside` (a large library sets aside most of its models in every
    /// region); the layout says it with the last one listed.
    pub set_aside_more: usize,
    /// Models tried only because the caller asked (`also`), not preselected.
    pub asked: Vec<String>,
    /// For dummies: the observed box's pose (footprint centre on the floor, yaw) and size.
    pub box_world_from_model: Isometry3<f64>,
    pub box_extent_m: [f64; 3],
    /// Points left in the region after floor and stray removal.
    pub points: usize,
    pub seconds: f64,
    /// Where [`RegionOutcome::seconds`] went (the crop is the rest).
    pub stage_secs: StageSecs,
}

/// The stages of one region's registration, seconds each.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageSecs {
    /// Choosing the candidates from the library's descriptors.
    pub preselect: f64,
    /// The region's own pyramid at its levels.
    pub region: f64,
    /// Reading (or preparing) the candidates' prepared models.
    pub models: f64,
    /// Footprint and RANSAC guesses, coarse ICP.
    pub coarse: f64,
    /// Fine ICP and scores.
    pub fine: f64,
}

/// Registers every region against the bank's models.
pub fn register_regions(
    cloud: &PointCloud,
    regions: &[RegionInput],
    bank: &ModelBank,
    params: &RegisterParams,
) -> Vec<RegionOutcome> {
    let images = RangeImages::build(cloud, range_images::DEFAULT_BIN_DEG);
    register_regions_with(cloud, images.as_ref(), regions, bank, params, &[])
}

/// [`register_regions`], with the models `also` (bank indices) tried on every
/// region whatever the size preselection says: tracking passes the models of
/// the facilities it lost, so a machine seen partly, or beside clutter that
/// grew its cluster, is still tried with its own model. `images` are the
/// scan's range images ([`RangeImages::build`] of `cloud`), when it has stations.
pub fn register_regions_with(
    cloud: &PointCloud,
    images: Option<&RangeImages>,
    regions: &[RegionInput],
    bank: &ModelBank,
    params: &RegisterParams,
    also: &[usize],
) -> Vec<RegionOutcome> {
    let region_params = RegionParams {
        remove_floor: params.region.remove_floor && params.dof == Dof::Four,
        ..params.region
    };
    regions
        .par_iter()
        .enumerate()
        .map(|(index, r)| {
            let started = Instant::now();
            let mut out = match prepare_region(cloud, &r.bounds, &region_params) {
                Some(rc) => {
                    tracing::debug!(region = %r.id, points = rc.points.len(), secs = started.elapsed().as_secs_f64(), "region cropped");
                    let at = RegionAt {
                        bounds: &r.bounds,
                        cloud_origin: cloud.origin,
                        index: index as u64,
                        images,
                        models: None,
                    };
                    register_one(&rc, &at, bank, params, also)
                }
                None => empty_outcome(&r.bounds),
            };
            out.region = r.id.clone();
            out.seconds = started.elapsed().as_secs_f64();
            out
        })
        .collect()
}

impl RegionOutcome {
    /// The outcome as the size preselection alone would have given it: the
    /// models tried only because they were asked for are dropped and the
    /// verdict decided again (a new facility is not given a lost one's model).
    pub fn preselected_only(&self, score: &ScoreParams) -> RegionOutcome {
        let mut out = self.clone();
        out.candidates.retain(|c| !self.asked.contains(&c.model));
        out.considered.retain(|m| !self.asked.contains(m));
        let sorted: Vec<Fit> = out.candidates.iter().map(|c| c.fit).collect();
        out.verdict = decide(&sorted, score);
        out.asked.clear();
        out
    }
}

/// Registers the regions of an automatic segmentation, each on its own points
/// (and the floor around it) only: a turned neighbour or a column whose points
/// fall inside a region's box cannot join the machine.
pub fn register_segmented(
    cloud: &PointCloud,
    seg: &crate::segment::Segmentation,
    bank: &ModelBank,
    params: &RegisterParams,
) -> Vec<RegionOutcome> {
    let regions: Vec<RegionInput> = seg
        .regions
        .iter()
        .map(|r| RegionInput {
            id: r.id.clone(),
            bounds: r.aabb(),
        })
        .collect();
    let members = cluster_members(seg);
    let images = RangeImages::build(cloud, range_images::DEFAULT_BIN_DEG);
    let clusters = Clusters {
        regions: &regions,
        members: &members,
        floor_points: &seg.floor_points,
    };
    let mut outcomes = register_clusters(cloud, images.as_ref(), &clusters, bank, params, &[]);
    join_dummy_fragments(
        cloud,
        images.as_ref(),
        &clusters,
        &mut outcomes,
        bank,
        params,
    );
    outcomes
}

/// Per segmented region (in order), the indices of its points.
pub fn cluster_members(seg: &crate::segment::Segmentation) -> Vec<Vec<usize>> {
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); seg.regions.len()];
    for (i, &l) in seg.labels.iter().enumerate() {
        if l != crate::segment::LABEL_STRUCTURE && l != crate::segment::LABEL_CLUTTER {
            if let Some(m) = members.get_mut(l as usize - 1) {
                m.push(i);
            }
        }
    }
    members
}

/// Clusters to register on their own points: per region, its box and the
/// indices of its points in the cloud, and the cloud's floor points (those
/// under each box join it, so the floor is found).
#[derive(Debug, Clone, Copy)]
pub struct Clusters<'a> {
    pub regions: &'a [RegionInput],
    pub members: &'a [Vec<usize>],
    pub floor_points: &'a [usize],
}

/// Registers each cluster on its own points and the floor under it, every
/// part of it kept ([`crate::register::region::prepare_cluster`]), with the
/// models `also` tried on every one (as [`register_regions_with`]).
pub fn register_clusters(
    cloud: &PointCloud,
    images: Option<&RangeImages>,
    clusters: &Clusters<'_>,
    bank: &ModelBank,
    params: &RegisterParams,
    also: &[usize],
) -> Vec<RegionOutcome> {
    let region_params = RegionParams {
        remove_floor: params.region.remove_floor && params.dof == Dof::Four,
        ..params.region
    };
    clusters
        .regions
        .par_iter()
        .zip(clusters.members.par_iter())
        .enumerate()
        .map(|(index, (r, own))| {
            let started = Instant::now();
            let local = Aabb {
                min: sub(r.bounds.min, cloud.origin),
                max: sub(r.bounds.max, cloud.origin),
            };
            let mut idx: Vec<usize> = clusters
                .floor_points
                .iter()
                .copied()
                .filter(|&i| local.contains(cloud.points[i].map(f64::from)))
                .collect();
            idx.extend_from_slice(own);
            let sub_cloud = PointCloud {
                origin: cloud.origin,
                points: idx.iter().map(|&i| cloud.points[i]).collect(),
                sensor_origins: cloud.sensor_origins.clone(),
                ..Default::default()
            };
            let floor_points = idx.len() - own.len();
            let mut out = match prepare_cluster(&sub_cloud, &r.bounds, &region_params, floor_points)
            {
                Some(rc) => {
                    let at = RegionAt {
                        bounds: &r.bounds,
                        cloud_origin: cloud.origin,
                        index: index as u64,
                        images,
                        models: None,
                    };
                    register_one(&rc, &at, bank, params, also)
                }
                None => empty_outcome(&r.bounds),
            };
            out.region = r.id.clone();
            out.seconds = started.elapsed().as_secs_f64();
            out
        })
        .collect()
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn empty_outcome(bounds: &Aabb) -> RegionOutcome {
    let c = bounds.center();
    let e = bounds.extent();
    RegionOutcome {
        region: String::new(),
        verdict: Verdict::Dummy,
        candidates: Vec::new(),
        considered: Vec::new(),
        set_aside: Vec::new(),
        set_aside_more: 0,
        asked: Vec::new(),
        box_world_from_model: Isometry3::translation(c[0], c[1], bounds.min[2]),
        box_extent_m: e,
        points: 0,
        seconds: 0.0,
        stage_secs: StageSecs::default(),
    }
}
