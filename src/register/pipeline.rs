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

use std::sync::Arc;
use std::time::Instant;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;

use super::bank::{fpfh_params, Levels, ModelBank, PreparedModel};
use super::candidates::{preselect, set_aside, CandidateParams};
use super::coarse::{ransac, CoarseParams};
use super::features::{correspondences, fpfh, Fpfh, MatchParams};
use super::icp::{align, evaluate, Dof, IcpParams, Stage};
use super::prepared::{PrepareParams, Pyramid};
use super::region::{prepare_region, Descriptor, RegionCloud, RegionParams};
use super::score::{decide, fit, Fit, ScoreParams, Verdict};
use crate::cloud::{Aabb, PointCloud};

/// Everything a registration run can be told.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegisterParams {
    /// Four (upright machines, default) or six degrees of freedom.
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
    pub forced_model: Option<usize>,
    /// Models set aside by size listed per region, at most. Default 5.
    pub max_set_aside: usize,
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
    /// The closest models the size filter set aside, with why.
    pub set_aside: Vec<(String, String)>,
    /// Models tried only because the caller asked (`also`), not preselected.
    pub asked: Vec<String>,
    /// For dummies: the observed box's pose (footprint centre on the floor, yaw) and size.
    pub box_world_from_model: Isometry3<f64>,
    pub box_extent_m: [f64; 3],
    /// Points left in the region after floor and stray removal.
    pub points: usize,
    pub seconds: f64,
}

/// Registers every region against the bank's models.
pub fn register_regions(
    cloud: &PointCloud,
    regions: &[RegionInput],
    bank: &ModelBank,
    params: &RegisterParams,
) -> Vec<RegionOutcome> {
    register_regions_with(cloud, regions, bank, params, &[])
}

