//! The coarse phase of automatic registration for one candidate: initial
//! guesses (footprint rectangles in upright mode, RANSAC on FPFH
//! correspondences), each scored as it stands ([`guesses`]), the best few
//! through coarse ICP ([`coarse_pose`], which stops early once a pose is
//! clear) and ranked at the middle level. What comes out are the starts of
//! the fine phase ([`super::refine`]).

use std::time::Instant;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;

use super::coarse::{ransac, CoarseParams};
use super::params::RegisterParams;
use super::region::{Descriptor, RegionCloud};
use crate::fit::bank::PreparedModel;
use crate::fit::features::{correspondences_indexed, FeatureIndex, Fpfh, MatchParams};
use crate::fit::icp::{align, evaluate, Dof, IcpParams, Method};
use crate::fit::prepared::{PreparedCloud, Pyramid};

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

/// Upright initial guesses `model_from_region` from the footprint rectangles.
fn footprint_hypotheses(
    desc: &Descriptor,
    floor_z: f64,
    model: &PreparedModel,
) -> Vec<Isometry3<f64>> {
    let m = &model.entry;
    // The model's own footprint rectangle centre, from its samples.
    let model_desc = model.footprint;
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

/// `hypotheses` (`model_from_region`) with the region turned about `centre`
/// by ± each non-zero angle of `offsets_deg`: the turned copies only.
fn turned_about(
    hypotheses: &[Isometry3<f64>],
    centre: [f64; 3],
    offsets_deg: &[f64],
) -> Vec<Isometry3<f64>> {
    let c = Translation3::new(centre[0], centre[1], centre[2]);
    let mut out = Vec::new();
    for &a in offsets_deg.iter().filter(|a| **a != 0.0) {
        for sign in [1.0, -1.0] {
            let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), sign * a.to_radians());
            // Turning the model about `centre` in the region's frame.
            let turn = Isometry3::from_parts(c, rot)
                * Isometry3::from_parts(c.inverse(), UnitQuaternion::identity());
            out.extend(hypotheses.iter().map(|h| (turn * h.inverse()).inverse()));
        }
    }
    out
}

/// A candidate's initial guesses (`model_from_region`), each scored as it
/// stands: what decides, before any ICP, which candidates and which of their
/// guesses are worth it.
pub(super) struct Guesses {
    hypotheses: Vec<Isometry3<f64>>,
    /// (fitness as it stands at the coarse level, index into `hypotheses`), best first.
    scored: Vec<(f64, usize)>,
    ransac_secs: f64,
}

impl Guesses {
    /// The best fitness of a guess as it stands (0 without guesses).
    pub fn best_fitness(&self) -> f64 {
        self.scored.first().map_or(0.0, |s| s.0)
    }
}

/// A candidate's best coarse poses (`model_from_region`), best first.
pub(super) struct Coarse {
    pub starts: Vec<Isometry3<f64>>,
    pub best_fitness: f64,
    /// The phase ended early, settled, before every guess it would try.
    pub settled: bool,
}

/// Initial guesses for one candidate from the footprint rectangles (upright
/// mode; none in 6 DOF), each scored as it stands. `None` when the region's
/// or the model's coarse level is empty.
pub(super) fn footprint_guesses(
    rc: &RegionCloud,
    desc: &Descriptor,
    region: &RegionLevels,
    model: &PreparedModel,
    params: &RegisterParams,
) -> Option<Guesses> {
    if region.pyramid.levels[0].is_empty() || model.pyramid.levels[0].is_empty() {
        return None;
    }
    let started = Instant::now();
    let mut g = Guesses {
        hypotheses: Vec::new(),
        scored: Vec::new(),
        ransac_secs: 0.0,
    };
    if params.dof == Dof::Four {
        let mut hypotheses = footprint_hypotheses(desc, rc.floor_z, model);
        // The view fits the model better at another yaw than along its own
        // rectangle (a cell seen along its diagonal): start from that yaw too.
        let m = &model.footprint;
        let fit = desc.seen_in(m.length_m, m.width_m);
        if fit.yaw_deg != desc.yaw_deg {
            let fitted = Descriptor {
                length_m: fit.length_m,
                width_m: fit.width_m,
                yaw_deg: fit.yaw_deg,
                center_xy: fit.center_xy,
                ..*desc
            };
            hypotheses.extend(footprint_hypotheses(&fitted, rc.floor_z, model));
        }
        if params.schedule.retry {
            let c = desc.center_xy;
            let turned = turned_about(
                &hypotheses,
                [c[0], c[1], rc.floor_z],
                &params.schedule.retry_yaw_offsets_deg,
            );
            hypotheses.extend(turned);
        }
        g.add(hypotheses, region, model, params);
    }
    g.ransac_secs = started.elapsed().as_secs_f64();
    Some(g)
}

