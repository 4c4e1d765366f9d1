//! Step 1 of tracking: a known facility re-registered from its last pose.
//!
//! The scan is cropped to the model's box at its last pose grown by a margin
//! ([`prepare_region`] removes floor and strays and keeps the main object), and
//! registration's refinement ([`refine_pose`]) runs from the last pose at the
//! model's middle then fine level with tracking's small correspondence distances. No hypotheses, no features: a machine that did
//! not move (or crept a few centimetres) converges in a few iterations. The
//! result is scored with [`fit`]; the caller decides whether the score holds.

use nalgebra::Isometry3;

use super::boxes::{world_box, PlacedBox};
use super::crop::CropIndex;
use super::TrackParams;
use crate::register::bank::{Levels, ModelBank, ModelEntry};
use crate::register::icp::Method;
use crate::register::prepared::{
    stride_for, strided_level, whole_level, PrepareParams, PreparedCloud, Pyramid,
};
use crate::register::refine::{refine_pose, scaled_score, typical_spacing_m, Schedule, Step};
use crate::register::region::{prepare_region, RegionCloud, RegionParams};
use crate::register::score::{fit, Fit, ScoreParams, ScoredModel};
use crate::register::symmetry::surface_motion_m;
use scan2twin_geom::cloud::kdtree::KdTree;
use scan2twin_geom::cloud::normals::NormalParams;
use scan2twin_geom::cloud::voxel::{self, VoxelParams};
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::{Placement, Pose};

/// What re-registering one facility from its last pose gave.
#[derive(Debug, Clone, PartialEq)]
pub struct Refined {
    /// Index of the facility's model in the bank.
    pub model_index: usize,
    pub world_from_model: Isometry3<f64>,
    pub fit: Fit,
    /// Object points found in the box around the last pose.
    pub points: usize,
    /// How far the refined pose is from the last one (m, degrees).
    pub translation_m: f64,
    pub rotation_deg: f64,
    /// Mean distance the model's surface moved from the start pose (point to plane, m).
    pub moved_surface_m: f64,
}

/// Why a facility could not be re-registered at all.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unrefined {
    /// Its model is not in the bank (or has no samples), e.g. a dummy.
    NoModel,
    /// The box around its last pose holds no object points.
    Empty,
}

/// How step 1 aligns at the middle and fine levels: point-to-plane on the
/// model's normals. From the last pose ICP converges in one or two iterations
/// there, so the region's own normals (which GICP would also need) cost more
/// than the alignment itself; a model's normals are its mesh's.
const STEP_METHOD: Method = Method::PointToPlane;

/// The region's levels for [`refine_pose`], and its whole fine level (points
/// and KD-tree, no normals) for scoring. ICP only ever reads the strided source
/// of a region level ([`Schedule::source_points`]), so each level is that
/// source alone: with its normals at the coarse level ([`strided_level`], for
/// GICP), without at the others ([`STEP_METHOD`]). Without `coarse` the coarse
/// level is left empty (not used).
fn region_levels(
    points: &[[f32; 3]],
    voxels_m: &[f32; 3],
    prep: &PrepareParams,
    sched: &Schedule,
    coarse: bool,
) -> (Pyramid, PreparedCloud) {
    let empty = || PreparedCloud {
        points: Vec::new(),
        normals: Vec::new(),
        curvature: Vec::new(),
        tree: KdTree::build(&[]),
        voxel_m: voxels_m[0],
    };
    let coarse_level = if coarse {
        strided_level(points, voxels_m[0], sched.source_points[0], prep).0
    } else {
        empty()
    };
    let mid = PreparedCloud {
        points: strided(points, voxels_m[1], sched.source_points[1], prep),
        voxel_m: voxels_m[1],
        ..empty()
    };
    let fine_whole = whole_level(points, voxels_m[2], prep.grid_offset_voxels);
    let fine = fine_whole.strided_source(sched.source_points[2]);
    (
        Pyramid {
            levels: vec![coarse_level, mid, fine],
        },
        fine_whole,
    )
}

