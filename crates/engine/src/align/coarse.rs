//! The coarse search of site alignment: floor heights, and the yaw and floor-plan
//! shift under which the scan's occupied cells best overlap the layout's.
//!
//! Both sides are reduced to a floor plan: the cells (of `cell_m`) that hold a
//! point in a height band above the floor. For every yaw on a `yaw_step_deg`
//! ladder the scan's plan is turned, and its overlap with the layout's plan at
//! every shift comes from one FFT cross-correlation (the shift range is the
//! whole plan, so a scan may lie anywhere in its own frame). The best shift of
//! each yaw is a peak; peaks are kept best first, distinct in yaw or shift.

use rayon::prelude::*;

/// A floor plan: occupied cells of `cell_m`, as cell-centre coordinates (m).
#[derive(Debug, Clone)]
pub struct Plan {
    pub cell_m: f64,
    pub cells: Vec<[f64; 2]>,
}

impl Plan {
    /// The occupied cells of `xy` points.
    pub fn of_points(xy: impl Iterator<Item = [f64; 2]>, cell_m: f64) -> Plan {
        let mut keys: Vec<(i64, i64)> = xy
            .map(|p| {
                (
                    (p[0] / cell_m).floor() as i64,
                    (p[1] / cell_m).floor() as i64,
                )
            })
            .collect();
        keys.sort_unstable();
        keys.dedup();
        Plan {
            cell_m,
            cells: keys
                .into_iter()
                .map(|(i, j)| [(i as f64 + 0.5) * cell_m, (j as f64 + 0.5) * cell_m])
                .collect(),
        }
    }

    pub fn centroid(&self) -> [f64; 2] {
        let n = self.cells.len().max(1) as f64;
        let s = self
            .cells
            .iter()
            .fold([0.0, 0.0], |a, c| [a[0] + c[0], a[1] + c[1]]);
        [s[0] / n, s[1] / n]
    }
}

/// The points of a height band above the floor whose plan cell (of `cell_m`)
/// holds nothing in the `structure_m` band right above it: walls, columns and
/// tall racks run through both bands and fall out, machines stay. Applied alike
/// to the scan and to the layout's model surfaces, so both plans compare.
pub fn loose_band(
    points: &[[f32; 3]],
    floor_z: f64,
    band_m: [f64; 2],
    structure_m: [f64; 2],
    cell_m: f64,
) -> Vec<[f32; 3]> {
    let key = |p: &[f32; 3]| {
        (
            (p[0] as f64 / cell_m).floor() as i64,
            (p[1] as f64 / cell_m).floor() as i64,
        )
    };
    let within = |p: &[f32; 3], b: [f64; 2]| {
        let h = p[2] as f64 - floor_z;
        h >= b[0] && h <= b[1]
    };
    let mut high: Vec<(i64, i64)> = points
        .iter()
        .filter(|p| within(p, structure_m))
        .map(key)
        .collect();
    high.sort_unstable();
    high.dedup();
    points
        .iter()
        .filter(|p| within(p, band_m) && high.binary_search(&key(p)).is_err())
        .copied()
        .collect()
}

/// One hypothesis: target_xy = R(yaw)·source_xy + shift.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    pub yaw_deg: f64,
    pub shift_m: [f64; 2],
    /// Scan cells that land on layout cells.
    pub overlap: f64,
}

/// A dense occupancy bitmap of a plan, grown by one cell, for fast look-ups.
pub struct Bitmap {
    lo: [f64; 2],
    cell_m: f64,
    nx: usize,
    ny: usize,
    bits: Vec<bool>,
}

impl Bitmap {
    pub fn of_plan(plan: &Plan) -> Bitmap {
        let cell = plan.cell_m;
        let lo = plan.cells.iter().fold([f64::INFINITY; 2], |a, c| {
            [a[0].min(c[0] - 2.0 * cell), a[1].min(c[1] - 2.0 * cell)]
        });
        let hi = plan.cells.iter().fold([f64::NEG_INFINITY; 2], |a, c| {
            [a[0].max(c[0] + 2.0 * cell), a[1].max(c[1] + 2.0 * cell)]
        });
        let nx = (((hi[0] - lo[0]) / cell).ceil().max(1.0) as usize).min(20_000);
        let ny = (((hi[1] - lo[1]) / cell).ceil().max(1.0) as usize).min(20_000);
        let mut bits = vec![false; nx * ny];
        for c in &plan.cells {
            let (i, j) = (
                ((c[0] - lo[0]) / cell) as isize,
                ((c[1] - lo[1]) / cell) as isize,
            );
            for di in -1..=1 {
                for dj in -1..=1 {
                    let (a, b) = (i + di, j + dj);
                    if a >= 0 && b >= 0 && (a as usize) < nx && (b as usize) < ny {
                        bits[b as usize * nx + a as usize] = true;
                    }
                }
            }
        }
        Bitmap {
            lo,
            cell_m: cell,
            nx,
            ny,
            bits,
        }
    }

