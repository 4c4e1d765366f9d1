//! Pose refinement: ICP down a region's and a model's pyramids by a schedule,
//! and the score's distances scaled to the object. The one refinement that
//! automatic registration (the fine stages after the hypotheses) and tracking
//! (re-registration from a facility's last pose) both run.

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use super::score::ScoreParams;
use crate::fit::icp::{align_unscored, Dof, IcpParams, Method};
use crate::fit::prepared::{PreparedCloud, Pyramid};

/// The numbers of the registration schedule, each with its default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Schedule {
    /// One-point RANSAC iterations on feature correspondences (4-DOF). Default 300.
    pub ransac_iterations: usize,
    /// Three-point RANSAC iterations (6-DOF); 0 lets RANSAC choose. Default 0.
    pub ransac_iterations_6dof: usize,
    /// 6-DOF RANSAC runs this many times per candidate, each on another share
    /// of the region's features and another seed; every result is a hypothesis
    /// (4-DOF has its footprint hypotheses besides). Default 8.
    pub ransac_rounds_6dof: usize,
    /// A correspondence is a RANSAC inlier within this many coarse voxels. Default 2.
    pub ransac_inlier_voxels: f64,
    /// RANSAC hypotheses verified on points, at most. Default 16.
    pub verify_hypotheses: usize,
    /// Points a RANSAC hypothesis is verified on. Default 300.
    pub verify_points: usize,
    /// ICP sources at the coarse, middle and fine level are strided to at most
    /// this many points: a few thousand fix a pose as well as all. Default [1 000, 2 000, 3 000].
    pub source_points: [usize; 3],
    /// A candidate's guesses are scored as they stand on this many of the
    /// coarse level's points (evenly strided): enough to rank them. Default 300.
    pub guess_points: usize,
    /// Coarse ICP (and scoring the hypotheses as they stand): correspondences
    /// within this many coarse voxels. Default 3.
    pub coarse_distance_voxels: f64,
    /// Coarse results are ranked by fitness at the middle level within this many
    /// middle voxels. Default 1.5.
    pub rank_distance_voxels: f64,
    /// Coarse ICP takes a candidate's guesses in batches (of `refine_hypotheses`),
    /// best first, and stops once a result reaches this fitness at the middle
    /// level: that pose is clear. Above 1 every guess is tried. Default 0.95.
    pub settled_fitness: f64,
    /// A candidate whose best guess, as it stands, explains less than this
    /// share of what the region's best candidate's does gets no coarse ICP.
    /// 0 = every candidate does. Default 0.7.
    pub as_stand_share: f64,
    /// Middle and fine ICP of automatic registration: correspondences within this
    /// many voxels of the level. Default 2.
    pub fine_distance_voxels: f64,
    /// ICP iterations at the coarse, middle and fine level. Default [10, 10, 10].
    pub iterations: [usize; 3],
    /// ICP iterations of tracking's re-registration from a last pose at the
    /// coarse, middle and fine level (its distances are `TrackParams::icp_distances_m`).
    /// Default [15, 15, 10].
    pub track_iterations: [usize; 3],
    /// Automatic registration's middle and fine ICP also stop once an update
    /// moves the region by less than this share of the level's voxel
    /// ([`IcpParams::tolerance_voxels`]); 0 keeps the absolute tolerances only. Default 0.
    pub fine_tolerance_voxels: f64,
    /// The same for tracking's re-registration from a last pose. Default 0.05
    /// ([`crate::fit::icp::TOLERANCE_VOXELS`]).
    pub track_tolerance_voxels: f64,
    /// The score's distances are set for machines prepared at this fine voxel
    /// (m); smaller objects scale them down. Default 0.02.
    pub score_voxel_m: f64,
    /// A model sample counts as seen within this many typical scan spacings
    /// (a far object is sampled sparsely). Default 1.5.
    pub cover_spacings: f64,
    /// Points sampled to measure a region's typical spacing, at most. Default 2 000.
    pub spacing_sample_points: usize,
    /// The re-run without early exits ([`super::per_region`]'s `register_one`)
    /// also starts from every footprint guess turned by ± each of these angles
    /// (deg) about the view's centre, and gives coarse ICP that many times more
    /// guesses: a partial view's rectangle (a pallet jack's handle beside its
    /// forks, seen from one side) can lie several degrees off the model's,
    /// beyond coarse ICP's reach on a few hundred points. 0 adds none. Default [4, 8].
    pub retry_yaw_offsets_deg: [f64; 2],
    /// Set for that re-run only.
    #[serde(skip)]
    pub retry: bool,
}

