//! RANSAC plane fitting with an orientation constraint (horizontal or vertical planes).

use scan2twin_geom::rng::Rng;

/// A plane `n · p = d` with unit normal `n`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    pub normal: [f64; 3],
    pub d: f64,
}

impl Plane {
    pub fn distance(&self, p: [f32; 3]) -> f64 {
        self.normal[0] * p[0] as f64 + self.normal[1] * p[1] as f64 + self.normal[2] * p[2] as f64
            - self.d
    }

    /// Height of the plane at (x, y); only meaningful for planes that are not vertical.
    pub fn z_at(&self, x: f64, y: f64) -> f64 {
        (self.d - self.normal[0] * x - self.normal[1] * y) / self.normal[2]
    }

    fn through(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> Option<Plane> {
        let a = a.map(f64::from);
        let b = b.map(f64::from);
        let c = c.map(f64::from);
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if len < 1e-9 {
            return None;
        }
        let mut n = n.map(|x| x / len);
        if n[2] < 0.0 || (n[2] == 0.0 && (n[0] < 0.0 || (n[0] == 0.0 && n[1] < 0.0))) {
            n = n.map(|x| -x);
        }
        let d = n[0] * a[0] + n[1] * a[1] + n[2] * a[2];
        Some(Plane { normal: n, d })
    }
}

/// Which planes a search accepts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Orientation {
    /// Normal within `max_tilt_deg` of z.
    Horizontal { max_tilt_deg: f64 },
    /// Normal within `max_tilt_deg` of the xy plane.
    Vertical { max_tilt_deg: f64 },
}

impl Orientation {
    fn accepts(&self, n: [f64; 3]) -> bool {
        match *self {
            Orientation::Horizontal { max_tilt_deg } => {
                n[2].abs() >= max_tilt_deg.to_radians().cos()
            }
            Orientation::Vertical { max_tilt_deg } => n[2].abs() <= max_tilt_deg.to_radians().sin(),
        }
    }
}

/// Finds the plane of the given orientation with the most points within
/// `inlier_m`, scoring hypotheses on a subsample (`candidates`) for speed.
/// Deterministic for a given seed. `None` when no plane has `min_inliers`.
pub fn best_plane(
    points: &[[f32; 3]],
    candidates: &[usize],
    orientation: Orientation,
    inlier_m: f64,
    iterations: usize,
    min_inliers: usize,
    seed: u64,
) -> Option<Plane> {
    if candidates.len() < 3 {
        return None;
    }
    // Every hypothesis draws from its own (seed, iteration) stream, so they are
    // scored in parallel; the best is the one with most inliers, the earliest
    // on ties, exactly as a sequential loop keeping the first strict maximum.
    use rayon::prelude::*;
    let gathered = Columns::gather(points, candidates);
    let best = (0..iterations)
        .into_par_iter()
        .filter_map(|it| {
            let mut rng = Rng::derive(seed, it as u64);
            let a = points[candidates[rng.below(candidates.len())]];
            let b = points[candidates[rng.below(candidates.len())]];
            let c = points[candidates[rng.below(candidates.len())]];
            let plane = Plane::through(a, b, c)?;
            if !orientation.accepts(plane.normal) {
                return None;
            }
            Some((gathered.inliers(&plane, inlier_m), it, plane))
        })
        .reduce_with(|x, y| {
            if y.0 > x.0 || (y.0 == x.0 && y.1 < x.1) {
                y
            } else {
                x
            }
        });
    let (count, _, plane) = best?;
    if count < min_inliers.min(candidates.len()) {
        return None;
    }
    Some(refine(points, candidates, plane, inlier_m))
}

/// Candidate points as `f64` columns, converted once for all hypotheses: the
/// inlier count is then a loop the compiler vectorises, with the very
/// arithmetic of [`Plane::distance`] (same operations, same order).
struct Columns {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

impl Columns {
    fn gather(points: &[[f32; 3]], candidates: &[usize]) -> Columns {
        let column = |k: usize| candidates.iter().map(|&i| points[i][k] as f64).collect();
        Columns {
            x: column(0),
            y: column(1),
            z: column(2),
        }
    }

