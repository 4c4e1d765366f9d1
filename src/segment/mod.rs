//! Automatic segmentation: the building out, one region per facility.
//!
//! Steps: [`structure`] finds floor (tilted or stepped), ceiling and walls as
//! large planes; the points left between floor and ceiling are projected onto a
//! fine 2-D grid whose connected components ([`clusters`]) become candidate
//! facilities; parts that occlusion cut apart are merged when they almost touch
//! (`join_gap_m`: closer than any walkway), when their outlines overlap or one
//! stands inside the other, or when the floor between them was never seen; two
//! machines a walkway apart (0.3 m and more) stay two regions; columns (floor-to-ceiling, small footprint) and clutter
//! too small to be a facility are dropped. Each remaining cluster is a
//! [`Region`] as `regions.json` writes it. Pure and deterministic.

pub mod clusters;
mod grids;
mod merging;
mod params;
pub mod planes;
pub mod structure;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::cloud::{Aabb, PointCloud};
use clusters::{cell_boxes, components, floor_seen_between, Grid, Merges};
use merging::{
    cells_inside, centroid, component_hulls, drop_column_cells, inside_convex, join_near,
};
pub use params::SegmentParams;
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
/// At most this share of the floor in a gap seen, and it counts as unseen
/// (a few cells of spilled floor points at the walls' feet).
const MAX_UNSEEN_GAP_FLOOR: f64 = 0.05;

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
                .map(|s| crate::cloud::SensorOrigin {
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
    let started = std::time::Instant::now();
    let lap = |what: &str| {
        tracing::debug!(
            stage = what,
            secs = started.elapsed().as_secs_f64(),
            "segmentation"
        )
    };
    let structure = structure::find_structure(pts, params);
    lap("structure");
    let mut labels = vec![LABEL_STRUCTURE; pts.len()];
    if structure.floor.is_none() || pts.is_empty() {
        return Segmentation {
            structure,
            regions: Vec::new(),
            labels,
            floor_points: Vec::new(),
        };
    }

    // Classify: floor, ceiling, walls are structure; the rest are object points.
    let (mut object, floor_pts) = structure::classify(pts, &structure, params);
    // Stray returns hang in the air above machines and would stretch their boxes.
    let object_pts: Vec<[f32; 3]> = object.iter().map(|&i| pts[i]).collect();
    lap("classified");
    let keep = crate::cloud::filters::has_neighbours(&object_pts, params.stray_radius_m as f32, 2);
    lap("strays");
    let mut strays = 0usize;
    object = object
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
    let columns = drop_column_cells(pts, &mut object, &mut labels, &structure, params);
    tracing::debug!(columns, "column points dropped");
    if object.is_empty() {
        return Segmentation {
            structure,
            regions: Vec::new(),
            labels,
            floor_points: Vec::new(),
        };
    }

    // Footprint grid over the object points.
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for &i in &object {
        for k in 0..2 {
            lo[k] = lo[k].min(pts[i][k] as f64);
            hi[k] = hi[k].max(pts[i][k] as f64);
        }
    }
    let pad = params.merge_gap_m + params.cell_m;
    let (lo, hi) = ([lo[0] - pad, lo[1] - pad], [hi[0] + pad, hi[1] + pad]);
    // Very large scans get a coarser grid rather than an unbounded allocation.
    let area_cells = (hi[0] - lo[0]) * (hi[1] - lo[1]) / (params.cell_m * params.cell_m);
    let cell_m = if area_cells > 64e6 {
        params.cell_m * (area_cells / 64e6).sqrt()
    } else {
        params.cell_m
    };
    let grid = Grid::new(lo, hi, cell_m);
    let mut occupied = vec![false; grid.nx * grid.ny];
    let cell_of: Vec<usize> = object
        .par_iter()
        .map(|&i| grid.index(pts[i][0] as f64, pts[i][1] as f64).unwrap_or(0))
        .collect();
    for &c in &cell_of {
        occupied[c] = true;
    }
    // Floor seen: cells with floor points, dilated to the floor's point spacing.
    // (Cells holding floor points first, then one dilation of those cells:
    // the same cells as dilating around every floor point, far fewer writes.)
    let mut has_floor = vec![false; occupied.len()];
    for &i in &floor_pts {
        if let Some(c) = grid.index(pts[i][0] as f64, pts[i][1] as f64) {
            has_floor[c] = true;
        }
    }
    let mut floor_seen = vec![false; occupied.len()];
    let spread = 2i64;
    for (c, _) in has_floor.iter().enumerate().filter(|(_, &f)| f) {
        let (ci, cj) = ((c % grid.nx) as i64, (c / grid.nx) as i64);
        for dj in -spread..=spread {
            for di in -spread..=spread {
                let (a, b) = (ci + di, cj + dj);
                if a >= 0 && b >= 0 && a < grid.nx as i64 && b < grid.ny as i64 {
                    floor_seen[b as usize * grid.nx + a as usize] = true;
                }
            }
        }
    }
    lap("columns and grid");
    let (cell_label, count) = components(&occupied, &grid);
    let boxes = cell_boxes(&cell_label, count, &grid);

    // Merge parts of one machine that a shadow separated.
    let reach = (params.merge_gap_m / cell_m).ceil() as usize;
    let mut merges = Merges::new(count);
    for a in 1..=count {
        for b in a + 1..=count {
            let (Some(ba), Some(bb)) = (boxes[a as usize], boxes[b as usize]) else {
                continue;
            };
            if ba.gap_cells(&bb) > reach {
                continue;
            }
            let seen = floor_seen_between(a, b, &boxes, &cell_label, &floor_seen, &grid, reach);
            if seen < params.merge_max_floor_seen {
                merges.union(a, b);
            }
        }
    }
    // Sides of one machine taller than every scanner: facing each other across
    // floor that no station saw (module doc of `floor_seen_in_gap`).
    let wide = (params.merge_unseen_gap_m / cell_m).ceil() as usize;
    for a in 1..=count {
        for b in a + 1..=count {
            let (Some(ba), Some(bb)) = (boxes[a as usize], boxes[b as usize]) else {
                continue;
            };
            if ba.gap_cells(&bb) <= reach || ba.gap_cells(&bb) > wide {
                continue;
            }
            let seen = clusters::floor_seen_in_gap(ba, bb, &cell_label, &floor_seen, &grid);
            if seen.is_some_and(|s| s < MAX_UNSEEN_GAP_FLOOR) {
                merges.union(a, b);
            }
        }
    }

    // Components almost touching are one machine (occlusion or thin parts cut it).
    join_near(&cell_label, &grid, params.join_gap_m / cell_m, &mut merges);

    // A component standing inside another's outline is part of it (a robot inside
    // its fence, a tool on a bench whose legs are separate components), and so is
    // one whose outline largely overlaps another's.
    let hulls: Vec<Vec<[f64; 2]>> = component_hulls(&cell_label, count, &grid);
    let hull_cells: Vec<usize> = (0..=count as usize)
        .map(|a| match boxes[a] {
            Some(b) if hulls[a].len() >= 3 => cells_inside(&grid, b, &[&hulls[a]]),
            _ => 0,
        })
        .collect();
    for a in 1..=count as usize {
        for b in 1..=count as usize {
            if a == b || hulls[a].len() < 3 {
                continue;
            }
            let Some(cb) = centroid(&hulls[b]) else {
                continue;
            };
            if inside_convex(&hulls[a], cb) {
                merges.union(a as u32, b as u32);
                continue;
            }
            let (Some(ba), Some(bb)) = (boxes[a], boxes[b]) else {
                continue;
            };
            if b < a || hulls[b].len() < 3 || ba.gap_cells(&bb) > 0 {
                continue;
            }
            let both = clusters::CellBox {
                i0: ba.i0.max(bb.i0),
                j0: ba.j0.max(bb.j0),
                i1: ba.i1.min(bb.i1),
                j1: ba.j1.min(bb.j1),
            };
            if both.i0 > both.i1 || both.j0 > both.j1 {
                continue;
            }
            let overlap = cells_inside(&grid, both, &[&hulls[a], &hulls[b]]);
            let smaller = hull_cells[a].min(hull_cells[b]).max(1);
            if overlap as f64 >= params.merge_hull_overlap * smaller as f64 {
                merges.union(a as u32, b as u32);
            }
        }
    }

    lap("merges");
    // Gather clusters.
    #[derive(Clone)]
    struct Acc {
        min: [f64; 3],
        max: [f64; 3],
        points: Vec<usize>,
    }
    let mut acc: Vec<Option<Acc>> = vec![None; count as usize + 1];
    for (k, &i) in object.iter().enumerate() {
        let root = merges.find(cell_label[cell_of[k]]);
        let w = cloud.world(i);
        let a = acc[root as usize].get_or_insert(Acc {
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
    let mut clusters: Vec<Acc> = acc.into_iter().flatten().collect();
    clusters.sort_by(|a, b| {
        a.min[0]
            .total_cmp(&b.min[0])
            .then(a.min[1].total_cmp(&b.min[1]))
    });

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
    lap("regions");
    Segmentation {
        structure,
        regions,
        labels,
        floor_points: floor_pts,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Points on the visible faces of an axis-aligned box (no bottom).
    fn box_points(rng: &mut Rng, min: [f64; 3], max: [f64; 3], n: usize, out: &mut Vec<[f32; 3]>) {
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

    fn hall(rng: &mut Rng, floor_tilt: f64) -> Vec<[f32; 3]> {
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