impl Default for Schedule {
    fn default() -> Self {
        Schedule {
            ransac_iterations: 300,
            ransac_iterations_6dof: 0,
            ransac_rounds_6dof: 8,
            ransac_inlier_voxels: 2.0,
            verify_hypotheses: 16,
            verify_points: 300,
            source_points: [1000, 2000, 3000],
            guess_points: 300,
            coarse_distance_voxels: 3.0,
            rank_distance_voxels: 1.5,
            settled_fitness: 0.95,
            as_stand_share: 0.7,
            fine_distance_voxels: 2.0,
            iterations: [10, 10, 10],
            track_iterations: [15, 15, 10],
            fine_tolerance_voxels: 0.0,
            track_tolerance_voxels: crate::fit::icp::TOLERANCE_VOXELS,
            score_voxel_m: 0.02,
            cover_spacings: 1.5,
            spacing_sample_points: 2000,
            retry_yaw_offsets_deg: [4.0, 8.0],
            retry: false,
        }
    }
}

/// One ICP stage of a refinement: a pyramid level, the correspondence
/// distance and the iterations there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Index into both pyramids' levels (0 coarse … 2 fine).
    pub level: usize,
    pub max_distance_m: f64,
    pub max_iterations: usize,
    /// See [`IcpParams::tolerance_voxels`]; 0 is off.
    pub tolerance_voxels: f64,
    /// GICP, or point-to-plane for a view too sparse for its own covariances
    /// (see [`icp_method`]).
    pub method: Method,
}

/// ICP's error for a region whose finest level's points lie `spacing_m`
/// apart, aligned at `coarse_voxel_m` first: point-to-plane (the model's
/// normals only) once the points lie a coarse voxel or more apart, since then
/// each point's plane covariance comes from neighbours too far away to tell a
/// plane (a pallet jack's tubes seen with 200 points), and GICP would slide
/// on them; GICP otherwise.
pub fn icp_method(spacing_m: f64, coarse_voxel_m: f32) -> Method {
    if spacing_m >= coarse_voxel_m as f64 {
        Method::PointToPlane
    } else {
        Method::Gicp
    }
}

/// The steps of automatic registration's fine phase (middle, then fine level).
pub fn fine_steps(voxels_m: [f32; 3], schedule: &Schedule, method: Method) -> [Step; 2] {
    [1, 2].map(|level| Step {
        level,
        max_distance_m: schedule.fine_distance_voxels * voxels_m[level] as f64,
        max_iterations: schedule.iterations[level],
        tolerance_voxels: schedule.fine_tolerance_voxels,
        method,
    })
}

/// `model_from_region` refined from `start` through `steps`: each step aligns
/// the region's level (strided to the schedule's source size) onto the model's.
pub fn refine_pose(
    region: &Pyramid,
    model: &Pyramid,
    start: &Isometry3<f64>,
    steps: &[Step],
    dof: Dof,
    schedule: &Schedule,
) -> Isometry3<f64> {
    let mut pose = *start;
    for step in steps {
        let (Some(r), Some(m)) = (region.levels.get(step.level), model.levels.get(step.level))
        else {
            continue;
        };
        let source_points = schedule.source_points[step.level.min(2)];
        let params = IcpParams {
            dof,
            method: step.method,
            max_distance_m: step.max_distance_m,
            max_iterations: step.max_iterations,
            tolerance_voxels: step.tolerance_voxels,
            ..Default::default()
        };
        // Only the pose is kept: the caller scores it (its fitness here would be unused).
        pose =
            align_unscored(&r.strided_source(source_points), m, &pose, &params).target_from_source;
    }
    pose
}

