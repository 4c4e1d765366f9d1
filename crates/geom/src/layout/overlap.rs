//! How much two placements' floor footprints overlap: the rectangles of their
//! models' boxes at their poses, intersected as convex polygons. The diff
//! calls a model change in one place `replaced` only when the footprints
//! mostly coincide (intersection over union), so a machine removed and another
//! arriving over one end of its old place are a removal and an arrival.

use super::Placement;

/// The four floor corners of `p`'s box (its extent about its box centre,
/// turned by its yaw), counter-clockwise.
pub fn footprint_corners(p: &Placement) -> [[f64; 2]; 4] {
    let c = p.centre_m();
    let (s, k) = p.yaw_deg.to_radians().sin_cos();
    let (hx, hy) = (0.5 * p.extent_m[0], 0.5 * p.extent_m[1]);
    [[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]
        .map(|[x, y]| [c[0] + k * x - s * y, c[1] + s * x + k * y])
}

/// Intersection over union of two placements' footprints, in [0, 1].
pub fn footprint_iou(a: &Placement, b: &Placement) -> f64 {
    let (pa, pb) = (footprint_corners(a), footprint_corners(b));
    let inter = area(&clip(&pa, &pb));
    let union = area(&pa) + area(&pb) - inter;
    if union <= 0.0 {
        0.0
    } else {
        (inter / union).clamp(0.0, 1.0)
    }
}

/// `subject` clipped by the convex, counter-clockwise `clipper` (Sutherland–Hodgman).
fn clip(subject: &[[f64; 2]], clipper: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut out = subject.to_vec();
    for i in 0..clipper.len() {
        let (a, b) = (clipper[i], clipper[(i + 1) % clipper.len()]);
        let inside =
            |p: [f64; 2]| (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0.0;
        let cross = |p: [f64; 2], q: [f64; 2]| {
            let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let t = ((a[0] - p[0]) * ey - (a[1] - p[1]) * ex) / (dx * ey - dy * ex);
            [p[0] + t * dx, p[1] + t * dy]
        };
        let input = std::mem::take(&mut out);
        for j in 0..input.len() {
            let (p, q) = (input[j], input[(j + 1) % input.len()]);
            match (inside(p), inside(q)) {
                (true, true) => out.push(q),
                (true, false) => out.push(cross(p, q)),
                (false, true) => {
                    out.push(cross(p, q));
                    out.push(q);
                }
                (false, false) => {}
            }
        }
        if out.is_empty() {
            break;
        }
    }
    out
}

/// The area of a simple polygon (shoelace), positive.
fn area(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (p, q) = (poly[i], poly[(i + 1) % n]);
            p[0] * q[1] - q[0] * p[1]
        })
        .sum::<f64>()
        .abs()
        * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::{Pose, Status};

    fn at(x: f64, y: f64, yaw: f64, extent: [f64; 2]) -> Placement {
        Placement::new(
            "F".into(),
            "m".into(),
            Status::Placed,
            &Pose::from_xyz_yaw([x, y, 0.0], yaw),
            [extent[0], extent[1], 1.0],
        )
    }

    #[test]
    fn the_same_place_is_one_and_apart_is_zero() {
        let a = at(0.0, 0.0, 30.0, [2.0, 1.0]);
        assert!((footprint_iou(&a, &a) - 1.0).abs() < 1e-9);
        assert_eq!(footprint_iou(&a, &at(10.0, 0.0, 0.0, [2.0, 1.0])), 0.0);
    }

    #[test]
    fn half_overlapping_squares_are_a_third() {
        let (a, b) = (at(0.0, 0.0, 0.0, [2.0, 2.0]), at(1.0, 0.0, 0.0, [2.0, 2.0]));
        assert!((footprint_iou(&a, &b) - 1.0 / 3.0).abs() < 1e-9);
        // A square turned 90° about its centre covers itself.
        assert!((footprint_iou(&a, &at(0.0, 0.0, 90.0, [2.0, 2.0])) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_barrier_over_one_end_of_a_long_conveyor_is_far_from_a_half() {
        let conveyor = at(0.0, 0.0, 0.0, [9.0, 1.0]);
        let barrier = at(3.7, 0.3, 25.0, [2.0, 0.6]);
        assert!(footprint_iou(&conveyor, &barrier) < 0.2);
    }
}
