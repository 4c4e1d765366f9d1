//! How much of a vertical plane its inliers take: their length along it and
//! their height (the outer stray share ignored), and the share of that
//! rectangle they cover. A wall is long, high and a surface; the plane through
//! a pipe along the ceiling and the risers under it is long and high, but lines.

use super::planes::Plane;
use super::SegmentParams;

/// Horizontal length along a vertical plane and vertical span of its inliers,
/// ignoring the outer `trim` share on each end (stray points).
pub(super) fn extent_in_plane(inliers: &[[f32; 3]], plane: &Plane, trim: f64) -> (f64, f64) {
    if inliers.is_empty() {
        return (0.0, 0.0);
    }
    let along = [-plane.normal[1], plane.normal[0]];
    let mut u: Vec<f64> = inliers
        .iter()
        .map(|p| along[0] * p[0] as f64 + along[1] * p[1] as f64)
        .collect();
    let mut z: Vec<f64> = inliers.iter().map(|p| p[2] as f64).collect();
    u.sort_by(f64::total_cmp);
    z.sort_by(f64::total_cmp);
    let q = |v: &[f64], f: f64| v[((v.len() - 1) as f64 * f) as usize];
    let (lo, hi) = (trim, 1.0 - trim);
    (q(&u, hi) - q(&u, lo), q(&z, hi) - q(&z, lo))
}

/// The share of a vertical plane's extent (its inliers' length × height, the
/// outer `wall_extent_trim_share` ignored) whose `structure_cell_m` cells hold
/// an inlier: a wall is a surface, a pipe along the ceiling with the risers
/// under it in one plane is lines.
pub(super) fn cover_in_plane(inliers: &[[f32; 3]], plane: &Plane, p: &SegmentParams) -> f64 {
    if inliers.is_empty() {
        return 0.0;
    }
    let along = [-plane.normal[1], plane.normal[0]];
    let u = |q: &[f32; 3]| along[0] * q[0] as f64 + along[1] * q[1] as f64;
    let quantiles = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let q = |f: f64| v[((v.len() - 1) as f64 * f) as usize];
        (
            q(p.wall_extent_trim_share),
            q(1.0 - p.wall_extent_trim_share),
        )
    };
    let (u_lo, u_hi) = quantiles(inliers.iter().map(u).collect());
    let (z_lo, z_hi) = quantiles(inliers.iter().map(|q| q[2] as f64).collect());
    let cell_m = p.structure_cell_m;
    let cells = |lo: f64, hi: f64| ((hi - lo) / cell_m).floor() as i64 + 1;
    let (nu, nz) = (cells(u_lo, u_hi), cells(z_lo, z_hi));
    let mut seen = std::collections::HashSet::new();
    for q in inliers {
        let (a, b) = (
            ((u(q) - u_lo) / cell_m).floor() as i64,
            ((q[2] as f64 - z_lo) / cell_m).floor() as i64,
        );
        if (0..nu).contains(&a) && (0..nz).contains(&b) {
            seen.insert((a, b));
        }
    }
    seen.len() as f64 / (nu * nz) as f64
}
