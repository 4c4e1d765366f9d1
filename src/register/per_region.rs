//! Registration of one region: its candidates (size preselection, models
//! asked for, models set aside and why), its pyramid and features at the
//! levels of what it holds, every candidate's coarse poses
//! ([`super::hypotheses`]), the fine phase ([`super::refine`]) for those that
//! come near the best, and the decision ([`decide`]).

use std::sync::Arc;
use std::time::Instant;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;

use super::bank::{fpfh_params, Levels, ModelBank, PreparedModel};
use super::candidates::{preselect, preselect_any_orientation, set_aside, Shapes};
use super::features::{fpfh, Fpfh};
use super::hypotheses::{coarse_pose, footprint_guesses, Coarse, Guesses};
use super::icp::{Dof, Method};
use super::pipeline::{CandidateFit, RegionOutcome, RegisterParams, StageSecs};
use super::prepared::{strided_level, PrepareParams, PreparedCloud, Pyramid};
use super::refine::{fine_steps, icp_method, refine_pose, scaled_score, typical_spacing_m};
use super::region::RegionCloud;
use super::score::{decide, fit_seen, Fit, ScoredModel, Views};
use crate::cloud::range_images::RangeImages;
use crate::cloud::Aabb;
use crate::library::descriptor::ShapeDescriptor;

/// Where a region lies: its box, the cloud's origin, its index (for seeds).
#[derive(Clone, Copy)]
pub(super) struct RegionAt<'a> {
    pub bounds: &'a Aabb,
    pub cloud_origin: [f64; 3],
    pub index: u64,
    /// The scan's range images, when its stations' points are known.
    pub images: Option<&'a RangeImages>,
    /// The models to try in place of the size preselection's (a second pass
    /// over the models ranked next); `None` preselects.
    pub models: Option<&'a [usize]>,
}

/// The region prepared at one set of levels: pyramid and features.
pub(super) struct RegionLevels {
    /// The coarse level whole; the middle and fine levels strided to the
    /// schedule's ICP source sizes ([`strided_level`]).
    pub pyramid: Pyramid,
    /// The whole fine level (points and KD-tree, no normals): what candidates are scored on.
    pub fine_whole: PreparedCloud,
    /// FPFH of the coarse level; empty until a candidate needs RANSAC.
    pub features: Vec<Fpfh>,
    /// Typical distance between neighbouring points of the finest level (m).
    pub spacing_m: f64,
    /// The coarse and middle levels strided to the schedule's ICP source
    /// sizes: what every candidate's guesses are scored and aligned with.
    pub coarse_source: PreparedCloud,
    pub mid_source: PreparedCloud,
    /// The coarse level strided to `schedule.guess_points`: what guesses are
    /// scored on as they stand.
    pub guess_points: Vec<[f32; 3]>,
    /// ICP's error on this view: point-to-plane in the re-run without early
    /// exits when the view is sparse ([`icp_method`]), else GICP.
    pub method: Method,
}

/// Candidates best first: score, then lower RMSE, then name.
pub(super) fn sort_fits(fits: &mut [CandidateFit]) {
    fits.sort_by(|a, b| {
        b.fit
            .score()
            .total_cmp(&a.fit.score())
            .then(a.fit.rmse_m.total_cmp(&b.fit.rmse_m))
            .then(a.model.cmp(&b.model))
    });
}

