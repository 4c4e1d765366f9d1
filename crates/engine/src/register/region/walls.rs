//! Walls through a region drawn by hand. A machine a few centimetres from a
//! wall is drawn with the wall in its box, and the wall's points — a flat
//! sheet as large as the box's side — are then taken for the main object, or
//! drown the fit: every candidate is refused. (Automatic regions do not meet
//! this: segmentation takes the building out first.)
//!
//! A wall is told from a machine's own face by what stands *above* the box: a
//! wall goes on up towards the ceiling and runs on past the box, a face ends
//! with its machine. So the candidates are vertical planes — lines in x, y —
//! fitted by RANSAC to the scan's points in a slab just above the region box
//! (grown by `reach_m` each way), and one is a wall when its points there
//! stand over a third of the box's extent along it and run on past it, over
//! half of `reach_m` in 0.1 m bins (on one side, for a machine in a corner, or
//! both). The region's points within `margin_m` of a wall are dropped, as
//! segmentation drops them by its `wall_margin_m`.

use serde::{Deserialize, Serialize};

use scan2twin_geom::cloud::{Aabb, PointCloud};
use scan2twin_geom::rng::Rng;

/// How walls through a region drawn by hand are found (`[register.region.walls]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WallParams {
    /// Look for walls through a region drawn by hand (upright mode). Default true.
    pub enabled: bool,
    /// Height of the slab above the region box that walls are looked for in (m);
    /// a tall machine shadows the wall just above it from a low scanner. Default 1.0.
    pub slab_m: f64,
    /// The slab reaches this far past the box on each side, and a wall's points
    /// there must cover half of it in 0.1 m bins (both sides together, m). Default 1.0.
    pub reach_m: f64,
    /// A slab point this close to a line hypothesis supports it (m). Default 0.02.
    pub inlier_m: f64,
    /// Region points this close to a wall are dropped (m); segmentation's
    /// `wall_margin_m`. Default 0.04.
    pub margin_m: f64,
    /// A wall needs at least this many supporting slab points. Default 40.
    pub min_points: usize,
    /// RANSAC hypotheses per wall. Default 200.
    pub iterations: usize,
    /// Walls looked for per region (a corner has two). Default 2.
    pub max_walls: usize,
    /// Slab points the lines are fitted to, at most (evenly thinned). Default 4 000.
    pub max_slab_points: usize,
    /// A 0.1 m bin along a wall counts as seen when its supporters span this
    /// much height (m): a wall is seen up the slab, a machine's flat top
    /// lying in it is not a wall. Default 0.25.
    pub min_height_span_m: f64,
    /// Seed of the RANSAC. Default 11.
    pub seed: u64,
}

impl Default for WallParams {
    fn default() -> Self {
        WallParams {
            enabled: true,
            slab_m: 1.0,
            reach_m: 1.0,
            inlier_m: 0.02,
            margin_m: 0.04,
            min_points: 40,
            iterations: 200,
            max_walls: 2,
            max_slab_points: 4_000,
            min_height_span_m: 0.25,
            seed: 11,
        }
    }
}

/// A wall: the vertical plane through `point` along the unit `dir`, in x, y
/// (cloud-local).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Wall {
    pub point: [f64; 2],
    pub dir: [f64; 2],
}

impl Wall {
    /// Distance from the plane of a point's x, y (m).
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        let (dx, dy) = (p[0] - self.point[0], p[1] - self.point[1]);
        (dx * self.dir[1] - dy * self.dir[0]).abs()
    }

    /// Position of a point along the wall (m).
    fn along(&self, p: [f64; 2]) -> f64 {
        (p[0] - self.point[0]) * self.dir[0] + (p[1] - self.point[1]) * self.dir[1]
    }
}

/// The walls through `local` (a cloud-local box) that `cloud` shows above it.
pub(super) fn walls_through(cloud: &PointCloud, local: &Aabb, params: &WallParams) -> Vec<Wall> {
    let mut slab = slab_above(cloud, local, params);
    let mut rng = Rng::new(params.seed);
    let mut walls = Vec::new();
    // Each line tried takes its supporters out; a machine's own top in the
    // slab (a box drawn too low) offers many, so the tries are bounded.
    let mut tries = 0;
    while walls.len() < params.max_walls
        && slab.len() >= params.min_points
        && tries < 2 * params.max_walls + 1
    {
        tries += 1;
        let Some(wall) = best_line(&slab, params, &mut rng) else {
            break;
        };
        let (on, off): (Vec<[f64; 3]>, Vec<[f64; 3]>) = slab
            .iter()
            .partition(|p| wall.distance(xy(p)) <= params.inlier_m);
        if !crosses(&wall, local, params.margin_m) || !runs_past(&wall, &on, local, params) {
            tracing::trace!(
                ?wall,
                support = on.len(),
                "a line above the region is no wall through it"
            );
            slab = off;
            continue;
        }
        tracing::debug!(?wall, support = on.len(), "a wall runs through the region");
        walls.push(wall);
        slab = off;
    }
    walls
}

fn xy(p: &[f64; 3]) -> [f64; 2] {
    [p[0], p[1]]
}