    fn inliers(&self, plane: &Plane, inlier_m: f64) -> usize {
        let [a, b, c] = plane.normal;
        self.x
            .iter()
            .zip(&self.y)
            .zip(&self.z)
            .map(|((x, y), z)| usize::from((a * x + b * y + c * z - plane.d).abs() <= inlier_m))
            .sum()
    }
}

/// Least-squares refit of a plane to its inliers (normal = smallest eigenvector of the covariance).
fn refine(points: &[[f32; 3]], candidates: &[usize], plane: Plane, inlier_m: f64) -> Plane {
    let inliers: Vec<[f64; 3]> = candidates
        .iter()
        .map(|&i| points[i])
        .filter(|p| plane.distance(*p).abs() <= inlier_m)
        .map(|p| p.map(f64::from))
        .collect();
    if inliers.len() < 3 {
        return plane;
    }
    let n = inliers.len() as f64;
    let mut c = [0.0; 3];
    for p in &inliers {
        for k in 0..3 {
            c[k] += p[k] / n;
        }
    }
    let mut cov = nalgebra::Matrix3::<f64>::zeros();
    for p in &inliers {
        let d = nalgebra::Vector3::new(p[0] - c[0], p[1] - c[1], p[2] - c[2]);
        cov += d * d.transpose();
    }
    let eig = cov.symmetric_eigen();
    let (mut k_min, mut v_min) = (0, f64::INFINITY);
    for k in 0..3 {
        if eig.eigenvalues[k] < v_min {
            v_min = eig.eigenvalues[k];
            k_min = k;
        }
    }
    let e = eig.eigenvectors.column(k_min);
    let mut normal = [e[0], e[1], e[2]];
    if normal[0] * plane.normal[0] + normal[1] * plane.normal[1] + normal[2] * plane.normal[2] < 0.0
    {
        normal = normal.map(|x| -x);
    }
    let d = normal[0] * c[0] + normal[1] * c[1] + normal[2] * c[2];
    Plane { normal, d }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_inlier_counts_match_the_point_distance() {
        let mut rng = Rng::new(8);
        let pts: Vec<[f32; 3]> = (0..3000)
            .map(|_| {
                [
                    rng.range(-20.0, 20.0) as f32,
                    rng.range(-20.0, 20.0) as f32,
                    rng.range(-1.0, 6.0) as f32,
                ]
            })
            .collect();
        let idx: Vec<usize> = (0..pts.len()).step_by(2).collect();
        let columns = Columns::gather(&pts, &idx);
        for k in 0..200 {
            let Some(plane) = Plane::through(pts[k], pts[k + 1], pts[k + 2]) else {
                continue;
            };
            for inlier_m in [0.0, 0.01, 0.5] {
                let want = idx
                    .iter()
                    .filter(|&&i| plane.distance(pts[i]).abs() <= inlier_m)
                    .count();
                assert_eq!(columns.inliers(&plane, inlier_m), want);
            }
        }
    }

    #[test]
    fn finds_a_tilted_floor_among_clutter() {
        let mut rng = Rng::new(3);
        let mut pts = Vec::new();
        for _ in 0..5000 {
            let (x, y) = (rng.range(0.0, 10.0), rng.range(0.0, 10.0));
            pts.push([
                x as f32,
                y as f32,
                (0.01 * x + 0.002 * rng.gaussian()) as f32,
            ]);
        }
        for _ in 0..2000 {
            pts.push([
                rng.range(0.0, 10.0) as f32,
                rng.range(0.0, 10.0) as f32,
                rng.range(0.0, 3.0) as f32,
            ]);
        }
        let idx: Vec<usize> = (0..pts.len()).collect();
        let p = best_plane(
            &pts,
            &idx,
            Orientation::Horizontal { max_tilt_deg: 10.0 },
            0.01,
            300,
            1000,
            1,
        )
        .expect("plane");
        assert!((p.z_at(5.0, 5.0) - 0.05).abs() < 0.005, "{p:?}");
    }
}
