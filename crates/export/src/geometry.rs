//! Plane geometry of footprints: turned rectangles, their clearance, polygon
//! areas, and the closed box a rectangle stands for in the 3-D exports.
//!
//! A facility's footprint is the upright rectangle its model occupies on the
//! floor. The clearance of two footprints is the shortest distance between the
//! two rectangles (zero when they touch or overlap): the width of the aisle
//! between them, which is what an aisle-width check measures.

use serde::Serialize;

/// An upright rectangle on the floor: centre, heading of the length side, sides. Metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rect {
    pub centre: [f64; 2],
    /// Heading of the length side from +x, radians.
    pub yaw_rad: f64,
    pub length_m: f64,
    pub width_m: f64,
}

impl Rect {
    /// The closed box over the rectangle from `z_m[0]` to `z_m[1]`: its eight
    /// corners (the rectangle's, counter-clockwise seen from above, at the
    /// bottom, then at the top) and twelve triangles into them, the bottom
    /// facing down, the top up and the sides out.
    pub(crate) fn closed_box(&self, z_m: [f64; 2]) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
        let corners = self.corners();
        let vertices = z_m
            .iter()
            .flat_map(|&z| corners.iter().map(move |c| [c[0], c[1], z]))
            .collect();
        let mut triangles = vec![[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7]];
        for i in 0..4 {
            let j = (i + 1) % 4;
            triangles.push([i, j, j + 4]);
            triangles.push([i, j + 4, i + 4]);
        }
        (vertices, triangles)
    }

    /// A rectangle of `length_m` × `width_m` at `centre`, its length side at `yaw_rad` from +x.
    pub fn new(centre: [f64; 2], yaw_rad: f64, length_m: f64, width_m: f64) -> Rect {
        Rect {
            centre,
            yaw_rad,
            length_m,
            width_m,
        }
    }

    pub fn area_m2(&self) -> f64 {
        self.length_m * self.width_m
    }

    /// Unit vectors along the length and the width side.
    fn axes(&self) -> ([f64; 2], [f64; 2]) {
        let (s, c) = self.yaw_rad.sin_cos();
        ([c, s], [-s, c])
    }

    /// The four corners, counter-clockwise.
    pub fn corners(&self) -> [[f64; 2]; 4] {
        let (u, v) = self.axes();
        let (a, b) = (0.5 * self.length_m, 0.5 * self.width_m);
        let at = |su: f64, sv: f64| {
            [
                self.centre[0] + su * a * u[0] + sv * b * v[0],
                self.centre[1] + su * a * u[1] + sv * b * v[1],
            ]
        };
        [at(-1.0, -1.0), at(1.0, -1.0), at(1.0, 1.0), at(-1.0, 1.0)]
    }

    /// Shortest distance to `other`; 0 when the rectangles touch or overlap.
    pub fn distance_to(&self, other: &Rect) -> f64 {
        self.closest_points(other).0
    }

    /// The shortest distance and the two points that realise it (on `self`, on
    /// `other`); for overlapping rectangles 0 and the two centres.
    pub fn closest_points(&self, other: &Rect) -> (f64, [f64; 2], [f64; 2]) {
        if self.overlaps(other) {
            return (0.0, self.centre, other.centre);
        }
        // Two disjoint convex polygons: the closest pair has a vertex of one on an
        // edge of the other.
        let (a, b) = (self.corners(), other.corners());
        let mut best = (f64::INFINITY, self.centre, other.centre);
        for (p, q, flip) in [(&a, &b, false), (&b, &a, true)] {
            for v in p {
                for i in 0..4 {
                    let on = closest_on_segment(*v, q[i], q[(i + 1) % 4]);
                    let d = (v[0] - on[0]).hypot(v[1] - on[1]);
                    if d < best.0 {
                        best = if flip { (d, on, *v) } else { (d, *v, on) };
                    }
                }
            }
        }
        best
    }

    /// Whether `p` lies inside the rectangle grown by `margin_m` on every side.
    pub fn contains(&self, p: [f64; 2], margin_m: f64) -> bool {
        let (u, v) = self.axes();
        let d = [p[0] - self.centre[0], p[1] - self.centre[1]];
        (d[0] * u[0] + d[1] * u[1]).abs() <= 0.5 * self.length_m + margin_m
            && (d[0] * v[0] + d[1] * v[1]).abs() <= 0.5 * self.width_m + margin_m
    }

    /// Whether the rectangles share any point (separating axis test).
    pub fn overlaps(&self, other: &Rect) -> bool {
        let (a, b) = (self.corners(), other.corners());
        let (u1, v1) = self.axes();
        let (u2, v2) = other.axes();
        [u1, v1, u2, v2].iter().all(|axis| {
            let span = |c: &[[f64; 2]; 4]| {
                c.iter()
                    .map(|p| p[0] * axis[0] + p[1] * axis[1])
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), d| {
                        (lo.min(d), hi.max(d))
                    })
            };
            let ((lo_a, hi_a), (lo_b, hi_b)) = (span(&a), span(&b));
            hi_a >= lo_b && hi_b >= lo_a
        })
    }
}

