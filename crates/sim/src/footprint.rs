//! Floor footprints: the convex outline of an object seen from above.
//!
//! The layout generator and the rescan generator keep machines apart with these,
//! and the ground truth reports each model's upright extent (length ≥ width of the
//! minimum-area footprint rectangle, as the library filter defines it). Pure 2-D
//! geometry (hull and rectangle from [`scan2twin_geom::footprint`]); it knows nothing of scenes.

use scan2twin_geom::footprint::{convex_hull, min_area_footprint};
use scan2twin_geom::mesh::Mesh;

use super::pose::{self, RowMajor4};

/// A convex polygon in the floor plane, counter-clockwise, no repeated end point.
#[derive(Debug, Clone, PartialEq)]
pub struct Footprint {
    pub corners: Vec<[f64; 2]>,
}

impl Footprint {
    /// The convex hull of `points` ([`convex_hull`]). Collinear points are dropped.
    pub fn hull(points: Vec<[f64; 2]>) -> Footprint {
        Footprint {
            corners: convex_hull(&points),
        }
    }

    /// The footprint of `mesh` placed at `world_from_model` (any orientation).
    pub fn of_mesh(mesh: &Mesh, world_from_model: &RowMajor4) -> Footprint {
        let pts = mesh
            .vertices
            .iter()
            .map(|v| {
                let w = pose::apply(world_from_model, v.map(f64::from));
                [w[0], w[1]]
            })
            .collect();
        Footprint::hull(pts)
    }

    /// An axis-aligned square of side `size_m` centred on `c` (a column).
    pub fn square(c: [f64; 2], size_m: f64) -> Footprint {
        let h = 0.5 * size_m;
        Footprint {
            corners: vec![
                [c[0] - h, c[1] - h],
                [c[0] + h, c[1] - h],
                [c[0] + h, c[1] + h],
                [c[0] - h, c[1] + h],
            ],
        }
    }

    /// A single point (a scanner station), for the same gap test.
    pub fn point(p: [f64; 2]) -> Footprint {
        Footprint { corners: vec![p] }
    }

    /// This footprint turned by `yaw_rad` about the origin and moved by `t`.
    pub fn transformed(&self, yaw_rad: f64, t: [f64; 2]) -> Footprint {
        let (s, c) = yaw_rad.sin_cos();
        Footprint {
            corners: self
                .corners
                .iter()
                .map(|p| [c * p[0] - s * p[1] + t[0], s * p[0] + c * p[1] + t[1]])
                .collect(),
        }
    }

    /// Axis-aligned bounds `(min, max)`; `None` when empty.
    pub fn bounds(&self) -> Option<([f64; 2], [f64; 2])> {
        let first = *self.corners.first()?;
        Some(self.corners.iter().fold((first, first), |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1])],
                [hi[0].max(p[0]), hi[1].max(p[1])],
            )
        }))
    }

    /// Centre of the axis-aligned bounds.
    pub fn center(&self) -> Option<[f64; 2]> {
        let (lo, hi) = self.bounds()?;
        Some([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])])
    }

    /// True when the two convex outlines are at least `gap_m` apart along some
    /// edge normal. This separating-axis test is conservative near corners (it
    /// may call two diagonally placed outlines too close), which only costs the
    /// generator another draw; it never lets two objects come closer than `gap_m`.
    pub fn clear_of(&self, other: &Footprint, gap_m: f64) -> bool {
        if self.corners.is_empty() || other.corners.is_empty() {
            return true;
        }
        separated_along_edges(self, other, gap_m) || separated_along_edges(other, self, gap_m)
    }

    /// Sides of the minimum-area enclosing rectangle, `[length, width]` with
    /// length ≥ width: the library's own [`min_area_footprint`], so the ground
    /// truth's `extent_m` is measured as the library measures models.
    pub fn min_area_sides(&self) -> [f64; 2] {
        let f = min_area_footprint(&self.corners);
        [f.length_m, f.width_m]
    }
}

/// Is `b` at least `gap` beyond some edge of `a` (outward normal of a CCW polygon)?
fn separated_along_edges(a: &Footprint, b: &Footprint, gap: f64) -> bool {
    let n = a.corners.len();
    if n < 2 {
        return false;
    }
    (0..n).any(|i| {
        let (p, q) = (a.corners[i], a.corners[(i + 1) % n]);
        let (ex, ey) = (q[0] - p[0], q[1] - p[1]);
        let len = (ex * ex + ey * ey).sqrt();
        if len < 1e-12 {
            return false;
        }
        // Outward normal of a counter-clockwise edge points to its right.
        let (nx, ny) = (ey / len, -ex / len);
        let a_max = a
            .corners
            .iter()
            .map(|c| c[0] * nx + c[1] * ny)
            .fold(f64::NEG_INFINITY, f64::max);
        let b_min = b
            .corners
            .iter()
            .map(|c| c[0] * nx + c[1] * ny)
            .fold(f64::INFINITY, f64::min);
        b_min - a_max >= gap
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_a_square_with_inner_points_is_the_square() {
        let h = Footprint::hull(vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [0.5, 0.5],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.0],
        ]);
        assert_eq!(
            h.corners,
            vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
        );
    }

    #[test]
    fn gap_test_sees_distance_between_squares() {
        let a = Footprint::square([0.0, 0.0], 1.0);
        let b = Footprint::square([2.0, 0.0], 1.0);
        assert!(a.clear_of(&b, 0.99));
        assert!(!a.clear_of(&b, 1.01));
        assert!(!a.clear_of(&Footprint::square([0.5, 0.5], 1.0), 0.0));
        assert!(!a.clear_of(&Footprint::point([0.1, 0.2]), 0.0));
        assert!(a.clear_of(&Footprint::point([1.0, 0.0]), 0.49));
    }

    #[test]
    fn min_area_rectangle_ignores_how_the_outline_is_turned() {
        let rect = Footprint::hull(vec![[0.0, 0.0], [4.0, 0.0], [4.0, 1.5], [0.0, 1.5]]);
        let turned = rect.transformed(0.6, [3.0, -2.0]);
        let s = turned.min_area_sides();
        assert!(
            (s[0] - 4.0).abs() < 1e-9 && (s[1] - 1.5).abs() < 1e-9,
            "{s:?}"
        );
    }
}