/// [`register_regions`], with the models `also` (bank indices) tried on every
/// region whatever the size preselection says: tracking passes the models of
/// the facilities it lost, so a machine seen partly, or beside clutter that
/// grew its cluster, is still tried with its own model.
pub fn register_regions_with(
    cloud: &PointCloud,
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
                    let at = RegionAt {
                        bounds: &r.bounds,
                        cloud_origin: cloud.origin,
                        index: index as u64,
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

/// Where a region lies: its box, the cloud's origin, its index (for seeds).
struct RegionAt<'a> {
    bounds: &'a Aabb,
    cloud_origin: [f64; 3],
    index: u64,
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
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); regions.len()];
    for (i, &l) in seg.labels.iter().enumerate() {
        if l != crate::segment::LABEL_STRUCTURE && l != crate::segment::LABEL_CLUTTER {
            if let Some(m) = members.get_mut(l as usize - 1) {
                m.push(i);
            }
        }
    }
    let region_params = RegionParams {
        remove_floor: params.region.remove_floor && params.dof == Dof::Four,
        ..params.region
    };
    regions
        .par_iter()
        .zip(members.par_iter())
        .enumerate()
        .map(|(index, (r, own))| {
            let started = Instant::now();
            let local = Aabb {
                min: sub(r.bounds.min, cloud.origin),
                max: sub(r.bounds.max, cloud.origin),
            };
            let mut idx: Vec<usize> = seg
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
            let mut out = match prepare_region(&sub_cloud, &r.bounds, &region_params) {
                Some(rc) => {
                    let at = RegionAt {
                        bounds: &r.bounds,
                        cloud_origin: cloud.origin,
                        index: index as u64,
                    };
                    register_one(&rc, &at, bank, params, &[])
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

fn empty_outcome(bounds: &Aabb) -> RegionOutcome {
    let c = bounds.center();
    let e = bounds.extent();
    RegionOutcome {
        region: String::new(),
        verdict: Verdict::Dummy,
        candidates: Vec::new(),
        considered: Vec::new(),
        set_aside: Vec::new(),
        asked: Vec::new(),
        box_world_from_model: Isometry3::translation(c[0], c[1], bounds.min[2]),
        box_extent_m: e,
        points: 0,
        seconds: 0.0,
    }
}

/// The region prepared at one set of levels: pyramid and features.
struct RegionLevels {
    pyramid: Pyramid,
    features: Vec<Fpfh>,
    /// Typical distance between neighbouring points of the finest level (m).
    spacing_m: f64,
}

/// Median nearest-neighbour distance over (at most 2 000 of) the points.
fn typical_spacing_m(level: &super::prepared::PreparedCloud) -> f64 {
    let stride = (level.len() / 2000).max(1);
    let mut d: Vec<f32> = level
        .points
        .iter()
        .step_by(stride)
        .filter_map(|p| {
            level
                .tree
                .k_nearest(p, 2)
                .get(1)
                .map(|n| n.distance_sq_m2.sqrt())
        })
        .collect();
    if d.is_empty() {
        return 0.0;
    }
    let mid = d.len() / 2;
    d.select_nth_unstable_by(mid, f32::total_cmp);
    d[mid] as f64
}

fn register_one(
    rc: &RegionCloud,
    at: &RegionAt,
    bank: &ModelBank,
    params: &RegisterParams,
    also: &[usize],
) -> RegionOutcome {
    let (bounds, cloud_origin, region_index) = (at.bounds, at.cloud_origin, at.index);
    let desc = rc.descriptor;
    let world_from_region = Isometry3::translation(
        cloud_origin[0] + rc.frame_origin[0],
        cloud_origin[1] + rc.frame_origin[1],
        cloud_origin[2] + rc.frame_origin[2],
    );
    let box_pose = world_from_region
        * Isometry3::from_parts(
            Translation3::new(desc.center_xy[0], desc.center_xy[1], rc.floor_z),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), desc.yaw_deg.to_radians()),
        );
    let box_extent_m = [desc.length_m, desc.width_m, desc.height_m.max(0.0)];
    let mut chosen = match params.forced_model {
        Some(i) => vec![i],
        None => preselect(&desc, bounds.extent(), bank.entries(), &params.candidates)
            .into_iter()
            .filter(|&i| bank.in_service(i))
            .collect(),
    };
    let mut asked = Vec::new();
    for &i in also {
        if i < bank.entries().len() && !chosen.contains(&i) {
            chosen.push(i);
            asked.push(bank.entries()[i].name.clone());
        }
    }
    let set_aside: Vec<(String, String)> = if params.forced_model.is_some() {
        Vec::new()
    } else {
        set_aside(
            &desc,
            bounds.extent(),
            bank.entries(),
            &params.candidates,
            &chosen,
            params.max_set_aside,
        )
        .into_iter()
        .filter(|(i, _)| bank.in_service(*i))
        .map(|(i, why)| (bank.entries()[i].name.clone(), why))
        .collect()
    };

    // One set of voxel levels per region, from the size of what it holds: a small
    // candidate in a big region is compared at the region's scale (preparing a
    // 4 m region at a small model's 2 mm voxels would cost millions of points).
    let observed_diag_m =
        (desc.length_m.powi(2) + desc.width_m.powi(2) + desc.height_m.max(0.0).powi(2)).sqrt();
    let levels = Levels::for_size(observed_diag_m);
    let viewpoint = rc.stations.first().copied();
    let prep = PrepareParams {
        normals: crate::cloud::normals::NormalParams {
            viewpoint,
            ..Default::default()
        },
        ..Default::default()
    };
    let pyramid = Pyramid::build(&rc.points, None, &levels.voxels_m, &prep);
    let features = fpfh(&pyramid.levels[0], &fpfh_params(levels));
    let spacing_m = typical_spacing_m(&pyramid.levels[2]);
    let region = RegionLevels {
        pyramid,
        features,
        spacing_m,
    };

    // Phase 1: coarse poses of every candidate. Phase 2: only candidates whose
    // coarse fitness comes near the best one's get the fine stages and a score;
    // the others cannot win and are not worth the fine ICP.
    let coarse: Vec<(usize, Arc<PreparedModel>, Coarse)> = chosen
        .par_iter()
        .filter_map(|&i| {
            let model = bank.prepared(i, levels)?;
            let seed = params.seed ^ (region_index << 32) ^ i as u64;
            let c = coarse_pose(rc, &desc, &region, &model, params, seed)?;
            Some((i, model, c))
        })
        .collect();
    let best_coarse = coarse
        .iter()
        .map(|(_, _, c)| c.best_fitness)
        .fold(0.0, f64::max);
    let mut fits: Vec<CandidateFit> = coarse
        .par_iter()
        .filter(|(_, _, c)| c.best_fitness >= params.refine_share * best_coarse)
        .filter_map(|(i, model, c)| {
            let entry = &bank.entries()[*i];
            let (model_from_region, fit) = fine_pose(rc, &region, model, c, params)?;
            let i = *i;
            Some(CandidateFit {
                model: entry.name.clone(),
                model_index: i,
                world_from_model: world_from_region * model_from_region.inverse(),
                fit,
            })
        })
        .collect();
    fits.sort_by(|a, b| {
        b.fit
            .score()
            .total_cmp(&a.fit.score())
            .then(a.fit.rmse_m.total_cmp(&b.fit.rmse_m))
            .then(a.model.cmp(&b.model))
    });
    let sorted: Vec<Fit> = fits.iter().map(|f| f.fit).collect();
    RegionOutcome {
        region: String::new(),
        verdict: decide(&sorted, &params.score),
        candidates: fits,
        considered: chosen
            .iter()
            .map(|&i| bank.entries()[i].name.clone())
            .collect(),
        set_aside,
        asked,
        box_world_from_model: box_pose,
        box_extent_m,
        points: rc.points.len(),
        seconds: 0.0,
    }
}

/// Upright initial guesses `model_from_region` from the footprint rectangles.
fn footprint_hypotheses(
    desc: &Descriptor,
    floor_z: f64,
    model: &PreparedModel,
) -> Vec<Isometry3<f64>> {
    let m = &model.entry;
    // The model's own footprint rectangle centre, from its samples.
    let model_pts: Vec<[f32; 3]> = model.pyramid.levels[0].points.clone();
    let model_desc = super::region::describe(&model_pts, m.min[2]);
    let (mc, my) = (model_desc.center_xy, model_desc.yaw_deg.to_radians());
    let (rcx, ry) = (desc.center_xy, desc.yaw_deg.to_radians());
    let half_model = [0.5 * model_desc.length_m, 0.5 * model_desc.width_m];
    let half_obs = [0.5 * desc.length_m, 0.5 * desc.width_m];
    let mut out = Vec::new();
    for k in 0..4 {
        let yaw = ry - my + k as f64 * std::f64::consts::FRAC_PI_2;
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
        let rotate = |v: [f64; 2]| {
            let r = rot * Vector3::new(v[0], v[1], 0.0);
            [r.x, r.y]
        };
        let mut anchors: Vec<([f64; 2], [f64; 2])> = vec![(rcx, mc)];
        // Corner anchors: an observed corner on the model corner pointing the same way.
        let (ou, ov) = ([ry.cos(), ry.sin()], [-ry.sin(), ry.cos()]);
        let (mu, mv) = ([my.cos(), my.sin()], [-my.sin(), my.cos()]);
        for (su, sv) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            let q = [
                rcx[0] + su * half_obs[0] * ou[0] + sv * half_obs[1] * ov[0],
                rcx[1] + su * half_obs[0] * ou[1] + sv * half_obs[1] * ov[1],
            ];
            let dir = [q[0] - rcx[0], q[1] - rcx[1]];
            let mut best = (f64::NEG_INFINITY, mc);
            for (tu, tv) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                let corner = [
                    mc[0] + tu * half_model[0] * mu[0] + tv * half_model[1] * mv[0],
                    mc[1] + tu * half_model[0] * mu[1] + tv * half_model[1] * mv[1],
                ];
                let r = rotate([corner[0] - mc[0], corner[1] - mc[1]]);
                let score = r[0] * dir[0] + r[1] * dir[1];
                if score > best.0 {
                    best = (score, corner);
                }
            }
            anchors.push((q, best.1));
        }
        for (region_xy, model_xy) in anchors {
            let r = rotate(model_xy);
            let t = Vector3::new(region_xy[0] - r[0], region_xy[1] - r[1], floor_z - m.min[2]);
            let region_from_model = Isometry3::from_parts(Translation3::from(t), rot);
            out.push(region_from_model.inverse());
        }
    }
    out
}

