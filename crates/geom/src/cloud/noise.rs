//! How noisy a scan is: the spread of its points across the surfaces they lie
//! on, measured on the scan itself.
//!
//! A tripod scanner spreads a wall's points by a few millimetres, an AGV's
//! lidar or a mobile mapper by one to three centimetres. A score that calls a
//! point explained within a fixed distance of the model is right for one and
//! wrong for the other, so the score asks this module (see the engine's
//! `scaled_score`).
//!
//! The cloud is cut into cubic cells; in each well-filled cell whose points
//! spread over a surface (two large principal axes) and whose surface is not
//! horizontal, the smallest principal spread is that surface's noise along
//! its normal. The median over the cells is the scan's noise. Horizontal
//! surfaces are left out: a floor seen at a grazing angle shows little of a
//! range noise that acts along the beam, while the machines' faces, seen from
//! the side like the walls, show it whole.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use super::PointCloud;

/// How the noise is measured, with defaults for halls and rooms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseParams {
    /// Edge of a cell (m): several times the noise, small against the surfaces. Default 0.25.
    pub cell_m: f64,
    /// A cell is measured with at least this many points. Default 30.
    pub min_points: usize,
    /// … and at most this many of them (evenly strided). Default 256.
    pub max_points_per_cell: usize,
    /// At most this many cells are measured (evenly chosen). Default 20 000.
    pub max_cells: usize,
    /// Fewer measured cells than this give no figure. Default 12.
    pub min_cells: usize,
    /// A cell's second principal spread must be at least this share of the
    /// cell's edge (its points cover a surface, not a line or a corner of it). Default 0.2.
    pub min_surface_share: f64,
    /// … and its smallest spread at most this share of its second: a plane,
    /// not where a wall meets the floor or a machine's edge. Default 0.25.
    pub max_flatness: f64,
    /// A surface whose normal is this close to vertical is horizontal (|n_z|). Default 0.7.
    pub horizontal_normal_z: f64,
    /// The scan's points are strided to at most this many before they are binned. Default 3 000 000.
    pub max_points: usize,
}

impl Default for NoiseParams {
    fn default() -> Self {
        NoiseParams {
            cell_m: 0.25,
            min_points: 30,
            max_points_per_cell: 256,
            max_cells: 20_000,
            min_cells: 12,
            min_surface_share: 0.2,
            max_flatness: 0.25,
            horizontal_normal_z: 0.7,
            max_points: 3_000_000,
        }
    }
}

/// The scan's noise along its surfaces' normals (one standard deviation, m),
/// or `None` when too few cells show a surface (a sparse or tiny cloud).
pub fn surface_noise_m(cloud: &PointCloud, params: &NoiseParams) -> Option<f64> {
    let grid = Grid::of(cloud, params);
    let filled: Vec<usize> = (0..grid.cells.len())
        .filter(|&c| grid.cells[c].1.len() >= params.min_points)
        .collect();
    let pick = filled.len().div_ceil(params.max_cells.max(1)).max(1);
    let mut spreads: Vec<f64> = filled
        .iter()
        .step_by(pick)
        .filter_map(|&c| {
            let points = grid.around(grid.cells[c].0, cloud);
            let step = points.len().div_ceil(params.max_points_per_cell).max(1);
            surface_spread_m(points.iter().step_by(step).copied(), params)
        })
        .collect();
    if spreads.len() < params.min_cells {
        return None;
    }
    let mid = spreads.len() / 2;
    spreads.select_nth_unstable_by(mid, f64::total_cmp);
    Some(spreads[mid])
}

/// The (strided) points binned into cubic cells, sorted by cell.
struct Grid {
    cell_m: f64,
    /// (cell, point index), sorted.
    keyed: Vec<([i64; 3], u32)>,
    /// Each cell and its range in `keyed`, sorted by cell.
    cells: Vec<([i64; 3], std::ops::Range<usize>)>,
}

impl Grid {
    fn of(cloud: &PointCloud, params: &NoiseParams) -> Grid {
        let stride = cloud.points.len().div_ceil(params.max_points.max(1)).max(1);
        let inv_cell = 1.0 / params.cell_m;
        let cell = |p: &[f32; 3]| p.map(|v| (v as f64 * inv_cell).floor() as i64);
        let mut keyed: Vec<([i64; 3], u32)> = cloud
            .points
            .iter()
            .enumerate()
            .step_by(stride)
            .map(|(i, p)| (cell(p), i as u32))
            .collect();
        keyed.sort_unstable();
        let mut cells = Vec::new();
        let mut start = 0;
        for i in 1..=keyed.len() {
            if i == keyed.len() || keyed[i].0 != keyed[start].0 {
                cells.push((keyed[start].0, start..i));
                start = i;
            }
        }
        Grid {
            cell_m: params.cell_m,
            keyed,
            cells,
        }
    }

