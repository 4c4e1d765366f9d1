//! Registration of segmented clusters, each on its own points and the floor
//! under it, as [`super::pipeline::register_segmented`] and tracking run it.

use std::time::Instant;

use rayon::prelude::*;

use super::attempts::register_one;
use super::outcome::{empty_outcome, RegionAt, RegionInput, RegionOutcome};
use super::params::RegisterParams;
use super::region::{prepare_cluster, RegionParams};
use crate::fit::bank::ModelBank;
use crate::fit::icp::Dof;
use scan2twin_geom::cloud::range_images::RangeImages;
use scan2twin_geom::cloud::{Aabb, PointCloud};

/// Per segmented region (in order), the indices of its points.
pub fn cluster_members(seg: &crate::segment::Segmentation) -> Vec<Vec<usize>> {
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); seg.regions.len()];
    for (i, &l) in seg.labels.iter().enumerate() {
        if l != crate::segment::LABEL_STRUCTURE && l != crate::segment::LABEL_CLUTTER {
            if let Some(m) = members.get_mut(l as usize - 1) {
                m.push(i);
            }
        }
    }
    members
}

/// Clusters to register on their own points: per region, its box and the
/// indices of its points in the cloud, and the cloud's floor points (those
/// under each box join it, so the floor is found).
#[derive(Debug, Clone, Copy)]
pub struct Clusters<'a> {
    pub regions: &'a [RegionInput],
    pub members: &'a [Vec<usize>],
    pub floor_points: &'a [usize],
}

/// Registers each cluster on its own points and the floor under it, every
/// part of it kept ([`crate::register::region::prepare_cluster`]), with the
/// models `also` tried on every one (as [`register_regions_with`]).
pub fn register_clusters(
    cloud: &PointCloud,
    images: Option<&RangeImages>,
    clusters: &Clusters<'_>,
    bank: &ModelBank,
    params: &RegisterParams,
    also: &[usize],
) -> Vec<RegionOutcome> {
    let region_params = RegionParams {
        remove_floor: params.region.remove_floor && params.dof == Dof::Four,
        ..params.region
    };
    clusters
        .regions
        .par_iter()
        .zip(clusters.members.par_iter())
        .enumerate()
        .map(|(index, (r, own))| {
            let started = Instant::now();
            let local = Aabb {
                min: sub(r.bounds.min, cloud.origin),
                max: sub(r.bounds.max, cloud.origin),
            };
            let mut idx: Vec<usize> = clusters
                .floor_points
                .iter()
                .copied()
                .filter(|&i| local.contains(cloud.points[i].map(f64::from)))
                .collect();
            idx.extend_from_slice(own);
            let sub_cloud = PointCloud {
                origin: cloud.origin,
                points: idx.iter().map(|&i| cloud.points[i]).collect(),
                sensor_origins: cloud.sensor_origins.clone(),
                ..Default::default()
            };
            let floor_points = idx.len() - own.len();
            let mut out = match prepare_cluster(&sub_cloud, &r.bounds, &region_params, floor_points)
            {
                Some(rc) => {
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

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