/// One registration of a region, and whether an early exit cut it short.
pub(super) fn register_once(
    rc: &RegionCloud,
    at: &RegionAt,
    bank: &ModelBank,
    params: &RegisterParams,
    also: &[usize],
) -> (RegionOutcome, bool) {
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
    let started = Instant::now();
    let (preselected, aside) = match (params.forced_model, at.models, params.dof) {
        (Some(i), _, _) => (vec![i], Vec::new()),
        (None, Some(models), _) => (models.to_vec(), Vec::new()),
        (None, None, Dof::Four) => {
            let view = ShapeDescriptor::of_points(&rc.points, rc.floor_z);
            let shapes = Some(Shapes {
                region: &view,
                models: bank.shapes(),
            });
            let chosen = preselect(
                &desc,
                bounds.extent(),
                bank.entries(),
                shapes,
                &params.candidates,
            );
            let (aside, _) = set_aside(
                &desc,
                bounds.extent(),
                bank.entries(),
                shapes,
                &params.candidates,
                &chosen,
                params.max_set_aside,
            );
            (chosen, aside)
        }
        (None, None, Dof::Six) => preselect_any_orientation(
            &desc,
            bounds.extent(),
            bank.entries(),
            &params.candidates,
            params.max_set_aside,
        ),
    };
    let mut chosen: Vec<usize> = preselected
        .into_iter()
        .filter(|&i| bank.in_service(i))
        .collect();
    let mut asked = Vec::new();
    for &i in also {
        if i < bank.entries().len() && !chosen.contains(&i) {
            chosen.push(i);
            asked.push(bank.entries()[i].name.clone());
        }
    }
    let mut set_aside: Vec<(String, String)> = aside
        .into_iter()
        .filter(|(i, _)| bank.in_service(*i) && !chosen.contains(i))
        .map(|(i, why)| (bank.entries()[i].name.clone(), why))
        .collect();
    // The models in service neither tried nor listed (retired ones are neither
    // candidates nor set aside): the placement says how many.
    let set_aside_more = match params.forced_model {
        Some(_) => 0,
        None => (0..bank.entries().len())
            .filter(|&i| bank.in_service(i) && !chosen.contains(&i))
            .count()
            .saturating_sub(set_aside.len()),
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
    let preselect_secs = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let sched = &params.schedule;
    // The coarse level whole (its features need every normal); the middle and
    // fine levels as ICP reads them, and the whole fine level for scoring.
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
    let mut region = RegionLevels {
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
    };

    // Phase 1: coarse poses of every candidate. Phase 2: only candidates whose
    // coarse fitness comes near the best one's get the fine stages and a score;
    // the others cannot win and are not worth the fine ICP.
    // A model whose samples cannot be had is listed as set aside, with why.
    let region_secs = started.elapsed().as_secs_f64();
    let models: Vec<(usize, Arc<PreparedModel>)> = chosen
        .iter()
        .filter_map(|&i| match bank.prepared(i, levels) {
            Ok(model) => Some((i, model)),
            Err(why) => {
                set_aside.push((why.model, why.reason));
                None
            }
        })
        .collect();
    let models_secs = started.elapsed().as_secs_f64() - region_secs;
    let mut guessed: Vec<(usize, Arc<PreparedModel>, Guesses)> = models
        .into_par_iter()
        .filter_map(|(i, model)| {
            let g = footprint_guesses(rc, &desc, &region, &model, params)?;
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
        let region = &region;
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
    let coarse: Vec<(usize, Arc<PreparedModel>, Coarse)> = guessed
        .into_par_iter()
        .filter(|(i, _, g)| {
            g.best_fitness() >= sched.as_stand_share * best_guess || also.contains(i)
        })
        .map(|(i, model, g)| {
            let c = coarse_pose(&region, &model, &g, params);
            (i, model, c)
        })
        .collect();
    settled |= coarse.iter().any(|(_, _, c)| c.settled);
    let coarse_secs = started.elapsed().as_secs_f64() - region_secs - models_secs;
    let best_coarse = coarse
        .iter()
        .map(|(_, _, c)| c.best_fitness)
        .fold(0.0, f64::max);
    // A model asked for (a lost facility's own) is always refined: a scanned
    // model explains only the sides it was seen from, so its coarse fitness
    // says little against a complete look-alike's.
    let mut fits: Vec<CandidateFit> = coarse
        .par_iter()
        .filter(|(i, _, c)| c.best_fitness >= params.refine_share * best_coarse || also.contains(i))
        .filter_map(|(i, model, c)| {
            let entry = &bank.entries()[*i];
            let (model_from_region, fit) = fine_pose(rc, at.images, &region, model, c, params)?;
            let i = *i;
            Some(CandidateFit {
                model: entry.name.clone(),
                model_index: i,
                world_from_model: world_from_region * model_from_region.inverse(),
                fit,
            })
        })
        .collect();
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
    sort_fits(&mut fits);
    let sorted: Vec<Fit> = fits.iter().map(|f| f.fit).collect();
    let outcome = RegionOutcome {
        region: String::new(),
        verdict: decide(&sorted, &params.score),
        candidates: fits,
        considered: chosen
            .iter()
            .map(|&i| bank.entries()[i].name.clone())
            .collect(),
        set_aside,
        set_aside_more,
        asked,
        box_world_from_model: box_pose,
        box_extent_m,
        points: rc.points.len(),
        seconds: 0.0,
        stage_secs,
    };
    (outcome, settled)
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