    fn get(&self, p: [f64; 2]) -> bool {
        let (u, v) = (
            (p[0] - self.lo[0]) / self.cell_m,
            (p[1] - self.lo[1]) / self.cell_m,
        );
        u >= 0.0
            && v >= 0.0
            && (u as usize) < self.nx
            && (v as usize) < self.ny
            && self.bits[v as usize * self.nx + u as usize]
    }

    /// Share of `source` cells landing on the bitmap under `peak`'s yaw and shift.
    pub fn score(&self, source: &Plan, yaw_deg: f64, shift_m: [f64; 2]) -> f64 {
        let (s, c) = yaw_deg.to_radians().sin_cos();
        let hits = source
            .cells
            .iter()
            .filter(|p| {
                self.get([
                    c * p[0] - s * p[1] + shift_m[0],
                    s * p[0] + c * p[1] + shift_m[1],
                ])
            })
            .count();
        hits as f64 / source.cells.len().max(1) as f64
    }
}

/// The best yaw and shift near `peak` against `target`: yaws within
/// ±`yaw_range_deg` in steps of `yaw_step_deg` (turned about the source plan's
/// centroid, so a turn does not swing the scan away), shifts within
/// ±`shift_range_m` in the bitmap's cell steps. `overlap` becomes the share of
/// source cells explained.
pub fn polish(
    peak: &Peak,
    source: &Plan,
    target: &Bitmap,
    yaw_range_deg: f64,
    yaw_step_deg: f64,
    shift_range_m: f64,
) -> Peak {
    let c_s = source.centroid();
    let turned = |yaw_deg: f64| {
        let (s, c) = yaw_deg.to_radians().sin_cos();
        [c * c_s[0] - s * c_s[1], s * c_s[0] + c * c_s[1]]
    };
    let r0 = turned(peak.yaw_deg);
    let steps = (yaw_range_deg / yaw_step_deg.max(1e-3)).round() as i64;
    let shifts = (shift_range_m / target.cell_m).round() as i64;
    let mut tries: Vec<(f64, [f64; 2])> = Vec::new();
    for k in -steps..=steps {
        let yaw = peak.yaw_deg + k as f64 * yaw_step_deg;
        let r = turned(yaw);
        for i in -shifts..=shifts {
            for j in -shifts..=shifts {
                tries.push((
                    yaw,
                    [
                        peak.shift_m[0] + r0[0] - r[0] + i as f64 * target.cell_m,
                        peak.shift_m[1] + r0[1] - r[1] + j as f64 * target.cell_m,
                    ],
                ));
            }
        }
    }
    let scored: Vec<(f64, f64, [f64; 2])> = tries
        .par_iter()
        .map(|&(yaw, shift)| (target.score(source, yaw, shift), yaw, shift))
        .collect();
    // Ties keep the try at the peak itself (the middle of the ladder).
    let mut best = scored[scored.len() / 2];
    for t in &scored {
        if t.0 > best.0 {
            best = *t;
        }
    }
    Peak {
        yaw_deg: best.1,
        shift_m: best.2,
        overlap: best.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::align::correlate::search;

    /// An L of cells and a bar: an unambiguous plan.
    fn plan_points() -> Vec<[f64; 2]> {
        let mut p = Vec::new();
        for i in 0..40 {
            p.push([i as f64 * 0.1, 0.0]);
            p.push([0.0, i as f64 * 0.05]);
            p.push([6.0 + i as f64 * 0.02, 3.0]);
        }
        p
    }

    #[test]
    fn a_turned_and_shifted_plan_is_found() {
        let yaw_deg: f64 = 33.0;
        let shift = [5.0, -3.0];
        let (s, c) = yaw_deg.to_radians().sin_cos();
        let site = plan_points();
        // The scan is the site seen in another frame: source = R⁻¹(site − shift).
        let scan: Vec<[f64; 2]> = site
            .iter()
            .map(|p| {
                let (x, y) = (p[0] - shift[0], p[1] - shift[1]);
                [c * x + s * y, -s * x + c * y]
            })
            .collect();
        let target = Plan::of_points(site.into_iter(), 0.25);
        let source = Plan::of_points(scan.into_iter(), 0.25);
        let peaks = search(&source, &target, 3.0, 3, 6.0, 1.0);
        let best = peaks[0];
        assert!((best.yaw_deg - yaw_deg).abs() <= 3.0, "{best:?}");
        // The scan's origin lands on the site's `shift`.
        let o = best.shift_m;
        assert!((o[0] - shift[0]).hypot(o[1] - shift[1]) < 0.6, "{best:?}");
    }
}