/// `points` downsampled at `voxel_m` and evenly strided to at most
/// `source_points`, as [`PreparedCloud::strided_source`] picks them (no KD-tree).
fn strided(
    points: &[[f32; 3]],
    voxel_m: f32,
    source_points: usize,
    prep: &PrepareParams,
) -> Vec<[f32; 3]> {
    let vp = VoxelParams {
        voxel_m,
        grid_offset_voxels: prep.grid_offset_voxels,
    };
    let down = voxel::downsample(points, None, &vp).points;
    let stride = stride_for(down.len(), source_points);
    down.into_iter().step_by(stride).collect()
}

/// The scan's object points in `entry`'s box at `last` grown by the margin,
/// prepared as a region, and the region's frame in the world.
pub(super) fn crop_around(
    cloud: &PointCloud,
    index: &CropIndex,
    entry: &ModelEntry,
    last: &Pose,
    params: &TrackParams,
) -> Result<(RegionCloud, Isometry3<f64>), Unrefined> {
    let bounds = world_box(entry, last).expanded(params.margin_m);
    // Only what stands inside the model's own (turned) box: the axis-aligned box
    // of a long machine standing diagonally also holds its neighbours.
    let mut sub = index.crop(cloud, &bounds);
    let inside = PlacedBox::new(entry, last, params.margin_m);
    sub.points.retain(|p| {
        inside.contains([
            cloud.origin[0] + p[0] as f64,
            cloud.origin[1] + p[1] as f64,
            cloud.origin[2] + p[2] as f64,
        ])
    });
    let region_params = RegionParams {
        remove_floor: params.register.region.remove_floor
            && params.register.dof == crate::register::icp::Dof::Four,
        ..params.register.region
    };
    let rc = prepare_region(&sub, &bounds, &region_params).ok_or(Unrefined::Empty)?;
    let world_from_region = Isometry3::translation(
        cloud.origin[0] + rc.frame_origin[0],
        cloud.origin[1] + rc.frame_origin[1],
        cloud.origin[2] + rc.frame_origin[2],
    );
    Ok((rc, world_from_region))
}

/// Scores bank model `model_index` at each of `poses` on the same points: the
/// scan's object points around `last` (as step 1 crops them), and how many
/// points the fitness is a share of. Tracking asks it whether the scan still
/// fits a facility's last pose as well as a new one.
pub fn fits_near(
    cloud: &PointCloud,
    index: &CropIndex,
    model_index: usize,
    last: &Pose,
    poses: &[Pose],
    bank: &ModelBank,
    params: &TrackParams,
) -> Result<(Vec<Fit>, usize), Unrefined> {
    let entry = bank.entries().get(model_index).ok_or(Unrefined::NoModel)?;
    let levels = Levels::for_size(entry.diagonal_m());
    let model = bank
        .prepared(model_index, levels)
        .map_err(|_| Unrefined::NoModel)?;
    let (rc, world_from_region) = crop_around(cloud, index, entry, last, params)?;
    // The fine level exactly as refine_from scores on it.
    let fine_r = whole_level(
        &rc.points,
        levels.voxels_m[2],
        PrepareParams::default().grid_offset_voxels,
    );
    let score_params = fine_score_params(&fine_r, levels.voxels_m[2], params);
    let scored = ScoredModel::of(&model);
    // As `fit` strides the region's points.
    let stride = fine_r.len().div_ceil(score_params.max_points).max(1);
    let counted = fine_r.len().div_ceil(stride);
    let fits = poses
        .iter()
        .map(|pose| {
            let model_from_region = (world_from_region.inverse() * pose.0).inverse();
            fit(
                &fine_r,
                &scored,
                &model_from_region,
                &rc.stations,
                rc.floor(),
                &score_params,
            )
        })
        .collect();
    Ok((fits, counted))
}

/// Re-registers `placement` from its last pose.
pub fn refine(
    cloud: &PointCloud,
    index: &CropIndex,
    placement: &Placement,
    bank: &ModelBank,
    params: &TrackParams,
) -> Result<Refined, Unrefined> {
    let model_index = bank
        .entries()
        .iter()
        .position(|e| e.name == placement.model)
        .ok_or(Unrefined::NoModel)?;
    refine_from(
        cloud,
        index,
        model_index,
        &placement.pose(),
        bank,
        params,
        false,
    )
}

