//! Automatic segmentation: the building out, one region per facility.
//!
//! Steps: [`structure`] finds floor (tilted or stepped), ceiling and walls as
//! large planes; the points left between floor and ceiling are projected onto a
//! fine 2-D grid whose connected components ([`clusters`]) become candidate
//! facilities; parts that occlusion cut apart are merged when they almost touch
//! (`join_gap_m`: closer than any walkway), when their outlines overlap or one
//! stands inside the other, or when the floor between them was never seen; two
//! machines a walkway apart (0.3 m and more) stay two regions; columns (floor-to-ceiling, small footprint) and clutter
//! too small to be a facility are dropped, and so is [`pipework`]: what runs
//! overhead and the pipes rising into it from the units. Each remaining cluster is a
//! [`Region`] as `regions.json` writes it. Pure and deterministic.

pub mod clusters;
mod footprint;
mod grids;
mod joining;
mod merging;
mod params;
mod pipework;
#[cfg(test)]
mod pipework_tests;
pub mod planes;
pub mod structure;
mod wall_extent;

use serde::{Deserialize, Serialize};

use clusters::Merges;
use footprint::Footprint;
use merging::drop_column_cells;
pub use params::SegmentParams;
use scan2twin_geom::cloud::{Aabb, PointCloud};
pub use structure::Structure;

/// A region around one facility: two opposite corners in world coordinates, metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Region {
    pub id: String,
    pub min: [f64; 3],
    pub max: [f64; 3],
    /// Points of the cluster (not part of regions.json's contract; informational).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub points: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl Region {
    pub fn aabb(&self) -> Aabb {
        Aabb::from_corners(self.min, self.max)
    }
}

/// The `regions.json` file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct RegionsFile {
    pub regions: Vec<Region>,
}

/// Per-point outcome of the segmentation.
pub const LABEL_STRUCTURE: u32 = 0;
pub const LABEL_CLUTTER: u32 = u32::MAX;

/// What segmentation found.
#[derive(Debug, Clone)]
pub struct Segmentation {
    pub structure: Structure,
    pub regions: Vec<Region>,
    /// Per point: `LABEL_STRUCTURE`, `LABEL_CLUTTER`, or the 1-based region index.
    pub labels: Vec<u32>,
    /// Indices of the points found to be floor (also labelled `LABEL_STRUCTURE`).
    pub floor_points: Vec<usize>,
}

impl Segmentation {
    /// The scan with the building taken out: the regions' points plus the floor
    /// (registration finds the floor height under each machine from it). Used to
    /// register automatic regions, so a wall or column inside a region's box does
    /// not join the machine. Sensor origins are kept (positions only).
    pub fn object_cloud(&self, cloud: &PointCloud) -> PointCloud {
        let mut keep: Vec<usize> = (0..cloud.len())
            .filter(|&i| self.labels[i] != LABEL_STRUCTURE && self.labels[i] != LABEL_CLUTTER)
            .collect();
        keep.extend_from_slice(&self.floor_points);
        keep.sort_unstable();
        let pick = |v: &Option<Vec<_>>| {
            v.as_ref()
                .map(|v: &Vec<_>| keep.iter().map(|&i| v[i]).collect())
        };
        let n = keep.len();
        PointCloud {
            origin: cloud.origin,
            points: keep.iter().map(|&i| cloud.points[i]).collect(),
            normals: pick(&cloud.normals),
            colors: cloud
                .colors
                .as_ref()
                .map(|v| keep.iter().map(|&i| v[i]).collect()),
            intensity: cloud
                .intensity
                .as_ref()
                .map(|v| keep.iter().map(|&i| v[i]).collect()),
            sensor_origins: cloud
                .sensor_origins
                .iter()
                .map(|s| scan2twin_geom::cloud::SensorOrigin {
                    points: 0..n,
                    ..s.clone()
                })
                .collect(),
        }
    }
}

/// Segments a scan into the building and one region per facility.
pub fn segment(cloud: &PointCloud, params: &SegmentParams) -> Segmentation {
    let pts = &cloud.points;
    let laps = Laps::start();
    let structure = structure::find_structure(pts, params);
    laps.lap("structure");
    let mut labels = vec![LABEL_STRUCTURE; pts.len()];
    if structure.floor.is_none() || pts.is_empty() {
        return Segmentation::building_only(structure, labels);
    }
    // Classify: floor, ceiling, walls are structure; the rest are object points.
    let (object, floor_pts) = structure::classify(pts, &structure, params);
    let mut object = drop_strays(pts, object, &mut labels, params, &laps);
    let columns = drop_column_cells(pts, &mut object, &mut labels, &structure, params);
    tracing::debug!(columns, "column points dropped");
    let pipework = pipework::drop_pipework(pts, &mut object, &mut labels, &structure, params);
    tracing::debug!(pipework, "pipework points dropped");
    if object.is_empty() {
        return Segmentation::building_only(structure, labels);
    }
    let footprint = Footprint::new(pts, &object, &floor_pts, params, &laps);
    // Merge parts of one machine that a shadow (or its own height) separated.
    let mut merges = joining::join_parts(&footprint, params);
    laps.lap("merges");
    let clusters = gather_clusters(cloud, &object, &footprint, &mut merges);
    let regions = regions_of(clusters, cloud, &structure, params, &mut labels);
    laps.lap("regions");
    Segmentation {
        structure,
        regions,
        labels,
        floor_points: floor_pts,
    }
}

