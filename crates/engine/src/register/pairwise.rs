//! Pairwise registration of two point clouds (two scans, or a model sample and
//! a scan crop): voxel downsampling and normals per resolution, optional FPFH +
//! RANSAC coarse alignment, then coarse-to-fine GICP.
//!
//! This is the only place in `register` that handles the clouds' `f64`
//! origins: with world = origin + local, the world transform T maps to the
//! local one `Trans(−o_t) · T · Trans(o_s)`, and back.

use nalgebra::{Isometry3, Point3, Translation3, Vector3};

use super::coarse::{self, CoarseParams, CoarseResult};
use crate::fit::features::{self, FpfhParams, MatchParams};
use crate::fit::icp::{self, IcpParams, IcpResult, Stage};
use crate::fit::prepared::{PrepareParams, PreparedCloud, Pyramid};
use scan2twin_geom::cloud::normals::NormalParams;
use scan2twin_geom::cloud::PointCloud;

/// What can make pairwise registration impossible.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    #[error("the {0} cloud has no points")]
    Empty(&'static str),
    #[error("the fine schedule is empty: give at least one ICP stage")]
    NoStages,
}

/// The optional global alignment before ICP.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoarseStage {
    /// Voxel size of the feature clouds, metres. Default 0.1.
    pub voxel_m: f32,
    /// Default radius 0.5 m (5 voxels), 100 neighbours.
    pub fpfh: FpfhParams,
    pub matching: MatchParams,
    /// Default 4-DOF, 0.2 m inliers (2 voxels).
    pub ransac: CoarseParams,
}

impl Default for CoarseStage {
    fn default() -> Self {
        CoarseStage {
            voxel_m: 0.1,
            fpfh: FpfhParams {
                radius_m: 0.5,
                max_neighbours: 100,
            },
            matching: MatchParams::default(),
            ransac: CoarseParams {
                inlier_distance_m: 0.2,
                ..Default::default()
            },
        }
    }
}

/// Parameters of [`pairwise`]. Defaults suit scans of halls and machines (metres).
#[derive(Debug, Clone, PartialEq)]
pub struct PairwiseParams {
    /// Coarse to fine ICP stages. Default one stage, 0.25 m voxels / 1 m
    /// (small_gicp's defaults); add finer stages for sub-centimetre work.
    pub stages: Vec<Stage>,
    /// Default GICP, 6-DOF, Geman–McClure, stopping at [`icp::TOLERANCE_VOXELS`]
    /// of the stage's voxel.
    pub icp: IcpParams,
    /// Normal estimation per level; the viewpoint is set from `*_viewpoint`. Default k = 10.
    pub normal_neighbours: usize,
    /// Global alignment first; `None` (default) starts ICP from `initial_target_from_source`.
    pub coarse: Option<CoarseStage>,
    /// World target_from_source to start from. Default identity.
    pub initial_target_from_source: Isometry3<f64>,
    /// Where the source's scanner stood (world). Default `None`: the cloud's first
    /// sensor origin, if it has one; without any, normals are not oriented.
    pub source_viewpoint: Option<[f64; 3]>,
    /// Same for the target.
    pub target_viewpoint: Option<[f64; 3]>,
}

impl Default for PairwiseParams {
    fn default() -> Self {
        PairwiseParams {
            stages: vec![Stage {
                voxel_m: 0.25,
                max_distance_m: 1.0,
            }],
            icp: IcpParams {
                tolerance_voxels: icp::TOLERANCE_VOXELS,
                ..Default::default()
            },
            normal_neighbours: 10,
            coarse: None,
            initial_target_from_source: Isometry3::identity(),
            source_viewpoint: None,
            target_viewpoint: None,
        }
    }
}

/// The outcome of [`pairwise`].
#[derive(Debug, Clone, PartialEq)]
pub struct PairwiseResult {
    /// World target_from_source. With georeferenced origins its translation is
    /// dominated by the lever arm to the world zero; compare poses through
    /// [`local_from_world`] (or `fine.target_from_source`) instead.
    pub target_from_source: Isometry3<f64>,
    /// The last ICP stage (its transform is in local coordinates).
    pub fine: IcpResult,
    /// The RANSAC result (local coordinates), when a coarse stage ran and found one.
    pub coarse: Option<CoarseResult>,
    /// Feature correspondences the coarse stage had.
    pub correspondences: usize,
}