/// Registers bank model `model_index` from the guess `start`; with `coarse`, a
/// coarse-level ICP with a wide correspondence distance runs first (for guesses
/// that are off by decimetres, such as a cluster's box).
pub fn refine_from(
    cloud: &PointCloud,
    index: &CropIndex,
    model_index: usize,
    start: &Pose,
    bank: &ModelBank,
    params: &TrackParams,
    coarse: bool,
) -> Result<Refined, Unrefined> {
    let entry = bank.entries().get(model_index).ok_or(Unrefined::NoModel)?;
    let levels = Levels::for_size(entry.diagonal_m());
    let model = bank
        .prepared(model_index, levels)
        .map_err(|_| Unrefined::NoModel)?;
    let last = *start;
    let (rc, world_from_region) = crop_around(cloud, index, entry, &last, params)?;
    let model_from_region = (world_from_region.inverse() * last.0).inverse();

    let v = levels.voxels_m;
    let prep = PrepareParams {
        normals: NormalParams {
            viewpoint: rc.stations.first().copied(),
            ..Default::default()
        },
        ..Default::default()
    };
    let sched = &params.register.schedule;
    let (region, fine_r) = region_levels(&rc.points, &v, &prep, sched, coarse);
    let pose = refine_pose(
        &region,
        &model.pyramid,
        &model_from_region,
        &icp_steps(params, v[0], coarse),
        params.register.dof,
        sched,
    );
    let score_params = fine_score_params(&fine_r, v[2], params);
    let f = fit(
        &fine_r,
        &ScoredModel::of(&model),
        &pose,
        &rc.stations,
        rc.floor(),
        &score_params,
    );
    let world_from_model = world_from_region * pose.inverse();
    let now = Pose(world_from_model);
    // A change the model's surface does not show is no change: a round bin turns
    // freely under ICP, a long wall slides along itself. Such a pose keeps the last one.
    let [mid_m, fine_m] = [&model.pyramid.levels[1], &model.pyramid.levels[2]];
    let moved_surface_m = surface_motion_m(mid_m, fine_m, &(last.0.inverse() * world_from_model));
    let world_from_model = if !coarse && moved_surface_m < params.same_surface_m {
        last.0
    } else {
        world_from_model
    };
    Ok(Refined {
        model_index,
        world_from_model,
        moved_surface_m,
        fit: f,
        points: rc.points.len(),
        translation_m: last.translation_to(&now),
        rotation_deg: last.rotation_to_deg(&now),
    })
}

/// Step 1's ICP schedule: with `coarse`, a GICP step at the coarse level
/// (`coarse_voxel_m`) with registration's wide distance first; then the middle
/// and fine levels at tracking's small distances ([`TrackParams::icp_distances_m`]).
fn icp_steps(params: &TrackParams, coarse_voxel_m: f32, coarse: bool) -> Vec<Step> {
    let sched = &params.register.schedule;
    let [mid_d, fine_d] = params.icp_distances_m;
    let coarse_step = Step {
        level: 0,
        max_distance_m: sched.coarse_distance_voxels * coarse_voxel_m as f64,
        max_iterations: sched.track_iterations[0],
        tolerance_voxels: sched.track_tolerance_voxels,
        method: Method::Gicp,
    };
    let fine_steps = [(1, mid_d), (2, fine_d)].map(|(level, max_distance_m)| Step {
        level,
        max_distance_m,
        max_iterations: sched.track_iterations[level],
        tolerance_voxels: sched.track_tolerance_voxels,
        method: STEP_METHOD,
    });
    coarse
        .then_some(coarse_step)
        .into_iter()
        .chain(fine_steps)
        .collect()
}

