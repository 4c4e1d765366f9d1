//! Registration of one region: its candidates (size preselection, models
//! asked for, models set aside and why), its pyramid and features at the
//! levels of what it holds, every candidate's coarse poses
//! ([`super::hypotheses`]), the fine phase ([`super::refine`]) for those that
//! come near the best, and the decision ([`decide`]).

use std::sync::Arc;
use std::time::Instant;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;

use super::choice::{choose_candidates, Chosen};
use super::hypotheses::RegionLevels;
use super::hypotheses::{coarse_pose, footprint_guesses, Coarse, Guesses};
use super::outcome::{sort_fits, CandidateFit, RegionAt, RegionOutcome, StageSecs};
use super::params::RegisterParams;
use super::refine::{
    fine_steps, icp_method, refine_pose, scaled_score, typical_spacing_m, Schedule,
};
use super::region::RegionCloud;
use super::score::{decide, fit_seen, Fit, ScoredModel, Views};
use crate::fit::bank::{fpfh_params, Levels, ModelBank, PreparedModel};
use crate::fit::features::fpfh;
use crate::fit::icp::Method;
use crate::fit::prepared::{strided_level, PrepareParams, PreparedCloud, Pyramid};
use scan2twin_geom::cloud::range_images::RangeImages;

/// One registration of a region, and whether an early exit cut it short.
pub(super) fn register_once(
    rc: &RegionCloud,
    at: &RegionAt,
    bank: &ModelBank,
    params: &RegisterParams,
    also: &[usize],
) -> (RegionOutcome, bool) {
    let started = Instant::now();
    let mut chosen = choose_candidates(rc, at, bank, params, also);
    let levels = levels_of(rc);
    let preselect_secs = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let mut region = region_levels(rc, levels, &params.schedule);

    // Phase 1: coarse poses of every candidate. Phase 2: only candidates whose
    // coarse fitness comes near the best one's get the fine stages and a score;
    // the others cannot win and are not worth the fine ICP.
    // A model whose samples cannot be had is listed as set aside, with why.
    let region_secs = started.elapsed().as_secs_f64();
    let models = prepared_models(bank, &chosen.chosen, levels, &mut chosen.set_aside);
    let models_secs = started.elapsed().as_secs_f64() - region_secs;
    let (coarse, settled) =
        coarse_candidates(rc, &mut region, models, at.index, levels, params, also);
    let coarse_secs = started.elapsed().as_secs_f64() - region_secs - models_secs;
    let fits = fine_candidates(rc, at, &region, &coarse, bank, params, also);
    tracing::debug!(
        points = rc.points.len(),
        seen_m = ?[rc.descriptor.length_m, rc.descriptor.width_m, rc.descriptor.height_m],
        levels = ?[region.pyramid.levels[0].len(), region.pyramid.levels[1].len(), region.fine_whole.len()],
        region_secs,
        coarse_secs,
        fine_secs = started.elapsed().as_secs_f64() - region_secs - models_secs - coarse_secs,
        "region registered"
    );
    let stage_secs = StageSecs {
        preselect: preselect_secs,
        region: region_secs,
        models: models_secs,
        coarse: coarse_secs,
        fine: started.elapsed().as_secs_f64() - region_secs - models_secs - coarse_secs,
    };
    (
        outcome(rc, at, bank, chosen, fits, stage_secs, params),
        settled,
    )
}

/// The region frame's pose in the world: its origin, unturned.
fn world_from_region(rc: &RegionCloud, at: &RegionAt) -> Isometry3<f64> {
    let cloud_origin = at.cloud_origin;
    Isometry3::translation(
        cloud_origin[0] + rc.frame_origin[0],
        cloud_origin[1] + rc.frame_origin[1],
        cloud_origin[2] + rc.frame_origin[2],
    )
}

/// One set of voxel levels per region, from the size of what it holds: a small
/// candidate in a big region is compared at the region's scale (preparing a
/// 4 m region at a small model's 2 mm voxels would cost millions of points).
fn levels_of(rc: &RegionCloud) -> Levels {
    let desc = rc.descriptor;
    let observed_diag_m =
        (desc.length_m.powi(2) + desc.width_m.powi(2) + desc.height_m.max(0.0).powi(2)).sqrt();
    Levels::for_size(observed_diag_m)
}

