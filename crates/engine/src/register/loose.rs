//! A loose region in 6 DOF: one drawn around far more than its object (a
//! whole cluttered tabletop, a person's rough box around a part on a rack),
//! searched when nothing fits the region as it stands.
//!
//! Prepared at the region's own scale, a 25 cm carton in a 2 m scene is a
//! dozen coarse points, and a few hundred region features strided from the
//! whole scene hold almost none of it: no candidate reaches a fit. So the
//! region is first searched at each candidate's own scale: every feature of
//! the model matched against all of the region's, three-point RANSAC with
//! the model as source (a hypothesis is verified by how much of the model it
//! lays on the scan, not by how much of the scene it explains), and the few
//! distinct places found are cropped, each with a margin, and registered as a
//! region drawn around the object ([`register_once`]). The best outcome
//! stands, for the loose region's id.

use std::sync::Arc;

use nalgebra::{Isometry3, Point3};

use super::coarse::{ransac, CoarseParams};
use super::outcome::{RegionAt, RegionOutcome};
use super::params::RegisterParams;
use super::per_region::register_once;
use super::region::{describe, RegionCloud};
use crate::fit::bank::{fpfh_params, Levels, ModelBank, PreparedModel};
use crate::fit::features::{correspondences_indexed, fpfh, FeatureIndex, Fpfh, MatchParams};
use crate::fit::icp::{evaluate, Dof};
use crate::fit::prepared::{PrepareParams, PreparedCloud};
use scan2twin_geom::cloud::Aabb;

/// The region's coarse level at one candidate's scale, with its features.
struct AtScale {
    key: u8,
    level: PreparedCloud,
    features: Vec<Fpfh>,
    index: FeatureIndex,
}

/// Registers `rc` through the places its candidates are found at, when the
/// region is loose in 6 DOF (module doc); `None` otherwise, or when no place
/// is found (the caller registers the region as it stands).
pub(super) fn register_loose(
    rc: &RegionCloud,
    at: &RegionAt,
    bank: &ModelBank,
    params: &RegisterParams,
    also: &[usize],
) -> Option<RegionOutcome> {
    if params.dof != Dof::Six {
        return None;
    }
    let candidates = candidates(rc, at, bank, params, also)?;
    let places = places_of_candidates(rc, at, bank, params, &candidates);
    let best = best_on_crops(rc, at, bank, params, also, &places);
    if let Some(out) = &best {
        tracing::info!(
            region_points = rc.points.len(),
            crop_points = out.points,
            places = places.len(),
            model = ?out.candidates.first().map(|c| c.model.as_str()),
            "a loose region: registered where its best candidate was found, on a crop around it"
        );
    }
    best
}