/// A candidate's best coarse poses (`model_from_region`), best first.
struct Coarse {
    starts: Vec<Isometry3<f64>>,
    best_fitness: f64,
}

/// Hypotheses → coarse ICP for one candidate.
fn coarse_pose(
    rc: &RegionCloud,
    desc: &Descriptor,
    region: &RegionLevels,
    model: &PreparedModel,
    params: &RegisterParams,
    seed: u64,
) -> Option<Coarse> {
    let [coarse_r, mid_r, fine_r] = [
        &region.pyramid.levels[0],
        &region.pyramid.levels[1],
        &region.pyramid.levels[2],
    ];
    let [coarse_m, mid_m] = [&model.pyramid.levels[0], &model.pyramid.levels[1]];
    if coarse_r.is_empty() || coarse_m.is_empty() {
        return None;
    }
    let v = model.levels.voxels_m;
    let started = Instant::now();
    let icp = IcpParams {
        dof: params.dof,
        ..Default::default()
    };
    let mut hypotheses = if params.dof == Dof::Four {
        footprint_hypotheses(desc, rc.floor_z, model)
    } else {
        Vec::new()
    };
    // Matching in 33-D is the costly part of RANSAC; a few hundred region
    // features (strided) propose as many good hypotheses as all of them.
    let stride = region.features.len().div_ceil(params.max_features).max(1);
    let few: Vec<Fpfh> = region.features.iter().step_by(stride).copied().collect();
    let corrs: Vec<(usize, usize)> =
        correspondences(&few, &model.features, &MatchParams::default())
            .into_iter()
            .map(|(i, j)| (i * stride, j))
            .collect();
    let coarse = CoarseParams {
        dof: params.dof,
        inlier_distance_m: 2.0 * v[0] as f64,
        seed,
        iterations: if params.dof == Dof::Four { 300 } else { 0 },
        verify_hypotheses: 16,
        verify_points: 1000,
        ..Default::default()
    };
    if let Some(r) = ransac(coarse_r, coarse_m, &corrs, &coarse) {
        hypotheses.push(r.target_from_source);
    }
    let ransac_secs = started.elapsed().as_secs_f64();
    // ICP sources are strided: a few thousand points fix a pose as well as all of them.
    let (coarse_s, mid_s) = (coarse_r.strided_source(1000), mid_r.strided_source(2000));
    // Every hypothesis is scored as it stands; the best few get coarse ICP, and
    // the best of those (by fitness at the middle level) the finer levels.
    let coarse_d = 3.0 * v[0] as f64;
    let mut scored: Vec<(f64, usize)> = hypotheses
        .par_iter()
        .enumerate()
        .map(|(k, h)| (evaluate(&coarse_s.points, coarse_m, h, coarse_d).0, k))
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    scored.truncate(params.coarse_hypotheses.max(1));
    let coarse_icp = IcpParams {
        max_distance_m: coarse_d,
        max_iterations: 10,
        ..icp
    };
    let mut tried: Vec<(f64, f64, usize, Isometry3<f64>)> = scored
        .par_iter()
        .map(|&(_, k)| {
            let r = align(&coarse_s, coarse_m, &hypotheses[k], &coarse_icp);
            let (fitness, rmse) = evaluate(
                &mid_s.points,
                mid_m,
                &r.target_from_source,
                1.5 * v[1] as f64,
            );
            (fitness, rmse, k, r.target_from_source)
        })
        .collect();
    tried.sort_by(|a, b| {
        b.0.total_cmp(&a.0)
            .then(a.1.total_cmp(&b.1))
            .then(a.2.cmp(&b.2))
    });
    tried.truncate(params.refine_hypotheses.max(1));
    tracing::debug!(
        model = %model.entry.name,
        region_points = ?[coarse_r.len(), mid_r.len(), fine_r.len()],
        correspondences = corrs.len(),
        ransac_secs,
        coarse_secs = started.elapsed().as_secs_f64() - ransac_secs,
        "candidate coarse"
    );
    let best_fitness = tried.first().map_or(0.0, |t| t.0);
    Some(Coarse {
        starts: tried.into_iter().map(|t| t.3).collect(),
        best_fitness,
    })
}