/// The score's distances for an object prepared at `fine_voxel_m` in a region
/// whose points lie `spacing_m` apart: distances set for machines scale down
/// for small objects, and a sparsely sampled far object counts a model sample
/// as seen within about one scan spacing. Neither is tighter than
/// [`ScoreParams::noise_sigmas`] of the scan's measured noise, nor (for that
/// noise floor) wider than [`ScoreParams::noise_floor_max_voxels`] of the
/// object's fine voxel: a distance that wide explains any small object.
pub fn scaled_score(
    score: &ScoreParams,
    fine_voxel_m: f32,
    spacing_m: f64,
    schedule: &Schedule,
) -> ScoreParams {
    let scale = (fine_voxel_m as f64 / schedule.score_voxel_m).min(1.0);
    let noise_m = (score.noise_sigmas * score.scan_noise_m.unwrap_or(0.0))
        .min(score.noise_floor_max_voxels * fine_voxel_m as f64);
    ScoreParams {
        fit_distance_m: (score.fit_distance_m * scale).max(noise_m),
        cover_distance_m: (score.cover_distance_m * scale)
            .max(schedule.cover_spacings * spacing_m)
            .max(noise_m),
        floor_clearance_m: score.floor_clearance_m * scale,
        sunk_below_m: score.sunk_below_m * scale,
        ..*score
    }
}

/// Median distance to the nearest neighbour over (at most `max_points` of) the points (m).
pub fn typical_spacing_m(level: &PreparedCloud, max_points: usize) -> f64 {
    let stride = (level.len() / max_points.max(1)).max(1);
    let mut d: Vec<f32> = level
        .points
        .iter()
        .step_by(stride)
        .filter_map(|p| level.tree.k_nearest(p, 2).get(1).map(|n| n.distance_sq_m2))
        .collect();
    if d.is_empty() {
        return 0.0;
    }
    let mid = d.len() / 2;
    d.select_nth_unstable_by(mid, f32::total_cmp);
    (d[mid] as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_objects_get_tighter_score_distances_and_sparse_scans_looser_cover() {
        let s = Schedule::default();
        let base = ScoreParams::default();
        let machine = scaled_score(&base, 0.02, 0.005, &s);
        // Voxels are f32: equal within its precision.
        assert!((machine.fit_distance_m - base.fit_distance_m).abs() < 1e-6);
        assert!((machine.cover_distance_m - base.cover_distance_m).abs() < 1e-6);
        let small = scaled_score(&base, 0.005, 0.001, &s);
        assert!((small.fit_distance_m - base.fit_distance_m / 4.0).abs() < 1e-6);
        let sparse = scaled_score(&base, 0.02, 0.1, &s);
        assert!((sparse.cover_distance_m - 0.15).abs() < 1e-9);
    }

    #[test]
    fn a_noisy_scan_widens_the_distances_a_clean_one_leaves_them() {
        let s = Schedule::default();
        let clean = ScoreParams {
            scan_noise_m: Some(0.002),
            ..ScoreParams::default()
        };
        let small = scaled_score(&clean, 0.005, 0.001, &s);
        assert!((small.fit_distance_m - 0.00625).abs() < 1e-6, "{small:?}");
        let noisy = ScoreParams {
            scan_noise_m: Some(0.015),
            ..clean
        };
        // A small object's floor stops at five of its fine voxels (2.5 cm here).
        let small = scaled_score(&noisy, 0.005, 0.001, &s);
        assert!((small.fit_distance_m - 0.025).abs() < 1e-6, "{small:?}");
        assert!((small.cover_distance_m - 0.025).abs() < 1e-6);
        let machine = scaled_score(&noisy, 0.02, 0.005, &s);
        assert!((machine.fit_distance_m - 0.0375).abs() < 1e-9);
    }

    #[test]
    fn fine_steps_follow_the_levels_voxels() {
        let steps = fine_steps([0.08, 0.04, 0.02], &Schedule::default(), Method::Gicp);
        assert_eq!(steps[0].level, 1);
        assert!((steps[0].max_distance_m - 0.08).abs() < 1e-6);
        assert!((steps[1].max_distance_m - 0.04).abs() < 1e-6);
    }
}