impl Guesses {
    /// Whether RANSAC on features should add its guesses: always in 6 DOF
    /// (the only source there), in upright mode unless a footprint guess
    /// already stands at `schedule.settled_fitness` (the coarse phase's early
    /// exit: the region's features need not even be computed).
    pub fn needs_ransac(&self, params: &RegisterParams) -> bool {
        params.dof == Dof::Six || self.best_fitness() < params.schedule.settled_fitness
    }

    /// Scores `poses` as they stand and ranks them among the others.
    fn add(
        &mut self,
        poses: Vec<Isometry3<f64>>,
        region: &RegionLevels,
        model: &PreparedModel,
        params: &RegisterParams,
    ) {
        let coarse_d = params.schedule.coarse_distance_voxels * model.levels.voxels_m[0] as f64;
        let first = self.hypotheses.len();
        let coarse_m = &model.pyramid.levels[0];
        let scored: Vec<(f64, usize)> = poses
            .par_iter()
            .enumerate()
            .map(|(k, h)| {
                let f = evaluate(&region.guess_points, coarse_m, h, coarse_d).0;
                (f, first + k)
            })
            .collect();
        self.hypotheses.extend(poses);
        self.scored.extend(scored);
        self.scored
            .sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    }

    /// Adds the guesses of RANSAC on the region's features (`region.features`,
    /// computed by then) against the model's.
    pub fn add_ransac(
        &mut self,
        region: &RegionLevels,
        model: &PreparedModel,
        params: &RegisterParams,
        seed: u64,
    ) {
        let started = Instant::now();
        let (coarse_r, coarse_m) = (&region.pyramid.levels[0], &model.pyramid.levels[0]);
        let v = model.levels.voxels_m;
        let sched = &params.schedule;
        // Matching in 33-D is the costly part of RANSAC; a few hundred region
        // features (strided) propose as many good hypotheses as all of them. In
        // 6 DOF, RANSAC is the only source of hypotheses: it runs several rounds,
        // each on the next share of the strided features.
        let stride = region.features.len().div_ceil(params.max_features).max(1);
        let rounds = if params.dof == Dof::Four {
            1
        } else {
            sched.ransac_rounds_6dof.max(1)
        };
        let mut found = Vec::new();
        for round in 0..rounds {
            let offset = round % stride;
            let few: Vec<Fpfh> = region
                .features
                .iter()
                .skip(offset)
                .step_by(stride)
                .copied()
                .collect();
            let corrs: Vec<(usize, usize)> = correspondences_indexed(
                &few,
                &FeatureIndex::build(&few),
                &model.features,
                &model.feature_index,
                &MatchParams::default(),
            )
            .into_iter()
            .map(|(i, j)| (offset + i * stride, j))
            .collect();
            let coarse = CoarseParams {
                dof: params.dof,
                inlier_distance_m: sched.ransac_inlier_voxels * v[0] as f64,
                seed: seed.wrapping_add(round as u64 * 0x9e37),
                iterations: if params.dof == Dof::Four {
                    sched.ransac_iterations
                } else {
                    sched.ransac_iterations_6dof
                },
                verify_hypotheses: sched.verify_hypotheses,
                verify_points: sched.verify_points,
                ..Default::default()
            };
            if let Some(r) = ransac(coarse_r, coarse_m, &corrs, &coarse) {
                found.push(r.target_from_source);
            }
        }
        self.add(found, region, model, params);
        self.ransac_secs += started.elapsed().as_secs_f64();
    }
}