fn translation(o: &[f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(o[0], o[1], o[2]), Default::default())
}

/// World transform → transform between the two clouds' local coordinates.
pub fn local_from_world(
    world: &Isometry3<f64>,
    source_origin: &[f64; 3],
    target_origin: &[f64; 3],
) -> Isometry3<f64> {
    translation(target_origin).inverse() * world * translation(source_origin)
}

/// Local transform → world transform (inverse of [`local_from_world`]).
pub fn world_from_local(
    local: &Isometry3<f64>,
    source_origin: &[f64; 3],
    target_origin: &[f64; 3],
) -> Isometry3<f64> {
    translation(target_origin) * local * translation(source_origin).inverse()
}

fn viewpoint(cloud: &PointCloud, given: Option<[f64; 3]>) -> Option<[f32; 3]> {
    let w = given.or_else(|| cloud.sensor_origins.first().map(|s| s.position))?;
    Some([0, 1, 2].map(|a| (w[a] - cloud.origin[a]) as f32))
}

/// How to prepare `cloud`: `k` neighbours per normal, turned towards the
/// given scanner position (world), else the cloud's first station, if any.
pub(super) fn prepare_params(
    cloud: &PointCloud,
    given: Option<[f64; 3]>,
    k: usize,
) -> PrepareParams {
    PrepareParams {
        normals: NormalParams {
            k_neighbours: k,
            viewpoint: viewpoint(cloud, given),
            ..Default::default()
        },
        ..Default::default()
    }
}

/// The coarse stage: FPFH correspondences on both clouds at `c.voxel_m` and
/// RANSAC on them from `local`, which a RANSAC result replaces; the result and
/// how many correspondences there were.
fn coarse_stage(
    source: &PointCloud,
    target: &PointCloud,
    c: &CoarseStage,
    sp: PrepareParams,
    tp: PrepareParams,
    local: &mut Isometry3<f64>,
) -> (Option<CoarseResult>, usize) {
    let local_in = *local;
    let mut coarse_result = None;
    let (s, t) = rayon::join(
        || {
            PreparedCloud::new(
                &source.points,
                None,
                &PrepareParams {
                    voxel_m: c.voxel_m,
                    ..sp
                },
            )
        },
        || {
            PreparedCloud::new(
                &target.points,
                None,
                &PrepareParams {
                    voxel_m: c.voxel_m,
                    ..tp
                },
            )
        },
    );
    let (fs, ft) = rayon::join(
        || features::fpfh(&s, &c.fpfh),
        || features::fpfh(&t, &c.fpfh),
    );
    let corrs = features::correspondences(&fs, &ft, &c.matching);
    let n_corrs = corrs.len();
    // RANSAC samples in the target frame: move the source by the initial guess first.
    let moved: Vec<[f32; 3]> = s
        .points
        .iter()
        .map(|p| {
            let q = local_in * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            [q.x as f32, q.y as f32, q.z as f32]
        })
        .collect();
    let normals: Vec<[f32; 3]> = s
        .normals
        .iter()
        .map(|n| {
            let v = local_in.rotation * Vector3::new(n[0] as f64, n[1] as f64, n[2] as f64);
            [v.x as f32, v.y as f32, v.z as f32]
        })
        .collect();
    let s_moved = PreparedCloud {
        points: moved,
        normals,
        curvature: s.curvature.clone(),
        tree: s.tree,
        voxel_m: s.voxel_m,
    };
    if let Some(r) = coarse::ransac(&s_moved, &t, &corrs, &c.ransac) {
        *local = r.target_from_source * local_in;
        coarse_result = Some(CoarseResult {
            target_from_source: *local,
            ..r
        });
    }
    (coarse_result, n_corrs)
}