/// Seconds since the segmentation started, logged per stage.
struct Laps {
    started: std::time::Instant,
}

impl Laps {
    fn start() -> Laps {
        Laps {
            started: std::time::Instant::now(),
        }
    }

    fn lap(&self, what: &str) {
        tracing::debug!(
            stage = what,
            secs = self.started.elapsed().as_secs_f64(),
            "segmentation"
        )
    }
}

impl Segmentation {
    /// The building alone: no regions, every point labelled as given.
    fn building_only(structure: Structure, labels: Vec<u32>) -> Segmentation {
        Segmentation {
            structure,
            regions: Vec::new(),
            labels,
            floor_points: Vec::new(),
        }
    }
}

/// `object` without its stray returns (labelled clutter): they hang in the air
/// above machines and would stretch their boxes.
fn drop_strays(
    pts: &[[f32; 3]],
    object: Vec<usize>,
    labels: &mut [u32],
    params: &SegmentParams,
    laps: &Laps,
) -> Vec<usize> {
    let object_pts: Vec<[f32; 3]> = object.iter().map(|&i| pts[i]).collect();
    laps.lap("classified");
    let keep = scan2twin_geom::cloud::filters::has_neighbours(
        &object_pts,
        params.stray_radius_m as f32,
        params.stray_min_neighbours,
    );
    laps.lap("strays");
    let mut strays = 0usize;
    let object = object
        .into_iter()
        .zip(keep)
        .filter_map(|(i, k)| {
            if !k {
                labels[i] = LABEL_CLUTTER;
                strays += 1;
            }
            k.then_some(i)
        })
        .collect();
    tracing::debug!(strays, "stray points dropped");
    object
}

/// The points of one machine (merged components) and their world bounds.
#[derive(Clone)]
struct Cluster {
    min: [f64; 3],
    max: [f64; 3],
    points: Vec<usize>,
}

/// The object points gathered by merged component, ordered by their lowest x, then y.
fn gather_clusters(
    cloud: &PointCloud,
    object: &[usize],
    fp: &Footprint,
    merges: &mut Merges,
) -> Vec<Cluster> {
    let mut acc: Vec<Option<Cluster>> = vec![None; fp.count as usize + 1];
    for (k, &i) in object.iter().enumerate() {
        let root = merges.find(fp.cell_label[fp.cell_of[k]]);
        let w = cloud.world(i);
        let a = acc[root as usize].get_or_insert(Cluster {
            min: w,
            max: w,
            points: Vec::new(),
        });
        for d in 0..3 {
            a.min[d] = a.min[d].min(w[d]);
            a.max[d] = a.max[d].max(w[d]);
        }
        a.points.push(i);
    }
    let mut clusters: Vec<Cluster> = acc.into_iter().flatten().collect();
    clusters.sort_by(|a, b| {
        a.min[0]
            .total_cmp(&b.min[0])
            .then(a.min[1].total_cmp(&b.min[1]))
    });
    clusters
}

/// The clusters that are facilities, as regions (their points labelled with the
/// 1-based region index); columns are left structure, clutter is labelled so.
fn regions_of(
    clusters: Vec<Cluster>,
    cloud: &PointCloud,
    structure: &Structure,
    params: &SegmentParams,
    labels: &mut [u32],
) -> Vec<Region> {
    let mut regions = Vec::new();
    let margin = params.region_margin_m.max(0.0);
    for c in clusters {
        let local_center = [
            (c.min[0] + c.max[0]) / 2.0 - cloud.origin[0],
            (c.min[1] + c.max[1]) / 2.0 - cloud.origin[1],
        ];
        let floor_z = structure.floor_z(local_center[0], local_center[1]) + cloud.origin[2];
        let ceiling_z = structure.ceiling_z(local_center[0], local_center[1]) + cloud.origin[2];
        let height = c.max[2] - floor_z;
        let area = (c.max[0] - c.min[0]) * (c.max[1] - c.min[1]);
        let room = ceiling_z - floor_z;
        let is_column = room.is_finite()
            && height >= params.column_height_share * room
            && area <= params.max_column_area_m2;
        let is_clutter = c.points.len() < params.min_points
            || height < params.min_height_m
            || area < params.min_footprint_m2;
        if is_column {
            continue;
        }
        if is_clutter {
            for &i in &c.points {
                labels[i] = LABEL_CLUTTER;
            }
            continue;
        }
        let index = regions.len() as u32 + 1;
        for &i in &c.points {
            labels[i] = index;
        }
        regions.push(Region {
            id: format!("R{index}"),
            min: [c.min[0] - margin, c.min[1] - margin, floor_z.min(c.min[2])],
            max: [c.max[0] + margin, c.max[1] + margin, c.max[2] + margin],
            points: c.points.len(),
        });
    }
    regions
}

