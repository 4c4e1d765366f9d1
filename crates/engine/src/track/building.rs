//! A new object where the last scan saw the building: the site map's walls,
//! columns and unmodelled fixtures seen again, not an arrival.
//!
//! A drifting AGV map bends a wall a few centimetres off the plane that
//! segmentation removes as structure; what is left of it is a cluster no
//! library model explains, and would become a new dummy. The last layout's
//! site map ([`SiteMap`]) knows that the building stood there. A new dummy
//! whose points — those in the map's height band, outside every previous
//! facility's box — lie mostly in cells the map saw occupied (or next to one:
//! the drift) is the building seen again. An object arriving on free floor
//! has almost none of its points there, one against a wall only its back.

use std::collections::HashMap;

use super::boxes::PlacedBox;
use super::crop::CropIndex;
use super::shapes::box_of;
use crate::register::bank::ModelBank;
use scan2twin_geom::cloud::{Aabb, PointCloud};
use scan2twin_geom::layout::site_map::Z_STEP_M;
use scan2twin_geom::layout::{Layout, SiteMap};

/// The cells of the last site map outside the last layout's facilities.
pub(super) struct Building {
    origin_m: [f64; 2],
    cell_m: f64,
    floor_z_m: f64,
    /// Per occupied cell, the height ranges above the floor it saw (m).
    cells: HashMap<[i32; 2], Vec<[f64; 2]>>,
    /// The previous facilities' boxes (their points are not the building's).
    facilities: Vec<PlacedBox>,
    /// The map's height band: lowest and highest mark over all cells (m).
    band_m: [f64; 2],
}

impl Building {
    /// `None` without a site map, with one that does not decode, or with a
    /// levelled one (its cells are not of the site frame's plan).
    pub fn of(previous: &Layout, bank: &ModelBank, grow_m: f64) -> Option<Self> {
        let map: &SiteMap = previous.site_map.as_ref()?;
        if map.floor_normal.is_some() {
            return None;
        }
        let decoded = map.decode().ok()?;
        let mut cells: HashMap<[i32; 2], Vec<[f64; 2]>> = HashMap::new();
        let mut band_m = [f64::INFINITY, f64::NEG_INFINITY];
        for c in &decoded {
            let z = [0, 1].map(|k| c.z_steps[k] as f64 * Z_STEP_M);
            band_m = [band_m[0].min(z[0]), band_m[1].max(z[1])];
            cells
                .entry([c.index[0] as i32, c.index[1] as i32])
                .or_default()
                .push(z);
        }
        let facilities = previous
            .placements
            .iter()
            .filter_map(|p| box_of(p, bank).map(|e| PlacedBox::new(&e, &p.pose(), grow_m)))
            .collect();
        Some(Building {
            origin_m: map.origin_m,
            cell_m: map.cell_m,
            floor_z_m: map.floor_z_m,
            cells,
            facilities,
            band_m,
        })
    }

    /// The share of the points in `bounds` (those in the band, outside the
    /// previous facilities) that lie where the map saw the building, within
    /// one cell and `slack_m` of height; `None` when fewer than `min_points`
    /// are left to judge.
    pub fn share_in(
        &self,
        cloud: &PointCloud,
        index: &CropIndex,
        bounds: &Aabb,
        slack_m: f64,
        min_points: usize,
    ) -> Option<f64> {
        let (mut judged, mut seen) = (0usize, 0usize);
        for i in index.indices(cloud, bounds) {
            let p = cloud.points[i];
            let world: [f64; 3] = std::array::from_fn(|k| cloud.origin[k] + p[k] as f64);
            let h = world[2] - self.floor_z_m;
            if h < self.band_m[0] || h > self.band_m[1] {
                continue;
            }
            if self.facilities.iter().any(|b| b.contains(world)) {
                continue;
            }
            judged += 1;
            seen += usize::from(self.saw(world, h, slack_m));
        }
        (judged >= min_points.max(1)).then(|| seen as f64 / judged as f64)
    }

    /// Whether the map saw something at plan point `world` (or in a cell
    /// next to it) at height `h` above the floor, within `slack_m`.
    fn saw(&self, world: [f64; 3], h: f64, slack_m: f64) -> bool {
        let at = [0, 1].map(|k| ((world[k] - self.origin_m[k]) / self.cell_m).floor() as i32);
        (-1..=1).any(|dx| {
            (-1..=1).any(|dy| {
                self.cells
                    .get(&[at[0] + dx, at[1] + dy])
                    .is_some_and(|ranges| {
                        ranges
                            .iter()
                            .any(|r| h >= r[0] - slack_m && h <= r[1] + slack_m)
                    })
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::align::{site_map_of, MapParams};
    use crate::track::tests::cube_bank;

    /// Points every 2 cm on the plane x = `x_m`, y in 0..6, z in 0..3, and a floor.
    fn hall_with_wall(x_m: f64) -> Vec<[f32; 3]> {
        let mut points = Vec::new();
        for i in 0..300 {
            for j in 0..150 {
                points.push([x_m as f32, i as f32 * 0.02, j as f32 * 0.02]);
            }
        }
        for i in 0..200 {
            for j in 0..300 {
                points.push([i as f32 * 0.03, j as f32 * 0.02, 0.0]);
            }
        }
        points
    }

    /// A cloud of world points kept about an origin off the world's, as read clouds are.
    fn cloud_of(world: Vec<[f32; 3]>) -> PointCloud {
        let o = [3.0f32, 3.0, 1.5];
        let local = world
            .iter()
            .map(|p| [p[0] - o[0], p[1] - o[1], p[2] - o[2]])
            .collect();
        PointCloud::from_points(o.map(f64::from), local)
    }

    fn share(building: &Building, cloud: &PointCloud, min: [f64; 3], max: [f64; 3]) -> Option<f64> {
        let index = CropIndex::build(cloud, 0.5);
        building.share_in(cloud, &index, &Aabb { min, max }, 0.15, 50)
    }

    #[test]
    fn a_wall_seen_again_off_by_a_drift_is_the_building_a_new_box_is_not() {
        let first = cloud_of(hall_with_wall(0.0));
        let previous = Layout {
            site_map: site_map_of(&first, None, &MapParams::default()),
            ..Layout::default()
        };
        let building = Building::of(&previous, &cube_bank(), 0.15).expect("a map");
        // The same wall 4 cm off (a bent map), and a 1 m box on free floor.
        let mut points = hall_with_wall(0.04);
        for i in 0..50 {
            for j in 0..50 {
                points.push([3.0 + i as f32 * 0.02, 3.0, j as f32 * 0.02]);
            }
        }
        let rescan = cloud_of(points);
        let wall = share(&building, &rescan, [-0.2, 0.0, -0.1], [0.3, 6.0, 3.0]).expect("judged");
        assert!(wall > 0.95, "the wall: {wall}");
        let arrival = share(&building, &rescan, [2.9, 2.9, -0.1], [4.1, 3.1, 1.1]).expect("judged");
        assert!(arrival < 0.05, "the new box: {arrival}");
        assert_eq!(
            share(&building, &rescan, [9.0, 9.0, 0.0], [9.5, 9.5, 1.0]),
            None
        );
    }
}