/// Where the candidates lie in the region, searched at each one's own scale:
/// (how well the model lies there, its bank index, `region_from_model`), best
/// first, at most [`super::params::LooseParams::max_places`].
fn places_of_candidates(
    rc: &RegionCloud,
    at: &RegionAt,
    bank: &ModelBank,
    params: &RegisterParams,
    candidates: &[usize],
) -> Vec<(f64, usize, Isometry3<f64>)> {
    let diag = |i: usize| diagonal_m(&bank.entries()[i].min, &bank.entries()[i].max);
    let prep = PrepareParams {
        normals: scan2twin_geom::cloud::normals::NormalParams {
            viewpoint: rc.stations.first().copied(),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut scales: Vec<AtScale> = Vec::new();
    let mut places: Vec<(f64, usize, Isometry3<f64>)> = Vec::new();
    for &i in candidates {
        let levels = Levels::for_size(diag(i));
        let model = match bank.prepared(i, levels) {
            Ok(model) => model,
            Err(why) => {
                tracing::info!(model = %why.model, reason = %why.reason, "a loose region: not searched for");
                continue;
            }
        };
        if !scales.iter().any(|s| s.key == levels.key) {
            let level = PreparedCloud::new(
                &rc.points,
                None,
                &PrepareParams {
                    voxel_m: levels.voxels_m[0],
                    ..prep
                },
            );
            let features = fpfh(&level, &fpfh_params(levels));
            let index = FeatureIndex::build(&features);
            scales.push(AtScale {
                key: levels.key,
                level,
                features,
                index,
            });
        }
        let Some(scale) = scales.iter().find(|s| s.key == levels.key) else {
            continue;
        };
        let seed = params.seed ^ (at.index << 32) ^ i as u64;
        for (fitness, region_from_model) in places_of(scale, &model, params, seed) {
            places.push((fitness, i, region_from_model));
        }
    }
    places.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    places.truncate(params.loose.max_places);
    tracing::debug!(
        places = ?places.iter().map(|p| (bank.entries()[p.1].name.as_str(), p.0)).collect::<Vec<_>>(),
        "a loose region searched at its candidates' scale"
    );
    places
}

/// Registers a crop around each place as a region drawn around the object;
/// the best outcome, `None` when no crop holds points.
fn best_on_crops(
    rc: &RegionCloud,
    at: &RegionAt,
    bank: &ModelBank,
    params: &RegisterParams,
    also: &[usize],
    places: &[(f64, usize, Isometry3<f64>)],
) -> Option<RegionOutcome> {
    let mut best: Option<RegionOutcome> = None;
    for (_, i, region_from_model) in places {
        let Some((sub, bounds)) = crop(
            rc,
            at,
            &bank.entries()[*i],
            region_from_model,
            params.loose.crop_margin_share,
        ) else {
            continue;
        };
        let sub_at = RegionAt {
            bounds: &bounds,
            cloud_origin: at.cloud_origin,
            index: at.index,
            images: at.images,
            models: None,
        };
        let (out, _) = register_once(&sub, &sub_at, bank, params, also);
        let score = |o: &RegionOutcome| o.candidates.first().map_or(0.0, |c| c.fit.score());
        if best.as_ref().is_none_or(|b| score(&out) > score(b)) {
            best = Some(out);
        }
    }
    best
}

/// The candidates searched for in a loose region: the forced model alone,
/// else every model in service small enough to make the region loose (its
/// size says nothing more: the view is the clutter's), at most
/// [`super::params::LooseParams::max_candidates`], largest first, and the models asked for. `None` when
/// the region is not loose for any (the caller registers it as it stands).
fn candidates(
    rc: &RegionCloud,
    at: &RegionAt,
    bank: &ModelBank,
    params: &RegisterParams,
    also: &[usize],
) -> Option<Vec<usize>> {
    let d = &rc.descriptor;
    let observed_m = (d.length_m.powi(2) + d.width_m.powi(2) + d.height_m.max(0.0).powi(2)).sqrt();
    let e = at.bounds.extent();
    let room_m = (e[0].powi(2) + e[1].powi(2) + e[2].powi(2)).sqrt();
    let diag = |i: usize| diagonal_m(&bank.entries()[i].min, &bank.entries()[i].max);
    let small = |i: usize| {
        diag(i) > 0.0 && diag(i) * params.loose.loose_ratio < observed_m && diag(i) <= room_m
    };
    let mut chosen: Vec<usize> = match params.forced_model {
        Some(i) => vec![i],
        None => {
            let mut all: Vec<usize> = (0..bank.entries().len())
                .filter(|&i| bank.in_service(i) && small(i))
                .collect();
            all.sort_by(|&a, &b| diag(b).total_cmp(&diag(a)).then(a.cmp(&b)));
            if all.len() > params.loose.max_candidates {
                tracing::info!(
                    searched = params.loose.max_candidates,
                    small_enough = all.len(),
                    "a loose region: only the largest models small enough are searched for"
                );
                all.truncate(params.loose.max_candidates);
            }
            all
        }
    };
    for &i in also {
        if i < bank.entries().len() && !chosen.contains(&i) {
            chosen.push(i);
        }
    }
    chosen.iter().any(|&i| small(i)).then_some(chosen)
}

/// The distinct places (`region_from_model`) RANSAC finds one model at, each
/// with the share of the model's coarse points it lays within the inlier
/// distance of the region's, best first.
fn places_of(
    scale: &AtScale,
    model: &Arc<PreparedModel>,
    params: &RegisterParams,
    seed: u64,
) -> Vec<(f64, Isometry3<f64>)> {
    let model_level = &model.pyramid.levels[0];
    let corrs = correspondences_indexed(
        &model.features,
        &model.feature_index,
        &scale.features,
        &scale.index,
        &MatchParams::default(),
    );
    let sched = &params.schedule;
    let inlier_m = sched.ransac_inlier_voxels * model.levels.voxels_m[0] as f64;
    let mut found: Vec<(f64, Isometry3<f64>)> = (0..sched.ransac_rounds_6dof.max(1))
        .filter_map(|round| {
            let coarse = CoarseParams {
                dof: Dof::Six,
                inlier_distance_m: inlier_m,
                seed: seed.wrapping_add(round as u64 * 0x9e37),
                iterations: sched.ransac_iterations_6dof,
                verify_hypotheses: sched.verify_hypotheses,
                verify_points: sched.verify_points,
                ..Default::default()
            };
            let r = ransac(model_level, &scale.level, &corrs, &coarse)?;
            let (fitness, _) = evaluate(
                &model_level.points,
                &scale.level,
                &r.target_from_source,
                inlier_m,
            );
            Some((fitness, r.target_from_source))
        })
        .collect();
    found.sort_by(|a, b| b.0.total_cmp(&a.0));
    let same_m = params.loose.same_place_share * diagonal_m(&model.entry.min, &model.entry.max);
    let [x, y, z] = model.entry.box_centre_m();
    let centre = Point3::new(x, y, z);
    let mut distinct: Vec<(f64, Isometry3<f64>)> = Vec::new();
    for (fitness, pose) in found {
        let at = pose * centre;
        if distinct
            .iter()
            .all(|(_, p)| (*p * centre - at).norm() > same_m)
        {
            distinct.push((fitness, pose));
        }
    }
    distinct.truncate(params.loose.places_per_candidate);
    distinct
}

/// The region's points inside the model's box at `region_from_model` (the
/// box as the model stands there, grown by the margin), as a region of its
/// own, with its world box. `None` when the crop holds too few points to
/// register.
fn crop(
    rc: &RegionCloud,
    at: &RegionAt,
    entry: &crate::fit::bank::ModelEntry,
    region_from_model: &Isometry3<f64>,
    crop_margin_share: f64,
) -> Option<(RegionCloud, Aabb)> {
    let margin_m = crop_margin_share * diagonal_m(&entry.min, &entry.max);
    let (lo, hi) = (
        entry.min.map(|v| v - margin_m),
        entry.max.map(|v| v + margin_m),
    );
    let to_model = region_from_model.inverse().to_homogeneous();
    let points: Vec<[f32; 3]> = rc
        .points
        .iter()
        .filter(|p| {
            let q = to_model.transform_point(&Point3::new(p[0] as f64, p[1] as f64, p[2] as f64));
            (0..3).all(|k| q[k] >= lo[k] && q[k] <= hi[k])
        })
        .copied()
        .collect();
    if points.len() < 10 {
        return None;
    }
    let local = Aabb::of_points(&points)?;
    let o = [0, 1, 2].map(|k| at.cloud_origin[k] + rc.frame_origin[k]);
    let world = Aabb {
        min: [0, 1, 2].map(|k| local.min[k] + o[k]),
        max: [0, 1, 2].map(|k| local.max[k] + o[k]),
    };
    let sub = RegionCloud {
        frame_origin: rc.frame_origin,
        descriptor: describe(&points, rc.floor_z),
        points,
        floor_z: rc.floor_z,
        floor_found: rc.floor_found,
        stations: rc.stations.clone(),
        bounds: local,
    };
    Some((sub, world))
}

fn diagonal_m(min: &[f64; 3], max: &[f64; 3]) -> f64 {
    (0..3)
        .map(|k| (max[k] - min[k]).powi(2))
        .sum::<f64>()
        .sqrt()
}