/// The region's pyramid at `levels`: the coarse level whole (its features
/// need every normal); the middle and fine levels as ICP reads them, and the
/// whole fine level for scoring.
fn region_levels(rc: &RegionCloud, levels: Levels, sched: &Schedule) -> RegionLevels {
    let viewpoint = rc.stations.first().copied();
    let prep = PrepareParams {
        normals: scan2twin_geom::cloud::normals::NormalParams {
            viewpoint,
            ..Default::default()
        },
        ..Default::default()
    };
    let coarse = PreparedCloud::new(
        &rc.points,
        None,
        &PrepareParams {
            voxel_m: levels.voxels_m[0],
            ..prep
        },
    );
    let (mid, _) = strided_level(
        &rc.points,
        levels.voxels_m[1],
        sched.source_points[1],
        &prep,
    );
    let (fine, fine_whole) = strided_level(
        &rc.points,
        levels.voxels_m[2],
        sched.source_points[2],
        &prep,
    );
    let spacing_m = typical_spacing_m(&fine_whole, sched.spacing_sample_points);
    let pyramid = Pyramid {
        levels: vec![coarse, mid, fine],
    };
    RegionLevels {
        coarse_source: pyramid.levels[0].strided_source(sched.source_points[0]),
        guess_points: pyramid.levels[0].strided_source(sched.guess_points).points,
        mid_source: pyramid.levels[1].strided_source(sched.source_points[1]),
        fine_whole,
        pyramid,
        features: Vec::new(),
        spacing_m,
        method: if sched.retry {
            icp_method(spacing_m, levels.voxels_m[0])
        } else {
            Method::Gicp
        },
    }
}

/// The candidates prepared at `levels`; one whose samples cannot be had is
/// added to `set_aside` with why.
fn prepared_models(
    bank: &ModelBank,
    chosen: &[usize],
    levels: Levels,
    set_aside: &mut Vec<(String, String)>,
) -> Vec<(usize, Arc<PreparedModel>)> {
    chosen
        .iter()
        .filter_map(|&i| match bank.prepared(i, levels) {
            Ok(model) => Some((i, model)),
            Err(why) => {
                set_aside.push((why.model, why.reason));
                None
            }
        })
        .collect()
}

/// Phase 1: every candidate's guesses (footprint, then RANSAC where needed)
/// and coarse pose, and whether one stood settled (an early exit).
fn coarse_candidates(
    rc: &RegionCloud,
    region: &mut RegionLevels,
    models: Vec<(usize, Arc<PreparedModel>)>,
    region_index: u64,
    levels: Levels,
    params: &RegisterParams,
    also: &[usize],
) -> (Vec<(usize, Arc<PreparedModel>, Coarse)>, bool) {
    let desc = rc.descriptor;
    let sched = &params.schedule;
    let mut guessed: Vec<(usize, Arc<PreparedModel>, Guesses)> = models
        .into_par_iter()
        .filter_map(|(i, model)| {
            let g = footprint_guesses(rc, &desc, region, &model, params)?;
            Some((i, model, g))
        })
        .collect();
    // Once a candidate's footprint guess stands settled, those standing far
    // below it get neither RANSAC nor ICP (a model asked for always does).
    let best_footprint = guessed
        .iter()
        .map(|(_, _, g)| g.best_fitness())
        .fold(0.0, f64::max);
    let mut settled = best_footprint >= sched.settled_fitness;
    if settled {
        guessed.retain(|(i, _, g)| {
            g.best_fitness() >= sched.as_stand_share * best_footprint || also.contains(i)
        });
    }
    // The region's features only when some candidate needs RANSAC's guesses.
    if guessed.iter().any(|(_, _, g)| g.needs_ransac(params)) {
        region.features = fpfh(&region.pyramid.levels[0], &fpfh_params(levels));
        let region = &*region;
        guessed
            .par_iter_mut()
            .filter(|(_, _, g)| g.needs_ransac(params))
            .for_each(|(i, model, g)| {
                let seed = params.seed ^ (region_index << 32) ^ *i as u64;
                g.add_ransac(region, model, params, seed);
            });
    }
    // Candidates whose best guess stands far below the best candidate's get
    // no ICP (a model asked for always does, as below).
    let best_guess = guessed
        .iter()
        .map(|(_, _, g)| g.best_fitness())
        .fold(0.0, f64::max);
    let region = &*region;
    let coarse: Vec<(usize, Arc<PreparedModel>, Coarse)> = guessed
        .into_par_iter()
        .filter(|(i, _, g)| {
            g.best_fitness() >= sched.as_stand_share * best_guess || also.contains(i)
        })
        .map(|(i, model, g)| {
            let c = coarse_pose(region, &model, &g, params);
            (i, model, c)
        })
        .collect();
    settled |= coarse.iter().any(|(_, _, c)| c.settled);
    (coarse, settled)
}

