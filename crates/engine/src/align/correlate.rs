//! The coarse search of site alignment: the scan's floor plan correlated
//! with the layout's over every yaw by FFT, the best distinct yaw/shift peaks.

use rayon::prelude::*;

use super::coarse::{Peak, Plan};
use super::fft::{fft2, Complex};

/// The best `keep` peaks of `source` onto `target` (module doc), distinct by
/// more than `distinct_deg` or `distinct_m`, best first.
pub fn search(
    source: &Plan,
    target: &Plan,
    yaw_step_deg: f64,
    keep: usize,
    distinct_deg: f64,
    distinct_m: f64,
) -> Vec<Peak> {
    if source.cells.is_empty() || target.cells.is_empty() {
        return Vec::new();
    }
    let grid = Grid::of(source, target);
    let target_spectrum = grid.target_spectrum(target);
    let steps = (360.0 / yaw_step_deg.max(0.1)).round().max(1.0) as usize;
    let mut peaks: Vec<Peak> = (0..steps)
        .into_par_iter()
        .map(|k| {
            let yaw_deg = k as f64 * 360.0 / steps as f64;
            grid.peak_at(source, &target_spectrum, yaw_deg)
        })
        .collect();
    peaks.sort_by(|a, b| b.overlap.total_cmp(&a.overlap));
    let mut kept: Vec<Peak> = Vec::new();
    for p in peaks {
        let close = kept.iter().any(|q| {
            let dyaw = (p.yaw_deg - q.yaw_deg + 540.0).rem_euclid(360.0) - 180.0;
            dyaw.abs() <= distinct_deg
                && (p.shift_m[0] - q.shift_m[0]).hypot(p.shift_m[1] - q.shift_m[1]) <= distinct_m
        });
        if !close {
            kept.push(p);
        }
        if kept.len() >= keep {
            break;
        }
    }
    kept
}

/// The correlation grid of one search: `n` × `n` cells of `cell_m`, holding
/// the turned scan (within `radius_m` of its centroid `c_s`) beside the
/// layout (from `t_min`), so the circular correlation never wraps one shift
/// onto another.
struct Grid {
    n: usize,
    cell_m: f64,
    t_min: [f64; 2],
    radius_m: f64,
    c_s: [f64; 2],
}

impl Grid {
    fn of(source: &Plan, target: &Plan) -> Grid {
        let cell = target.cell_m;
        let c_s = source.centroid();
        let radius_m = source
            .cells
            .iter()
            .map(|c| (c[0] - c_s[0]).hypot(c[1] - c_s[1]))
            .fold(0.0, f64::max)
            + cell;
        let t_min = target
            .cells
            .iter()
            .fold([f64::INFINITY; 2], |a, c| [a[0].min(c[0]), a[1].min(c[1])]);
        let t_max = target.cells.iter().fold([f64::NEG_INFINITY; 2], |a, c| {
            [a[0].max(c[0]), a[1].max(c[1])]
        });
        let span_m = 2.0 * radius_m + (t_max[0] - t_min[0]).max(t_max[1] - t_min[1]) + 2.0 * cell;
        let n = ((span_m / cell).ceil() as usize)
            .next_power_of_two()
            .clamp(16, 1024);
        Grid {
            n,
            cell_m: cell.max(span_m / (n - 1) as f64),
            t_min,
            radius_m,
            c_s,
        }
    }

    fn index(&self, v: f64, lo: f64) -> isize {
        ((v - lo) / self.cell_m).floor() as isize
    }

    /// The spectrum of the layout's plan, grown by one cell so a coarse yaw still lands.
    fn target_spectrum(&self, target: &Plan) -> Vec<Complex> {
        let n = self.n;
        let mut target_grid = vec![(0.0f32, 0.0f32); n * n];
        for c in &target.cells {
            let (i, j) = (
                self.index(c[0], self.t_min[0]),
                self.index(c[1], self.t_min[1]),
            );
            for di in -1..=1 {
                for dj in -1..=1 {
                    let (a, b) = (i + di, j + dj);
                    if a >= 0 && b >= 0 && (a as usize) < n && (b as usize) < n {
                        target_grid[b as usize * n + a as usize] = (1.0, 0.0);
                    }
                }
            }
        }
        fft2(&mut target_grid, n, false);
        target_grid
    }

    /// The best shift of the scan's plan turned by `yaw_deg` onto the layout's.
    fn peak_at(&self, source: &Plan, target_grid: &[Complex], yaw_deg: f64) -> Peak {
        let (n, cell, c_s, radius) = (self.n, self.cell_m, self.c_s, self.radius_m);
        let (s, c) = yaw_deg.to_radians().sin_cos();
        let turned: Vec<[f64; 2]> = source
            .cells
            .iter()
            .map(|p| {
                let (x, y) = (p[0] - c_s[0], p[1] - c_s[1]);
                [c * x - s * y, s * x + c * y]
            })
            .collect();
        let lo = [-radius, -radius];
        let mut grid = vec![(0.0f32, 0.0f32); n * n];
        for p in &turned {
            let (i, j) = (self.index(p[0], lo[0]), self.index(p[1], lo[1]));
            if i >= 0 && j >= 0 && (i as usize) < n && (j as usize) < n {
                grid[j as usize * n + i as usize] = (1.0, 0.0);
            }
        }
        fft2(&mut grid, n, false);
        for (g, t) in grid.iter_mut().zip(target_grid) {
            // conj(S)·T: the correlation Σ S(c) T(c + d).
            *g = (g.0 * t.0 + g.1 * t.1, g.0 * t.1 - g.1 * t.0);
        }
        fft2(&mut grid, n, true);
        let (best, value) = grid
            .iter()
            .enumerate()
            .fold(
                (0, f32::NEG_INFINITY),
                |a, (i, v)| {
                    if v.0 > a.1 {
                        (i, v.0)
                    } else {
                        a
                    }
                },
            );
        let unwrap = |d: usize| {
            if d > n / 2 {
                d as f64 - n as f64
            } else {
                d as f64
            }
        };
        let (di, dj) = (unwrap(best % n), unwrap(best / n));
        // Cell (i, j) of the turned scan lands on target cell (i + di, j + dj):
        // target_xy = turned_xy − lo + t_min + d·cell, turned = R(p − c_s).
        let t_min = self.t_min;
        let offset = [t_min[0] - lo[0] + di * cell, t_min[1] - lo[1] + dj * cell];
        let rc = [c * c_s[0] - s * c_s[1], s * c_s[0] + c * c_s[1]];
        Peak {
            yaw_deg,
            shift_m: [offset[0] - rc[0], offset[1] - rc[1]],
            overlap: value as f64,
        }
    }
}
