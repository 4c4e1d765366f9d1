//! Registration of a scanned object (a point-cloud model cut from one scan) into
//! another scan of it: the hard case, where model and scene share no points —
//! other sampling, noise, viewpoint and occlusion, clutter around.
//!
//! Everything scales with the object's size (one voxel ≈ size / 50). Both
//! clouds are downsampled and given normals (the file's, else estimated and
//! turned towards the scanner); FPFH on both, matched mutually in feature space
//! (90 %+ of those matches are wrong in clutter); 6-DOF RANSAC with PCL's
//! prerejection (or 4-DOF for upright machines); then several of the best
//! hypotheses, not one, are refined with multi-scale GICP under a Geman–McClure
//! kernel and the one that explains most of the source's points wins. A
//! repeated, re-seeded round runs when the winner explains too little.

use nalgebra::Isometry3;

use super::coarse::{self, CoarseParams};
use super::pairwise::{prepare_params, world_from_local};
use crate::fit::features::{self, FpfhParams, MatchParams};
use crate::fit::icp::{self, Dof, IcpParams, IcpResult, Stage};
use crate::fit::prepared::{PrepareParams, PreparedCloud, Pyramid};
use scan2twin_geom::cloud::PointCloud;

/// Parameters of [`register`]; [`ScannedPairParams::for_object_size`] derives them.
#[derive(Debug, Clone, PartialEq)]
pub struct ScannedPairParams {
    /// Voxel of the feature clouds, metres.
    pub coarse_voxel_m: f32,
    pub fpfh: FpfhParams,
    pub matching: MatchParams,
    pub ransac: CoarseParams,
    /// Coarse to fine ICP.
    pub stages: Vec<Stage>,
    pub icp: IcpParams,
    /// Neighbours for normal estimation.
    pub normal_neighbours: usize,
    /// Where the scanners stood (world); `None`: the clouds' first sensor origin.
    pub source_viewpoint: Option<[f64; 3]>,
    pub target_viewpoint: Option<[f64; 3]>,
    /// A result explaining less than this share of the source's points (within
    /// the finest stage's distance) starts another, re-seeded round. Default 0.5.
    pub min_fitness: f64,
    /// Rounds at most. Default 3.
    pub rounds: usize,
}

impl ScannedPairParams {
    /// Settings for an object about `size_m` across (its box diagonal).
    pub fn for_object_size(size_m: f64, dof: Dof) -> ScannedPairParams {
        let v = (size_m / 50.0) as f32;
        ScannedPairParams {
            coarse_voxel_m: v,
            fpfh: FpfhParams {
                radius_m: 5.0 * v,
                max_neighbours: 100,
            },
            matching: MatchParams::default(),
            ransac: CoarseParams {
                dof,
                inlier_distance_m: 1.5 * v as f64,
                seed: 7,
                ..CoarseParams::default()
            },
            stages: vec![
                Stage {
                    voxel_m: v,
                    max_distance_m: 5.0 * f64::from(v),
                },
                Stage {
                    voxel_m: v / 2.0,
                    max_distance_m: 1.5 * f64::from(v),
                },
            ],
            icp: IcpParams {
                dof,
                ..IcpParams::default()
            },
            normal_neighbours: 15,
            source_viewpoint: None,
            target_viewpoint: None,
            min_fitness: 0.5,
            rounds: 3,
        }
    }
}

/// What [`register`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct ScannedPairResult {
    /// target_from_source, world coordinates.
    pub target_from_source: Isometry3<f64>,
    /// The winning hypothesis' finest ICP stage.
    pub fine: IcpResult,
    /// Feature correspondences of the last round.
    pub correspondences: usize,
    /// Rounds run.
    pub rounds: usize,
}

/// Why nothing could be registered.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    #[error("the {0} cloud has no points")]
    Empty(&'static str),
    #[error("no hypothesis: too few feature correspondences ({0})")]
    NoHypothesis(usize),
}

/// Registers `source` (the scanned object) into `target` (module doc).
pub fn register(
    source: &PointCloud,
    target: &PointCloud,
    params: &ScannedPairParams,
) -> Result<ScannedPairResult, Error> {
    if source.is_empty() {
        return Err(Error::Empty("source"));
    }
    if target.is_empty() {
        return Err(Error::Empty("target"));
    }
    let prep = |cloud, vp| prepare_params(cloud, vp, params.normal_neighbours);
    let (sp, tp) = (
        prep(source, params.source_viewpoint),
        prep(target, params.target_viewpoint),
    );
    let level = |cloud: &PointCloud, p: &PrepareParams| {
        PreparedCloud::new(
            &cloud.points,
            cloud.normals.as_deref(),
            &PrepareParams {
                voxel_m: params.coarse_voxel_m,
                ..*p
            },
        )
    };
    let (s, t) = rayon::join(|| level(source, &sp), || level(target, &tp));
    let (fs, ft) = rayon::join(
        || features::fpfh(&s, &params.fpfh),
        || features::fpfh(&t, &params.fpfh),
    );
    let corrs = features::correspondences(&fs, &ft, &params.matching);
    if corrs.len() < 3 {
        return Err(Error::NoHypothesis(corrs.len()));
    }
    let voxels: Vec<f32> = params.stages.iter().map(|s| s.voxel_m).collect();
    let (s_pyr, t_pyr) = rayon::join(
        || Pyramid::build(&source.points, source.normals.as_deref(), &voxels, &sp),
        || Pyramid::build(&target.points, target.normals.as_deref(), &voxels, &tp),
    );
    let mut best: Option<IcpResult> = None;
    let mut rounds = 0;
    for round in 0..params.rounds.max(1) {
        rounds = round + 1;
        let ransac = CoarseParams {
            seed: params.ransac.seed.wrapping_add(round as u64 * 7919),
            ..params.ransac
        };
        let Some(r) = coarse::ransac(&s, &t, &corrs, &ransac) else {
            continue;
        };
        let fine = icp::align_multiscale(
            &s_pyr,
            &t_pyr,
            &params.stages,
            &r.target_from_source,
            &params.icp,
        );
        if best
            .as_ref()
            .is_none_or(|b| (fine.fitness, -fine.rmse_m) > (b.fitness, -b.rmse_m))
        {
            best = Some(fine);
        }
        if best
            .as_ref()
            .is_some_and(|b| b.fitness >= params.min_fitness)
        {
            break;
        }
    }
    let fine = best.ok_or(Error::NoHypothesis(corrs.len()))?;
    let world = world_from_local(&fine.target_from_source, &source.origin, &target.origin);
    Ok(ScannedPairResult {
        target_from_source: world,
        fine,
        correspondences: corrs.len(),
        rounds,
    })
}
