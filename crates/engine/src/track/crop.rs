//! Fast box crops of a large scan: a 2-D grid of point indices built once per scan.
//!
//! Tracking crops one box per known facility; scanning all of a 10-million-point
//! cloud for each of 50 facilities would cost more than the ICP itself. The grid
//! sorts the point indices by cell once (a counting sort), so a crop only visits
//! the cells its box touches.

use rayon::prelude::*;

use scan2twin_geom::cloud::{Aabb, PointCloud};

/// Point indices of a cloud, grouped by a square cell of the xy plane (cloud-local).
#[derive(Debug, Clone)]
pub struct CropIndex {
    min: [f64; 2],
    cell_m: f64,
    nx: usize,
    ny: usize,
    /// `order[starts[c]..starts[c + 1]]` are the points of cell `c`.
    starts: Vec<u32>,
    order: Vec<u32>,
}

impl CropIndex {
    /// Indexes `cloud` with cells of `cell_m` (1 m suits machine-sized boxes).
    pub fn build(cloud: &PointCloud, cell_m: f64) -> CropIndex {
        let cell_m = if cell_m.is_finite() && cell_m > 0.0 {
            cell_m
        } else {
            1.0
        };
        let (mut lo, mut hi) = cloud
            .points
            .par_chunks(1 << 16)
            .map(|chunk| {
                let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
                for p in chunk {
                    for k in 0..2 {
                        lo[k] = lo[k].min(p[k]);
                        hi[k] = hi[k].max(p[k]);
                    }
                }
                (lo.map(f64::from), hi.map(f64::from))
            })
            .reduce(
                || ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
                |a, b| {
                    (
                        [a.0[0].min(b.0[0]), a.0[1].min(b.0[1])],
                        [a.1[0].max(b.1[0]), a.1[1].max(b.1[1])],
                    )
                },
            );
        if cloud.points.is_empty() {
            lo = [0.0; 2];
            hi = [0.0; 2];
        }
        let nx = (((hi[0] - lo[0]) / cell_m).floor() as usize + 1).min(1 << 14);
        let ny = (((hi[1] - lo[1]) / cell_m).floor() as usize + 1).min(1 << 14);
        let cell_of = |p: &[f32; 3]| -> usize {
            let i = (((p[0] as f64 - lo[0]) / cell_m) as usize).min(nx - 1);
            let j = (((p[1] as f64 - lo[1]) / cell_m) as usize).min(ny - 1);
            j * nx + i
        };
        let cells: Vec<u32> = cloud.points.par_iter().map(|p| cell_of(p) as u32).collect();
        let mut starts = vec![0u32; nx * ny + 1];
        for &c in &cells {
            starts[c as usize + 1] += 1;
        }
        for c in 0..nx * ny {
            starts[c + 1] += starts[c];
        }
        let mut fill = starts.clone();
        let mut order = vec![0u32; cells.len()];
        for (i, &c) in cells.iter().enumerate() {
            let slot = &mut fill[c as usize];
            order[*slot as usize] = i as u32;
            *slot += 1;
        }
        CropIndex {
            min: lo,
            cell_m,
            nx,
            ny,
            starts,
            order,
        }
    }

    /// Indices of the points inside `world_box`, in ascending order.
    pub fn indices(&self, cloud: &PointCloud, world_box: &Aabb) -> Vec<usize> {
        let lo: [f64; 3] = std::array::from_fn(|k| world_box.min[k] - cloud.origin[k]);
        let hi: [f64; 3] = std::array::from_fn(|k| world_box.max[k] - cloud.origin[k]);
        let cell = |v: f64, k: usize, n: usize| -> usize {
            (((v - self.min[k]) / self.cell_m).floor().max(0.0) as usize).min(n - 1)
        };
        if hi[0] < self.min[0] || hi[1] < self.min[1] {
            return Vec::new();
        }
        let (i0, i1) = (cell(lo[0], 0, self.nx), cell(hi[0], 0, self.nx));
        let (j0, j1) = (cell(lo[1], 1, self.ny), cell(hi[1], 1, self.ny));
        let (lo32, hi32) = (lo.map(|v| v as f32), hi.map(|v| v as f32));
        let mut out = Vec::new();
        for j in j0..=j1 {
            for i in i0..=i1 {
                let c = j * self.nx + i;
                for &k in &self.order[self.starts[c] as usize..self.starts[c + 1] as usize] {
                    let p = cloud.points[k as usize];
                    if (0..3).all(|a| p[a] >= lo32[a] && p[a] <= hi32[a]) {
                        out.push(k as usize);
                    }
                }
            }
        }
        out.sort_unstable();
        out
    }

    /// The points inside `world_box` as a small cloud with the same origin and
    /// the same scanner stations (their index ranges cleared: they no longer apply).
    pub fn crop(&self, cloud: &PointCloud, world_box: &Aabb) -> PointCloud {
        let points = self
            .indices(cloud, world_box)
            .into_iter()
            .map(|i| cloud.points[i])
            .collect();
        PointCloud {
            origin: cloud.origin,
            points,
            sensor_origins: cloud
                .sensor_origins
                .iter()
                .map(|s| scan2twin_geom::cloud::SensorOrigin {
                    points: 0..0,
                    ..s.clone()
                })
                .collect(),
            ..Default::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_matches_a_full_scan_of_the_cloud() {
        let mut rng = scan2twin_geom::rng::Rng::new(3);
        let pts: Vec<[f32; 3]> = (0..20_000)
            .map(|_| {
                [
                    rng.range(-5.0, 15.0) as f32,
                    rng.range(0.0, 9.0) as f32,
                    rng.range(0.0, 3.0) as f32,
                ]
            })
            .collect();
        let cloud = PointCloud::from_points([100.0, 200.0, 0.0], pts);
        let index = CropIndex::build(&cloud, 1.0);
        let b = Aabb::from_corners([101.3, 202.2, 0.5], [104.9, 205.0, 2.0]);
        let expect: Vec<usize> = (0..cloud.len())
            .filter(|&i| b.contains(cloud.world(i)))
            .collect();
        assert_eq!(index.indices(&cloud, &b), expect);
        let empty = Aabb::from_corners([0.0; 3], [1.0; 3]);
        assert!(index.indices(&cloud, &empty).is_empty());
        assert!(CropIndex::build(&PointCloud::default(), 1.0)
            .indices(&PointCloud::default(), &b)
            .is_empty());
    }
}