#[cfg(test)]
mod tests {
    use super::*;
    use scan2twin_geom::rng::Rng;

    /// Points on the visible faces of an axis-aligned box (no bottom).
    pub(super) fn box_points(
        rng: &mut Rng,
        min: [f64; 3],
        max: [f64; 3],
        n: usize,
        out: &mut Vec<[f32; 3]>,
    ) {
        for _ in 0..n {
            let u = rng.uniform();
            let (a, b) = (rng.uniform(), rng.uniform());
            let lerp = |k: usize, t: f64| min[k] + t * (max[k] - min[k]);
            let p = match (u * 5.0) as usize {
                0 => [lerp(0, a), lerp(1, b), max[2]],
                1 => [min[0], lerp(1, a), lerp(2, b)],
                2 => [max[0], lerp(1, a), lerp(2, b)],
                3 => [lerp(0, a), min[1], lerp(2, b)],
                _ => [lerp(0, a), max[1], lerp(2, b)],
            };
            out.push([
                p[0] as f32,
                p[1] as f32,
                (p[2] + 0.002 * rng.gaussian()) as f32,
            ]);
        }
    }

    pub(super) fn hall(rng: &mut Rng, floor_tilt: f64) -> Vec<[f32; 3]> {
        let mut pts = Vec::new();
        for _ in 0..60_000 {
            let (x, y) = (rng.range(0.0, 20.0), rng.range(0.0, 12.0));
            pts.push([
                x as f32,
                y as f32,
                (floor_tilt * x + 0.002 * rng.gaussian()) as f32,
            ]);
            pts.push([x as f32, y as f32, (6.0 + 0.002 * rng.gaussian()) as f32]);
        }
        for _ in 0..20_000 {
            let (t, z) = (rng.uniform(), rng.range(0.0, 6.0));
            pts.push([(20.0 * t) as f32, 0.0, z as f32]);
            pts.push([(20.0 * t) as f32, 12.0, z as f32]);
            pts.push([0.0, (12.0 * t) as f32, z as f32]);
            pts.push([20.0, (12.0 * t) as f32, z as f32]);
        }
        pts
    }

    #[test]
    fn finds_each_machine_once_and_drops_building_and_columns() {
        let mut rng = Rng::new(5);
        for tilt in [0.0, 0.005] {
            let mut pts = hall(&mut rng, tilt);
            let machines = [
                ([2.0, 2.0, 0.0], [4.0, 3.5, 1.5]),
                ([4.3, 2.0, 0.0], [6.0, 3.0, 2.0]),
                ([10.0, 6.0, 0.0], [13.0, 7.0, 2.5]),
            ];
            for (min, max) in machines {
                let lift = tilt * min[0];
                box_points(
                    &mut rng,
                    [min[0], min[1], lift],
                    [max[0], max[1], max[2] + lift],
                    20_000,
                    &mut pts,
                );
            }
            box_points(
                &mut rng,
                [16.0, 8.0, 0.0],
                [16.4, 8.4, 6.0],
                5_000,
                &mut pts,
            ); // a column
            let cloud = PointCloud::from_points([0.0; 3], pts);
            let seg = segment(&cloud, &SegmentParams::default());
            assert!(seg.structure.ceiling.is_some());
            assert!(
                seg.structure.walls.len() >= 4,
                "walls: {}",
                seg.structure.walls.len()
            );
            assert_eq!(seg.regions.len(), 3, "tilt {tilt}: {:?}", seg.regions);
            for ((min, max), r) in machines.iter().zip(&seg.regions) {
                assert!(
                    (r.min[0] + 0.1 - min[0]).abs() < 0.05
                        && (r.max[1] - 0.1 - max[1]).abs() < 0.05,
                    "{r:?}"
                );
            }
        }
    }

    #[test]
    fn empty_cloud_gives_no_regions() {
        let seg = segment(&PointCloud::default(), &SegmentParams::default());
        assert!(seg.regions.is_empty());
    }
}