/// Phase 2: the fine stages and score of the candidates whose coarse fitness
/// comes near the best one's. A model asked for (a lost facility's own) is
/// always refined: a scanned model explains only the sides it was seen from,
/// so its coarse fitness says little against a complete look-alike's.
fn fine_candidates(
    rc: &RegionCloud,
    at: &RegionAt,
    region: &RegionLevels,
    coarse: &[(usize, Arc<PreparedModel>, Coarse)],
    bank: &ModelBank,
    params: &RegisterParams,
    also: &[usize],
) -> Vec<CandidateFit> {
    let best_coarse = coarse
        .iter()
        .map(|(_, _, c)| c.best_fitness)
        .fold(0.0, f64::max);
    let world_from_region = world_from_region(rc, at);
    coarse
        .par_iter()
        .filter(|(i, _, c)| c.best_fitness >= params.refine_share * best_coarse || also.contains(i))
        .filter_map(|(i, model, c)| {
            let entry = &bank.entries()[*i];
            let (model_from_region, fit) = fine_pose(rc, at.images, region, model, c, params)?;
            let i = *i;
            Some(CandidateFit {
                model: entry.name.clone(),
                model_index: i,
                world_from_model: world_from_region * model_from_region.inverse(),
                fit,
            })
        })
        .collect()
}

/// The region's outcome: its candidates best first and the verdict on them,
/// with the observed box for a dummy.
fn outcome(
    rc: &RegionCloud,
    at: &RegionAt,
    bank: &ModelBank,
    chosen: Chosen,
    mut fits: Vec<CandidateFit>,
    stage_secs: StageSecs,
    params: &RegisterParams,
) -> RegionOutcome {
    let desc = rc.descriptor;
    let box_pose = world_from_region(rc, at)
        * Isometry3::from_parts(
            Translation3::new(desc.center_xy[0], desc.center_xy[1], rc.floor_z),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), desc.yaw_deg.to_radians()),
        );
    let box_extent_m = [desc.length_m, desc.width_m, desc.height_m.max(0.0)];
    sort_fits(&mut fits);
    let sorted: Vec<Fit> = fits.iter().map(|f| f.fit).collect();
    RegionOutcome {
        region: String::new(),
        verdict: decide(&sorted, &params.score),
        candidates: fits,
        considered: chosen
            .chosen
            .iter()
            .map(|&i| bank.entries()[i].name.clone())
            .collect(),
        set_aside: chosen.set_aside,
        set_aside_more: chosen.set_aside_more,
        asked: chosen.asked,
        box_world_from_model: box_pose,
        box_extent_m,
        points: rc.points.len(),
        seconds: 0.0,
        stage_secs,
    }
}

/// Fine stages from a candidate's coarse poses, and the score of the best.
fn fine_pose(
    rc: &RegionCloud,
    images: Option<&RangeImages>,
    region: &RegionLevels,
    model: &PreparedModel,
    coarse: &Coarse,
    params: &RegisterParams,
) -> Option<(Isometry3<f64>, Fit)> {
    let fine_r = &region.fine_whole;
    let v = model.levels.voxels_m;
    let started = Instant::now();
    let steps = fine_steps(v, &params.schedule, region.method);
    let score_params = scaled_score(&params.score, v[2], region.spacing_m, &params.schedule);
    let views = Views {
        stations: &rc.stations,
        occlusion: images.map(|i| (i, rc.frame_origin)),
    };
    let mut best: Option<(Isometry3<f64>, Fit)> = None;
    for start in &coarse.starts {
        let pose = refine_pose(
            &region.pyramid,
            &model.pyramid,
            start,
            &steps,
            params.dof,
            &params.schedule,
        );
        let scored = ScoredModel::of(model);
        let f = fit_seen(fine_r, &scored, &pose, &views, rc.floor(), &score_params);
        if best
            .as_ref()
            .is_none_or(|(_, b)| f.pose_score() > b.pose_score() + 1e-12)
        {
            best = Some((pose, f));
        }
    }
    tracing::debug!(model = %model.entry.name, fine_secs = started.elapsed().as_secs_f64(), "candidate refined");
    best
}