/// Fine stages from a candidate's coarse poses, and the score of the best.
fn fine_pose(
    rc: &RegionCloud,
    region: &RegionLevels,
    model: &PreparedModel,
    coarse: &Coarse,
    params: &RegisterParams,
) -> Option<(Isometry3<f64>, Fit)> {
    let [mid_r, fine_r] = [&region.pyramid.levels[1], &region.pyramid.levels[2]];
    let [mid_m, fine_m] = [&model.pyramid.levels[1], &model.pyramid.levels[2]];
    let v = model.levels.voxels_m;
    let started = Instant::now();
    let icp = IcpParams {
        dof: params.dof,
        ..Default::default()
    };
    let (mid_s, fine_s) = (mid_r.strided_source(2000), fine_r.strided_source(3000));
    let stages = [
        Stage {
            voxel_m: v[1],
            max_distance_m: 2.0 * v[1] as f64,
        },
        Stage {
            voxel_m: v[2],
            max_distance_m: 2.0 * v[2] as f64,
        },
    ];
    // Score distances are set for machines (2 cm fine voxels); smaller objects scale them down.
    let scale = (v[2] as f64 / 0.02).min(1.0);
    // A far-away object is sampled sparsely: a model sample counts as seen when a
    // scan point is within about one scan spacing of it.
    let score_params = ScoreParams {
        fit_distance_m: params.score.fit_distance_m * scale,
        cover_distance_m: (params.score.cover_distance_m * scale).max(1.5 * region.spacing_m),
        floor_clearance_m: params.score.floor_clearance_m * scale,
        ..params.score
    };
    let mut best: Option<(Isometry3<f64>, Fit)> = None;
    for start in &coarse.starts {
        let mid = align(
            &mid_s,
            mid_m,
            start,
            &IcpParams {
                max_distance_m: stages[0].max_distance_m,
                max_iterations: 10,
                ..icp
            },
        );
        let fine_icp = IcpParams {
            max_distance_m: stages[1].max_distance_m,
            max_iterations: 10,
            ..icp
        };
        let fine = align(&fine_s, fine_m, &mid.target_from_source, &fine_icp);
        let pose = fine.target_from_source;
        let f = fit(
            fine_r,
            fine_m,
            mid_m,
            &pose,
            &rc.stations,
            rc.floor_z,
            &score_params,
        );
        if best
            .as_ref()
            .is_none_or(|(_, b)| f.score() > b.score() + 1e-12)
        {
            best = Some((pose, f));
        }
    }
    tracing::debug!(model = %model.entry.name, fine_secs = started.elapsed().as_secs_f64(), "candidate refined");
    best
}