    /// The points within half a cell of cell `c` (a cube of two cells' edge
    /// centred on it): a surface near the cell's side keeps both sides of its
    /// noise, which a cell alone would cut in two.
    fn around(&self, c: [i64; 3], cloud: &PointCloud) -> Vec<[f32; 3]> {
        let lo = c.map(|v| (v as f64 - 0.5) * self.cell_m);
        let hi = c.map(|v| (v as f64 + 1.5) * self.cell_m);
        let mut out = Vec::new();
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let key = [c[0] + dx, c[1] + dy, c[2] + dz];
                    let Ok(k) = self.cells.binary_search_by(|(cell, _)| cell.cmp(&key)) else {
                        continue;
                    };
                    for &(_, i) in &self.keyed[self.cells[k].1.clone()] {
                        let p = cloud.points[i as usize];
                        if (0..3).all(|a| (lo[a]..hi[a]).contains(&(p[a] as f64))) {
                            out.push(p);
                        }
                    }
                }
            }
        }
        out
    }
}

/// The smallest principal spread (m) of the points around a cell when they
/// cover a surface that is not horizontal; `None` otherwise.
fn surface_spread_m(
    points: impl Iterator<Item = [f32; 3]> + Clone,
    params: &NoiseParams,
) -> Option<f64> {
    let (mut sum, mut n) = (Vector3::zeros(), 0.0);
    for p in points.clone() {
        sum += Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        n += 1.0;
    }
    if n < params.min_points as f64 {
        return None;
    }
    let mean = sum / n;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64) - mean;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov / n);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let [small, middle] = [order[0], order[1]].map(|k| eig.eigenvalues[k].max(0.0).sqrt());
    let normal_z = eig.eigenvectors.column(order[0])[2].abs();
    // The points span two cells' edge: a surface through them spreads ~0.58 edge.
    let surface = middle >= params.min_surface_share * 2.0 * params.cell_m;
    let flat = small <= params.max_flatness * middle;
    (surface && flat && normal_z < params.horizontal_normal_z).then_some(small)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Two walls and a floor of a 6 × 4 × 3 m room, points every `step_m`,
    /// each moved along its wall's normal by Gaussian noise of `sigma_m`.
    fn room(step_m: f64, sigma_m: f64, seed: u64) -> PointCloud {
        let mut rng = Rng::new(seed);
        let mut points = Vec::new();
        let n = |a: f64| (a / step_m) as usize;
        for i in 0..n(6.0) {
            for j in 0..n(3.0) {
                let (u, v) = (i as f64 * step_m, j as f64 * step_m);
                points.push([u as f32, (sigma_m * rng.gaussian()) as f32, v as f32]);
            }
        }
        for i in 0..n(4.0) {
            for j in 0..n(3.0) {
                let (u, v) = (i as f64 * step_m, j as f64 * step_m);
                points.push([(sigma_m * rng.gaussian()) as f32, u as f32, v as f32]);
            }
        }
        for i in 0..n(6.0) {
            for j in 0..n(4.0) {
                let (u, v) = (i as f64 * step_m, j as f64 * step_m);
                points.push([u as f32, v as f32, (0.05 * rng.gaussian()) as f32]);
            }
        }
        PointCloud::from_points([100.0, -50.0, 2.0], points)
    }

    #[test]
    fn the_walls_noise_is_measured_and_the_floor_left_out() {
        for (sigma_m, seed) in [(0.002, 1), (0.005, 2), (0.015, 3), (0.03, 4)] {
            let noise = surface_noise_m(&room(0.01, sigma_m, seed), &NoiseParams::default())
                .expect("a room has walls");
            let ratio = noise / sigma_m;
            assert!(
                (0.85..1.15).contains(&ratio),
                "σ {sigma_m} m measured {noise} m"
            );
        }
    }

    #[test]
    fn the_figure_does_not_depend_on_where_the_cloud_lies_or_how_dense_it_is() {
        let a = surface_noise_m(&room(0.01, 0.01, 5), &NoiseParams::default()).unwrap();
        let b = surface_noise_m(&room(0.02, 0.01, 6), &NoiseParams::default()).unwrap();
        assert!((a - b).abs() < 0.0015, "{a} vs {b}");
    }

    #[test]
    fn a_sparse_cloud_gives_no_figure() {
        let cloud = PointCloud::from_points([0.0; 3], vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]);
        assert_eq!(surface_noise_m(&cloud, &NoiseParams::default()), None);
        assert_eq!(
            surface_noise_m(&PointCloud::default(), &NoiseParams::default()),
            None
        );
    }
}