/// `cloud`'s points in the slab above `local`, grown by `reach_m` sideways,
/// evenly thinned to `max_slab_points`.
fn slab_above(cloud: &PointCloud, local: &Aabb, params: &WallParams) -> Vec<[f64; 3]> {
    let (z0, z1) = (local.max[2], local.max[2] + params.slab_m);
    let r = params.reach_m;
    let inside = |p: &[f32; 3]| {
        let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
        z > z0
            && z <= z1
            && x >= local.min[0] - r
            && x <= local.max[0] + r
            && y >= local.min[1] - r
            && y <= local.max[1] + r
    };
    let all: Vec<[f64; 3]> = cloud
        .points
        .iter()
        .filter(|p| inside(p))
        .map(|p| p.map(f64::from))
        .collect();
    let stride = all.len().div_ceil(params.max_slab_points.max(1)).max(1);
    all.into_iter().step_by(stride).collect()
}

/// The line through two slab points that most slab points support, refitted to
/// its supporters; `None` when none has `min_points`.
fn best_line(slab: &[[f64; 3]], params: &WallParams, rng: &mut Rng) -> Option<Wall> {
    let mut best: Option<(usize, Wall)> = None;
    for _ in 0..params.iterations {
        let (a, b) = (slab[rng.below(slab.len())], slab[rng.below(slab.len())]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let length = dx.hypot(dy);
        if length < 0.2 {
            continue;
        }
        let wall = Wall {
            point: xy(&a),
            dir: [dx / length, dy / length],
        };
        let support = slab
            .iter()
            .filter(|p| wall.distance(xy(p)) <= params.inlier_m)
            .count();
        if best.is_none_or(|(n, _)| support > n) {
            best = Some((support, wall));
        }
    }
    let (support, wall) = best?;
    if support < params.min_points {
        return None;
    }
    let on: Vec<[f64; 2]> = slab
        .iter()
        .map(xy)
        .filter(|p| wall.distance(*p) <= params.inlier_m)
        .collect();
    Some(refit(&on).unwrap_or(wall))
}

/// The least-squares line through `points` (their principal axis).
fn refit(points: &[[f64; 2]]) -> Option<Wall> {
    let n = points.len() as f64;
    if n < 2.0 {
        return None;
    }
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p[0] / n, y + p[1] / n));
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let (dx, dy) = (p[0] - mx, p[1] - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some(Wall {
        point: [mx, my],
        dir: [angle.cos(), angle.sin()],
    })
}

/// Whether the wall's plane passes through the box's x, y grown by `margin_m`.
fn crosses(wall: &Wall, local: &Aabb, margin_m: f64) -> bool {
    let signed = |x: f64, y: f64| {
        let (dx, dy) = (x - wall.point[0], y - wall.point[1]);
        dx * wall.dir[1] - dy * wall.dir[0]
    };
    let d = [
        signed(local.min[0], local.min[1]),
        signed(local.max[0], local.min[1]),
        signed(local.min[0], local.max[1]),
        signed(local.max[0], local.max[1]),
    ];
    let lo = d.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = d.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    lo <= margin_m && hi >= -margin_m
}

/// Whether the wall's supporters `on` stand over the box and run on past it:
/// in 0.1 m bins along the wall (a bin counts when its supporters span
/// `min_height_span_m` of height), a third of the box's extent covered, and
/// half of `reach_m` beyond its ends (both sides together). A neighbour's face
/// whose line happens to cross the box covers nothing over it.
fn runs_past(wall: &Wall, on: &[[f64; 3]], local: &Aabb, params: &WallParams) -> bool {
    const BIN_M: f64 = 0.1;
    let corners = [
        [local.min[0], local.min[1]],
        [local.max[0], local.min[1]],
        [local.min[0], local.max[1]],
        [local.max[0], local.max[1]],
    ];
    let ends = corners.map(|c| wall.along(c));
    let b0 = ends.iter().copied().fold(f64::INFINITY, f64::min) - params.reach_m;
    let b1 = ends.iter().copied().fold(f64::NEG_INFINITY, f64::max) + params.reach_m;
    let bins = ((b1 - b0) / BIN_M).ceil() as usize;
    let reach_bins = (params.reach_m / BIN_M).round() as usize;
    let mut heights = vec![(f64::INFINITY, f64::NEG_INFINITY); bins.max(1)];
    for p in on {
        let t = wall.along(xy(p));
        if t >= b0 && t < b1 {
            let h = &mut heights[(((t - b0) / BIN_M) as usize).min(bins - 1)];
            *h = (h.0.min(p[2]), h.1.max(p[2]));
        }
    }
    let covered: Vec<bool> = heights
        .iter()
        .map(|(lo, hi)| hi - lo >= params.min_height_span_m)
        .collect();
    let inside_bins = bins.saturating_sub(2 * reach_bins).max(1);
    let (mut inside, mut outside) = (0usize, 0usize);
    for (k, &c) in covered.iter().enumerate() {
        if !c {
            continue;
        }
        if k < reach_bins || k >= bins - reach_bins.min(bins) {
            outside += 1;
        } else {
            inside += 1;
        }
    }
    inside as f64 >= inside_bins as f64 / 3.0 && outside as f64 >= 0.5 * reach_bins as f64
}

#[cfg(test)]
#[path = "walls_tests.rs"]
mod tests;