/// Registration's score settings scaled to the region's fine level (its voxel
/// `fine_voxel_m` and typical point spacing), as [`refine_from`] and
/// [`fits_near`] both score.
fn fine_score_params(
    fine_r: &PreparedCloud,
    fine_voxel_m: f32,
    params: &TrackParams,
) -> ScoreParams {
    let sched = &params.register.schedule;
    let spacing_m = typical_spacing_m(fine_r, sched.spacing_sample_points);
    scaled_score(&params.register.score, fine_voxel_m, spacing_m, sched)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::register::icp::tests::l_shape;
    use scan2twin_geom::rng::Rng;

    /// The cube's walls at `pose` as a scan would show them: every 2 cm, 3 mm noise.
    fn cube_scan(pose: &Pose, seed: u64) -> PointCloud {
        let mut rng = Rng::new(seed);
        let mut points = Vec::new();
        for i in 0..=50 {
            for j in 0..=50 {
                let (u, v) = (-0.5 + i as f64 * 0.02, j as f64 * 0.02);
                for c in [[u, -0.5, v], [u, 0.5, v], [-0.5, u, v], [0.5, u, v]] {
                    let w = pose.apply(c);
                    let mut n = || rng.range(-0.003, 0.003);
                    points.push([
                        (w[0] + n()) as f32,
                        (w[1] + n()) as f32,
                        (w[2] + n()) as f32,
                    ]);
                }
            }
        }
        PointCloud::from_points([0.0; 3], points)
    }

    /// The last pose fits a scan of the cube standing there better than a pose
    /// 4 cm off, and worse than the new place of a cube that crept 5 cm.
    #[test]
    fn fits_near_tells_a_biased_pose_from_a_creep() {
        let bank = crate::track::tests::cube_bank();
        let params = TrackParams::default();
        let last = Pose::from_xyz_yaw([3.0, 2.0, 0.0], 20.0);
        let off = Pose::from_xyz_yaw([3.04, 2.0, 0.0], 20.0);
        let stayed = cube_scan(&last, 1);
        let index = CropIndex::build(&stayed, 1.0);
        let (f, n) = fits_near(&stayed, &index, 0, &last, &[last, off], &bank, &params).unwrap();
        assert!(n > 100, "{n} points scored");
        assert!(f[0].fitness > 0.9, "{f:?}");
        assert!(f[0].fitness > f[1].fitness + 0.1, "{f:?}");
        let crept = cube_scan(&Pose::from_xyz_yaw([3.05, 2.0, 0.0], 20.0), 2);
        let index = CropIndex::build(&crept, 1.0);
        let now = Pose::from_xyz_yaw([3.05, 2.0, 0.0], 20.0);
        let (f, _) = fits_near(&crept, &index, 0, &last, &[last, now], &bank, &params).unwrap();
        assert!(f[1].fitness > f[0].fitness + 0.1, "{f:?}");
        // Nothing there: nothing to score.
        let empty = PointCloud::default();
        let index = CropIndex::build(&empty, 1.0);
        assert_eq!(
            fits_near(&empty, &index, 0, &last, &[last], &bank, &params),
            Err(Unrefined::Empty)
        );
    }

    #[test]
    fn region_levels_match_the_whole_pyramid_strided() {
        let points = l_shape(40_000, 21);
        let voxels_m = [0.1, 0.05, 0.02];
        let prep = PrepareParams {
            normals: NormalParams {
                viewpoint: Some([3.0, -2.0, 4.0]),
                ..Default::default()
            },
            ..Default::default()
        };
        let sched = Schedule::default();
        let whole = Pyramid::build(&points, None, &voxels_m, &prep);
        let (levels, fine) = region_levels(&points, &voxels_m, &prep, &sched, true);
        for k in 0..3 {
            let want = whole.levels[k].strided_source(sched.source_points[k]);
            assert!(want.len() < whole.levels[k].len() || k == 0);
            assert_eq!(levels.levels[k].points, want.points, "level {k}");
            if k == 0 {
                assert_eq!(levels.levels[k].normals, want.normals, "level {k}");
                assert_eq!(levels.levels[k].curvature, want.curvature, "level {k}");
            } else {
                // Point-to-plane reads the model's normals only.
                assert!(levels.levels[k].normals.is_empty(), "level {k}");
            }
        }
        assert_eq!(fine.points, whole.levels[2].points);
        assert_eq!(fine.tree.len(), whole.levels[2].len());
        let (no_coarse, _) = region_levels(&points, &voxels_m, &prep, &sched, false);
        assert!(no_coarse.levels[0].is_empty());
        assert_eq!(no_coarse.levels[2].points, levels.levels[2].points);
    }
}