/// Coarse ICP from a candidate's best guesses, in batches of
/// `refine_hypotheses`, best guess first: the phase ends early once a result
/// explains `schedule.settled_fitness` of the region at the middle level (a
/// pose that clear is not beaten by a guess that stood worse), else after
/// `coarse_hypotheses` guesses. Results are ranked by that fitness.
pub(super) fn coarse_pose(
    region: &RegionLevels,
    model: &PreparedModel,
    guesses: &Guesses,
    params: &RegisterParams,
) -> Coarse {
    let [coarse_m, mid_m] = [&model.pyramid.levels[0], &model.pyramid.levels[1]];
    let v = model.levels.voxels_m;
    let sched = &params.schedule;
    let started = Instant::now();
    let coarse_icp = IcpParams {
        dof: params.dof,
        method: region.method,
        max_distance_m: sched.coarse_distance_voxels * v[0] as f64,
        max_iterations: sched.iterations[0],
        ..Default::default()
    };
    let take = params.coarse_hypotheses.max(1).min(guesses.scored.len());
    let batch = params.refine_hypotheses.max(1);
    let mut tried: Vec<(f64, f64, usize, Isometry3<f64>)> = Vec::new();
    let mut settled = false;
    for chunk in guesses.scored[..take].chunks(batch) {
        tried.par_extend(chunk.par_iter().map(|&(_, k)| {
            let r = align(
                &region.coarse_source,
                coarse_m,
                &guesses.hypotheses[k],
                &coarse_icp,
            );
            let (fitness, rmse) = evaluate(
                &region.mid_source.points,
                mid_m,
                &r.target_from_source,
                sched.rank_distance_voxels * v[1] as f64,
            );
            (fitness, rmse, k, r.target_from_source)
        }));
        if tried.iter().any(|t| t.0 >= sched.settled_fitness) {
            settled = tried.len() < take;
            break;
        }
    }
    tried.sort_by(|a, b| {
        b.0.total_cmp(&a.0)
            .then(a.1.total_cmp(&b.1))
            .then(a.2.cmp(&b.2))
    });
    let icp_runs = tried.len();
    tried.truncate(params.refine_hypotheses.max(1));
    let best_fitness = tried.first().map_or(0.0, |t| t.0);
    tracing::debug!(
        model = %model.entry.name,
        hypotheses = guesses.hypotheses.len(),
        as_stand = guesses.best_fitness(),
        icp_runs,
        best_fitness,
        ransac_secs = guesses.ransac_secs,
        coarse_secs = started.elapsed().as_secs_f64(),
        "candidate coarse"
    );
    Coarse {
        starts: tried.into_iter().map(|t| t.3).collect(),
        best_fitness,
        settled,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turned_guesses_turn_the_model_about_the_views_centre() {
        let guess = Isometry3::from_parts(
            Translation3::new(0.3, -0.2, 0.1),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.4),
        );
        let centre = [2.0, 1.0, 0.0];
        let turned = turned_about(&[guess], centre, &[5.0, 0.0]);
        assert_eq!(turned.len(), 2, "±5°, none for 0");
        for (t, sign) in turned.iter().zip([1.0, -1.0]) {
            // The model's pose in the region frame, turned by ±5° about the centre.
            let (before, after) = (guess.inverse(), t.inverse());
            let turn = after.rotation.angle_to(&before.rotation).to_degrees();
            assert!((turn - 5.0).abs() < 1e-9, "turned {turn}°");
            let yaw = |i: &Isometry3<f64>| i.rotation.euler_angles().2;
            assert!((yaw(&after) - yaw(&before) - sign * 5f64.to_radians()).abs() < 1e-9);
            // A model point at the centre stays there.
            let c = nalgebra::Point3::new(centre[0], centre[1], centre[2]);
            let m = before.inverse_transform_point(&c);
            assert!((after.transform_point(&m) - c).norm() < 1e-9);
        }
    }
}