/// Registers `source` onto `target`. Errors only for empty clouds or an empty
/// schedule; a degenerate ICP is reported in `fine.degenerate` with the start pose kept.
pub fn pairwise(
    source: &PointCloud,
    target: &PointCloud,
    params: &PairwiseParams,
) -> Result<PairwiseResult, Error> {
    if source.is_empty() {
        return Err(Error::Empty("source"));
    }
    if target.is_empty() {
        return Err(Error::Empty("target"));
    }
    if params.stages.is_empty() {
        return Err(Error::NoStages);
    }
    let prep = |cloud, vp| prepare_params(cloud, vp, params.normal_neighbours);
    let (sp, tp) = (
        prep(source, params.source_viewpoint),
        prep(target, params.target_viewpoint),
    );
    let mut local = local_from_world(
        &params.initial_target_from_source,
        &source.origin,
        &target.origin,
    );

    let mut coarse_result = None;
    let mut n_corrs = 0;
    if let Some(c) = &params.coarse {
        (coarse_result, n_corrs) = coarse_stage(source, target, c, sp, tp, &mut local);
    }

    let voxels: Vec<f32> = params.stages.iter().map(|s| s.voxel_m).collect();
    let (s_pyr, t_pyr) = rayon::join(
        || Pyramid::build(&source.points, None, &voxels, &sp),
        || Pyramid::build(&target.points, None, &voxels, &tp),
    );
    let fine = icp::align_multiscale(&s_pyr, &t_pyr, &params.stages, &local, &params.icp);
    Ok(PairwiseResult {
        target_from_source: world_from_local(
            &fine.target_from_source,
            &source.origin,
            &target.origin,
        ),
        fine,
        coarse: coarse_result,
        correspondences: n_corrs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::icp::pose_error;
    use crate::fit::icp::tests::{l_shape, transform};
    use nalgebra::UnitQuaternion;

    #[test]
    fn pairwise_handles_origins_and_coarse() {
        let pts = l_shape(20000, 51);
        let truth = Isometry3::from_parts(
            Translation3::new(2.0, -1.0, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 2.0),
        );
        let target = PointCloud::from_points([500_000.0, 5_000_000.0, 100.0], pts.clone());
        // Source local coordinates: truth⁻¹ in world, expressed against another origin.
        let src_origin = [500_010.0, 4_999_990.0, 101.0];
        let world_src: Vec<[f32; 3]> = transform(&l_shape(20000, 52), &truth.inverse());
        let shift = Isometry3::translation(
            target.origin[0] - src_origin[0],
            target.origin[1] - src_origin[1],
            target.origin[2] - src_origin[2],
        );
        let source = PointCloud::from_points(src_origin, transform(&world_src, &shift));
        let truth_world = world_from_local(&truth, &target.origin, &target.origin);
        let params = PairwiseParams {
            stages: vec![
                Stage {
                    voxel_m: 0.1,
                    max_distance_m: 0.4,
                },
                Stage {
                    voxel_m: 0.04,
                    max_distance_m: 0.1,
                },
            ],
            coarse: Some(CoarseStage {
                voxel_m: 0.05,
                fpfh: FpfhParams {
                    radius_m: 0.25,
                    max_neighbours: 100,
                },
                ransac: CoarseParams {
                    inlier_distance_m: 0.08,
                    ..Default::default()
                },
                ..Default::default()
            }),
            source_viewpoint: Some([500_001.0, 5_000_001.0, 105.0]),
            target_viewpoint: Some([500_001.0, 5_000_001.0, 105.0]),
            ..Default::default()
        };
        // Viewpoints above: both see the object from above, signs agree.
        let r = pairwise(&source, &target, &params).unwrap();
        // Compare where the poses put the data, not the world translations: a
        // 0.01° error rotates about the world zero, 5 000 km away.
        let got = local_from_world(&r.target_from_source, &source.origin, &target.origin);
        let want = local_from_world(&truth_world, &source.origin, &target.origin);
        let (deg, m) = pose_error(&got, &want);
        assert!(deg < 0.2 && m < 0.01, "{deg}° {m} m {:?}", r.fine);
    }

    #[test]
    fn pairwise_rejects_empty() {
        let some = PointCloud::from_points([0.0; 3], l_shape(100, 1));
        let empty = PointCloud::default();
        assert_eq!(
            pairwise(&empty, &some, &PairwiseParams::default()),
            Err(Error::Empty("source"))
        );
        assert_eq!(
            pairwise(&some, &empty, &PairwiseParams::default()),
            Err(Error::Empty("target"))
        );
        let tiny = PointCloud::from_points([0.0; 3], vec![[0.0; 3]]);
        let r = pairwise(&tiny, &some, &PairwiseParams::default()).unwrap();
        assert!(r.fine.degenerate);
    }
}
