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

use std::time::Instant;

use rayon::prelude::*;

use super::attempts::register_one;
pub use super::clusters::{cluster_members, register_clusters, Clusters};
use super::fragments::join_dummy_fragments;
use super::outcome::RegionAt;
pub use super::outcome::{empty_outcome, CandidateFit, RegionInput, RegionOutcome, StageSecs};
pub use super::params::{LooseParams, RegisterParams};
use super::region::{prepare_region, RegionParams};
use crate::fit::bank::ModelBank;
use crate::fit::icp::Dof;
use scan2twin_geom::cloud::range_images::{self, RangeImages};
use scan2twin_geom::cloud::PointCloud;

/// Registers every region against the bank's models.
pub fn register_regions(
    cloud: &PointCloud,
    regions: &[RegionInput],
    bank: &ModelBank,
    params: &RegisterParams,
) -> Vec<RegionOutcome> {
    let images = RangeImages::build(cloud, range_images::DEFAULT_BIN_DEG);
    let params = params.for_scan(cloud);
    register_regions_with(cloud, images.as_ref(), regions, bank, &params, &[])
}

/// [`register_regions`], with the models `also` (bank indices) tried on every
/// region whatever the size preselection says: tracking passes the models of
/// the facilities it lost, so a machine seen partly, or beside clutter that
/// grew its cluster, is still tried with its own model. `images` are the
/// scan's range images ([`RangeImages::build`] of `cloud`), when it has stations.
pub fn register_regions_with(
    cloud: &PointCloud,
    images: Option<&RangeImages>,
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
                    tracing::debug!(region = %r.id, points = rc.points.len(), secs = started.elapsed().as_secs_f64(), "region cropped");
                    let at = RegionAt {
                        bounds: &r.bounds,
                        cloud_origin: cloud.origin,
                        index: index as u64,
                        images,
                        models: None,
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

/// Registers the regions of an automatic segmentation, each on its own points
/// (and the floor around it) only: a turned neighbour or a column whose points
/// fall inside a region's box cannot join the machine.
pub fn register_segmented(
    cloud: &PointCloud,
    seg: &crate::segment::Segmentation,
    bank: &ModelBank,
    params: &RegisterParams,
) -> Vec<RegionOutcome> {
    let params = &params.for_scan(cloud);
    let regions: Vec<RegionInput> = seg
        .regions
        .iter()
        .map(|r| RegionInput {
            id: r.id.clone(),
            bounds: r.aabb(),
        })
        .collect();
    let members = cluster_members(seg);
    let images = RangeImages::build(cloud, range_images::DEFAULT_BIN_DEG);
    let clusters = Clusters {
        regions: &regions,
        members: &members,
        floor_points: &seg.floor_points,
    };
    let mut outcomes = register_clusters(cloud, images.as_ref(), &clusters, bank, params, &[]);
    join_dummy_fragments(
        cloud,
        images.as_ref(),
        &clusters,
        &mut outcomes,
        bank,
        params,
    );
    outcomes
}
