//! Running ICP: the iterations to convergence at one resolution
//! ([`align_unscored`], [`align`]), coarse to fine ([`align_multiscale`]), and
//! how well a pose fits ([`evaluate`], [`pose_error`]).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;

use super::system::{linearise, solve, to_v};
use super::{IcpParams, IcpResult, Stage, CHUNK};
use crate::fit::prepared::{PreparedCloud, Pyramid};

/// Share of `source` points (under `pose`) with a target point within
/// `max_distance_m`, and the RMS of those distances. (0, 0) on empty input.
pub fn evaluate(
    source: &[[f32; 3]],
    target: &PreparedCloud,
    pose: &Isometry3<f64>,
    max_distance_m: f64,
) -> (f64, f64) {
    if source.is_empty() {
        return (0.0, 0.0);
    }
    let rot = pose.rotation.to_rotation_matrix().into_inner();
    let t = pose.translation.vector;
    let max_d = max_distance_m as f32;
    let partial: Vec<(usize, f64)> = source
        .par_chunks(CHUNK)
        .map(|chunk| {
            let mut n = 0usize;
            let mut sq = 0.0f64;
            for sp in chunk {
                let q = rot * to_v(sp) + t;
                if let Some(nb) = target
                    .tree
                    .nearest_within(&[q.x as f32, q.y as f32, q.z as f32], max_d)
                {
                    n += 1;
                    sq += nb.distance_sq_m2 as f64;
                }
            }
            (n, sq)
        })
        .collect();
    let (n, sq) = partial
        .iter()
        .fold((0usize, 0.0f64), |a, b| (a.0 + b.0, a.1 + b.1));
    let rmse = if n > 0 { (sq / n as f64).sqrt() } else { 0.0 };
    (n as f64 / source.len() as f64, rmse)
}

/// The centroid of `points` and their RMS distance from it (zeros when empty).
fn centroid_and_radius(points: &[[f32; 3]]) -> (Vector3<f64>, f64) {
    if points.is_empty() {
        return (Vector3::zeros(), 0.0);
    }
    let n = points.len() as f64;
    let c = points.iter().map(to_v).sum::<Vector3<f64>>() / n;
    let sq: f64 = points.iter().map(|p| (to_v(p) - c).norm_squared()).sum();
    (c, (sq / n).sqrt())
}

/// When ICP stops: both absolute tolerances met, or the update moved the
/// source by less than [`IcpParams::tolerance_voxels`] of the target's voxel.
struct Convergence {
    centroid: Vector3<f64>,
    radius_m: f64,
    relative_m: f64,
}

impl Convergence {
    fn new(source: &PreparedCloud, target: &PreparedCloud, p: &IcpParams) -> Self {
        let (centroid, radius_m) = centroid_and_radius(&source.points);
        let voxel_m = target.voxel_m as f64;
        Convergence {
            centroid,
            radius_m,
            relative_m: if voxel_m.is_finite() && voxel_m > 0.0 {
                p.tolerance_voxels.max(0.0) * voxel_m
            } else {
                0.0
            },
        }
    }

    /// `pose` is the pose before the update (ω, v) was applied.
    fn reached(
        &self,
        pose: &Isometry3<f64>,
        omega: &Vector3<f64>,
        v: &Vector3<f64>,
        p: &IcpParams,
    ) -> bool {
        if v.norm() < p.translation_tolerance_m && omega.norm() < p.rotation_tolerance_rad {
            return true;
        }
        // A left update moves a point q by about v + ω × q.
        let c = pose * nalgebra::Point3::from(self.centroid);
        let moved_m = (v + omega.cross(&c.coords)).norm() + omega.norm() * self.radius_m;
        moved_m < self.relative_m
    }
}

/// ICP at one resolution from `initial` (target_from_source in local coordinates).
pub fn align(
    source: &PreparedCloud,
    target: &PreparedCloud,
    initial: &Isometry3<f64>,
    params: &IcpParams,
) -> IcpResult {
    let mut result = align_unscored(source, target, initial, params);
    let (fitness, rmse_m) = evaluate(
        &source.points,
        target,
        &result.target_from_source,
        params.max_distance_m,
    );
    result.fitness = fitness;
    result.rmse_m = rmse_m;
    result
}

/// [`align`] without the closing pass that measures fitness and RMSE (both
/// left 0): for callers that score the pose their own way, as refinement does.
pub fn align_unscored(
    source: &PreparedCloud,
    target: &PreparedCloud,
    initial: &Isometry3<f64>,
    params: &IcpParams,
) -> IcpResult {
    let mut pose = *initial;
    let mut iterations = 0;
    let mut converged = false;
    let mut degenerate =
        source.len() < params.min_correspondences || target.len() < params.min_correspondences;
    let convergence = Convergence::new(source, target, params);
    while !degenerate && iterations < params.max_iterations {
        let sums = linearise(source, target, &pose, params);
        if sums.count < params.min_correspondences {
            degenerate = true;
            break;
        }
        let Some(delta) = solve(&sums, params.dof) else {
            degenerate = true;
            break;
        };
        iterations += 1;
        let omega = Vector3::new(delta[0], delta[1], delta[2]);
        let v = Vector3::new(delta[3], delta[4], delta[5]);
        let update = Isometry3::from_parts(
            Translation3::from(v),
            UnitQuaternion::from_scaled_axis(omega),
        );
        let reached = convergence.reached(&pose, &omega, &v, params);
        pose = update * pose;
        if reached {
            converged = true;
            break;
        }
    }
    IcpResult {
        target_from_source: pose,
        rmse_m: 0.0,
        fitness: 0.0,
        iterations,
        converged,
        degenerate,
    }
}

/// Coarse-to-fine ICP: stage `i` aligns `source.levels[i]` to `target.levels[i]`
/// with `stages[i].max_distance_m`, starting where stage `i − 1` ended. A stage
/// that comes out degenerate keeps the previous pose and the next stage goes on.
pub fn align_multiscale(
    source: &Pyramid,
    target: &Pyramid,
    stages: &[Stage],
    initial: &Isometry3<f64>,
    params: &IcpParams,
) -> IcpResult {
    let mut result = IcpResult {
        target_from_source: *initial,
        rmse_m: 0.0,
        fitness: 0.0,
        iterations: 0,
        converged: false,
        degenerate: true,
    };
    let mut iterations = 0;
    for ((s, t), stage) in source.levels.iter().zip(&target.levels).zip(stages) {
        let p = IcpParams {
            max_distance_m: stage.max_distance_m,
            ..*params
        };
        let r = align(s, t, &result.target_from_source, &p);
        iterations += r.iterations;
        result = r;
    }
    result.iterations = iterations;
    result
}

/// Rotation angle (degrees) and translation (metres) between two poses.
pub fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let d = a.inverse() * b;
    (
        d.rotation.angle().to_degrees(),
        (a.translation.vector - b.translation.vector).norm(),
    )
}