/// The point of the segment `a`–`b` nearest to `p`.
pub fn closest_on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    [a[0] + t * d[0], a[1] + t * d[1]]
}

/// Area of a simple polygon (shoelace formula), either orientation.
pub fn polygon_area_m2(polygon: &[[f64; 2]]) -> f64 {
    let n = polygon.len();
    if n < 3 {
        return 0.0;
    }
    // Relative to the first vertex, so far-off (georeferenced) coordinates keep their digits.
    let o = polygon[0];
    let twice: f64 = (1..n - 1)
        .map(|i| {
            let (a, b) = (polygon[i], polygon[i + 1]);
            (a[0] - o[0]) * (b[1] - o[1]) - (b[0] - o[0]) * (a[1] - o[1])
        })
        .sum();
    0.5 * twice.abs()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(cx: f64, cy: f64, yaw_deg: f64, l: f64, w: f64) -> Rect {
        Rect::new([cx, cy], yaw_deg.to_radians(), l, w)
    }

    #[test]
    fn side_by_side_rectangles_half_a_metre_apart() {
        // 2 × 1 m each; the gap between x = 1 and x = 1.5 is 0.5 m.
        let a = rect(0.0, 0.0, 0.0, 2.0, 1.0);
        let b = rect(2.5, 0.3, 0.0, 2.0, 1.0);
        assert!((a.distance_to(&b) - 0.5).abs() < 1e-12);
        assert!((b.distance_to(&a) - 0.5).abs() < 1e-12);
        let (_, p, q) = a.closest_points(&b);
        assert!((p[0] - 1.0).abs() < 1e-12 && (q[0] - 1.5).abs() < 1e-12);
        assert!(a.contains([1.2, 0.0], 0.25) && !a.contains([1.3, 0.0], 0.25));
    }

    #[test]
    fn corner_to_corner_turned_and_overlapping() {
        let a = rect(0.0, 0.0, 0.0, 2.0, 2.0);
        // A unit square whose corner lies 0.3 m from a's corner (1, 1) along the diagonal.
        let off = 1.0 + 0.3 / 2f64.sqrt() + 0.5;
        let b = rect(off, off, 0.0, 1.0, 1.0);
        assert!(
            (a.distance_to(&b) - 0.3).abs() < 1e-9,
            "{}",
            a.distance_to(&b)
        );
        let c = rect(0.5, 0.5, 30.0, 2.0, 1.0);
        assert!(a.overlaps(&c));
        assert_eq!(a.distance_to(&c), 0.0);
    }

    #[test]
    fn areas() {
        let r = rect(5.0e5, 5.3e6, 33.0, 4.0, 2.5);
        assert!((polygon_area_m2(&r.corners()) - 10.0).abs() < 1e-6);
        assert_eq!(polygon_area_m2(&[[0.0, 0.0], [1.0, 1.0]]), 0.0);
    }
}
