//! Per-point local shape from the k nearest neighbours: PCA normals and
//! covariances, and the plane-like covariances GICP uses.
//!
//! The normal is the eigenvector of the neighbourhood covariance with the
//! smallest eigenvalue (Hoppe et al. 1992; PCL `NormalEstimation`), flipped to
//! face a viewpoint when one is given, away from an object's centre when that
//! is given, else to a fixed side ([`CANONICAL_SIDE`]): FPFH features depend
//! on the sign, so two clouds of one surface must agree on it.
//!
//! For Generalized-ICP (Segal, Hähnel and Thrun, "Generalized-ICP", RSS 2009, §III-B) every surface point is modelled
//! as a tiny disc: its covariance keeps the PCA eigenvectors but replaces the
//! eigenvalues by (ε, 1, 1), smallest along the normal — small_gicp's `PLANE`
//! regularisation. With the eigenvectors that is `C = I − (1 − ε) n nᵀ`.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rayon::prelude::*;

use super::kdtree::KdTree;

/// A symmetric 3×3 covariance stored as its upper triangle `[xx, xy, xz, yy, yz, zz]`, m².
pub type Covariance = [f32; 6];

/// Parameters of [`estimate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalParams {
    /// Neighbours per point (the point itself included). Default 10, as small_gicp.
    pub k_neighbours: usize,
    /// Neighbours farther than this are ignored, metres. Default: no cap.
    pub max_radius_m: f32,
    /// Flip every normal to face this point (local coordinates), e.g. the scanner. Default none.
    pub viewpoint: Option<[f32; 3]>,
    /// Without a viewpoint: flip every normal to face away from this point
    /// (an object's centre, so its normals point outward, as a scanner facing
    /// the object orients them). Default none.
    pub outward_from: Option<[f32; 3]>,
}

/// Without a viewpoint or a centre, a normal is turned to have a positive
/// component along this fixed, oblique direction (1, 2, 3)/√14: the
/// eigenvector's sign is otherwise whatever the solver gives, and FPFH
/// features differ with it. Oblique, so that neither floors nor walls lie
/// across the one great circle where the choice flips.
const CANONICAL_SIDE: [f32; 3] = [0.267_261_24, 0.534_522_5, 0.801_783_7];

impl Default for NormalParams {
    fn default() -> Self {
        NormalParams {
            k_neighbours: 10,
            max_radius_m: f32::INFINITY,
            viewpoint: None,
            outward_from: None,
        }
    }
}

/// Normals and raw covariances of every point, in input order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LocalShape {
    /// Unit normals; `[0, 0, 1]` where fewer than 3 neighbours were found.
    pub normals: Vec<[f32; 3]>,
    /// Neighbourhood covariances (not regularised).
    pub covariances: Vec<Covariance>,
    /// Surface variation λ₀ / (λ₀ + λ₁ + λ₂) (Pauly et al. 2002): 0 on a plane, 1/3 when isotropic.
    pub curvature: Vec<f32>,
}

/// Estimates normals and covariances of `points` with their KD-tree `tree`
/// (built from `points`, or from a cloud they are a subset of: a point's
/// neighbours are then the whole cloud's, as if all had been estimated). Parallel; each point's result
/// depends on its neighbourhood only, so the output is deterministic.
pub fn estimate(points: &[[f32; 3]], tree: &KdTree, params: &NormalParams) -> LocalShape {
    let k = params.k_neighbours.max(3);
    let per_point: Vec<([f32; 3], Covariance, f32)> = points
        .par_iter()
        .map(|p| {
            let nb = if params.max_radius_m.is_finite() {
                tree.k_nearest_within(p, k, params.max_radius_m)
            } else {
                tree.k_nearest(p, k)
            };
            let pts = nb.iter().filter_map(|n| tree.points().get(n.index));
            let (normal, cov, curv) = shape_of(pts);
            let side = match (params.viewpoint, params.outward_from) {
                (Some(v), _) => [v[0] - p[0], v[1] - p[1], v[2] - p[2]],
                (None, Some(c)) => [p[0] - c[0], p[1] - c[1], p[2] - c[2]],
                (None, None) => CANONICAL_SIDE,
            };
            let normal = if dot(&normal, &side) < 0.0 {
                normal.map(|c| -c)
            } else {
                normal
            };
            (normal, cov, curv)
        })
        .collect();
    LocalShape {
        normals: per_point.iter().map(|r| r.0).collect(),
        covariances: per_point.iter().map(|r| r.1).collect(),
        curvature: per_point.iter().map(|r| r.2).collect(),
    }
}

/// Normal, covariance and surface variation of a set of points.
fn shape_of<'a>(pts: impl Iterator<Item = &'a [f32; 3]>) -> ([f32; 3], Covariance, f32) {
    let mut sum = Vector3::<f64>::zeros();
    let mut outer = Matrix3::<f64>::zeros();
    let mut n = 0usize;
    for p in pts {
        let v = Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        sum += v;
        outer += v * v.transpose();
        n += 1;
    }
    if n < 3 {
        return ([0.0, 0.0, 1.0], [0.0; 6], 0.0);
    }
    let mean = sum / n as f64;
    let cov = outer / n as f64 - mean * mean.transpose();
    let (eigenvalues, normal) = smallest_eigen(&cov).unwrap_or_else(|| iterative_eigen(&cov));
    let total: f64 = eigenvalues.iter().map(|l| l.max(0.0)).sum();
    let curvature = if total > 0.0 {
        (eigenvalues[0].max(0.0) / total) as f32
    } else {
        0.0
    };
    let packed = [
        cov[(0, 0)],
        cov[(0, 1)],
        cov[(0, 2)],
        cov[(1, 1)],
        cov[(1, 2)],
        cov[(2, 2)],
    ]
    .map(|c| c as f32);
    let nn = [normal[0] as f32, normal[1] as f32, normal[2] as f32];
    let len = dot(&nn, &nn).sqrt();
    let nn = if len > 0.0 && len.is_finite() {
        nn.map(|c| c / len)
    } else {
        [0.0, 0.0, 1.0]
    };
    (nn, packed, curvature)
}

/// Eigenvalues (ascending) of a symmetric 3×3 matrix and the unit eigenvector of
/// the smallest, in closed form (the trigonometric solution of the characteristic
/// cubic, O. K. Smith 1961; Eigen's `computeDirect`, which small_gicp uses): about
/// ten times cheaper than an iterative solver. The eigenvector is the longest
/// cross product of two rows of `A − λ₀ I`. `None` when that is not well defined
/// (the smallest eigenvalue repeated: a line, a blob, a single point) or the
/// input is not finite; the caller then asks the iterative solver.
fn smallest_eigen(cov: &Matrix3<f64>) -> Option<([f64; 3], Vector3<f64>)> {
    let scale = cov.amax();
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    let a = cov / scale;
    let m = a.trace() / 3.0;
    let k = a - Matrix3::identity() * m;
    let p = k.norm_squared() / 6.0;
    if !(p > 1e-20) {
        return None;
    }
    let sp = p.sqrt();
    let r = (k.determinant() / (2.0 * p * sp)).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let largest = m + 2.0 * sp * phi.cos();
    let smallest = m + 2.0 * sp * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    let middle = 3.0 * m - largest - smallest;
    let b = a - Matrix3::identity() * smallest;
    let rows = [0, 1, 2].map(|i| Vector3::new(b[(i, 0)], b[(i, 1)], b[(i, 2)]));
    let crosses = [
        rows[0].cross(&rows[1]),
        rows[0].cross(&rows[2]),
        rows[1].cross(&rows[2]),
    ];
    let best = crosses
        .iter()
        .max_by(|x, y| x.norm_squared().total_cmp(&y.norm_squared()))?;
    // |cross| ≈ (λ₁ − λ₀)(λ₂ − λ₀) in units of the scale: too small, and rounding picks the direction.
    let n2 = best.norm_squared();
    if !(n2 > 1e-12 && n2.is_finite()) {
        return None;
    }
    Some((
        [smallest * scale, middle * scale, largest * scale],
        best / n2.sqrt(),
    ))
}

/// [`smallest_eigen`] by nalgebra's iterative solver, for the cases it refuses.
fn iterative_eigen(cov: &Matrix3<f64>) -> ([f64; 3], Vector3<f64>) {
    let eig = SymmetricEigen::new(*cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    (
        order.map(|k| eig.eigenvalues[k]),
        eig.eigenvectors.column(order[0]).into_owned(),
    )
}

/// The GICP plane covariance of a point with unit normal `normal`: eigenvalues
/// (ε, 1, 1), smallest along the normal, i.e. `I − (1 − ε) n nᵀ` (unitless).
pub fn plane_covariance(normal: &[f32; 3], epsilon: f64) -> Matrix3<f64> {
    let n = Vector3::new(normal[0] as f64, normal[1] as f64, normal[2] as f64);
    Matrix3::identity() - (1.0 - epsilon) * n * n.transpose()
}

/// A packed covariance as a matrix.
pub fn unpack(c: &Covariance) -> Matrix3<f64> {
    let c = c.map(|v| v as f64);
    Matrix3::new(c[0], c[1], c[2], c[1], c[3], c[4], c[2], c[4], c[5])
}

fn dot(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_normals_face_viewpoint() {
        let pts: Vec<[f32; 3]> = (0..400)
            .map(|i| [(i % 20) as f32 * 0.01, (i / 20) as f32 * 0.01, 0.5])
            .collect();
        let tree = KdTree::build(&pts);
        let params = NormalParams {
            viewpoint: Some([0.0, 0.0, 0.0]),
            ..Default::default()
        };
        let shape = estimate(&pts, &tree, &params);
        for (n, c) in shape.normals.iter().zip(&shape.curvature) {
            assert!(
                (n[2] + 1.0).abs() < 1e-4,
                "normal {n:?} should face down towards the viewpoint"
            );
            assert!(*c < 1e-4);
        }
        let c = plane_covariance(&[0.0, 0.0, 1.0], 1e-3);
        assert!((c[(2, 2)] - 1e-3).abs() < 1e-12 && (c[(0, 0)] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn normals_face_outward_from_a_centre_else_one_fixed_side() {
        // A sphere of radius 0.3 m about (1, 2, 3): every normal outward.
        let c = [1.0f32, 2.0, 3.0];
        let mut rng = crate::rng::Rng::new(5);
        let pts: Vec<[f32; 3]> = (0..3000)
            .map(|_| {
                let v = Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()).normalize();
                [0, 1, 2].map(|k| c[k] + 0.3 * v[k] as f32)
            })
            .collect();
        let tree = KdTree::build(&pts);
        let outward = NormalParams {
            outward_from: Some(c),
            ..Default::default()
        };
        let shape = estimate(&pts, &tree, &outward);
        for (p, n) in pts.iter().zip(&shape.normals) {
            assert!(
                dot(n, &[p[0] - c[0], p[1] - c[1], p[2] - c[2]]) > 0.0,
                "{n:?} at {p:?}"
            );
        }
        // Without a viewpoint or a centre: the same side for every point,
        // whatever the eigen solver's sign.
        let shape = estimate(&pts, &tree, &NormalParams::default());
        assert!(shape.normals.iter().all(|n| dot(n, &CANONICAL_SIDE) >= 0.0));
    }

    #[test]
    fn closed_form_eigen_agrees_with_the_iterative_solver() {
        let mut rng = crate::rng::Rng::new(7);
        for case in 0..500 {
            // Random neighbourhoods from flat discs to blobs, at scales from 1 mm to 10 m.
            let scale = 10f64.powf(rng.range(-3.0, 1.0));
            let flat = [1.0, rng.range(0.0, 1.0), rng.range(0.0, 0.3)];
            let rot = nalgebra::UnitQuaternion::from_euler_angles(
                rng.range(-3.0, 3.0),
                rng.range(-3.0, 3.0),
                rng.range(-3.0, 3.0),
            );
            let pts: Vec<[f32; 3]> = (0..10)
                .map(|_| {
                    let v =
                        rot * Vector3::new(
                            rng.gaussian() * flat[0],
                            rng.gaussian() * flat[1],
                            rng.gaussian() * flat[2],
                        ) * scale;
                    [v.x as f32, v.y as f32, v.z as f32]
                })
                .collect();
            let (mut sum, mut outer) = (Vector3::zeros(), Matrix3::zeros());
            for p in &pts {
                let v = Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                sum += v;
                outer += v * v.transpose();
            }
            let mean = sum / 10.0;
            let cov = outer / 10.0 - mean * mean.transpose();
            let (want_l, want_n) = iterative_eigen(&cov);
            let Some((got_l, got_n)) = smallest_eigen(&cov) else {
                continue;
            };
            let top = want_l[2].abs().max(1e-300);
            for k in 0..3 {
                assert!(
                    (got_l[k] - want_l[k]).abs() < 1e-6 * top,
                    "case {case}: {got_l:?} vs {want_l:?}"
                );
            }
            // The direction is fixed up to sign when λ₀ is well apart from λ₁.
            if want_l[1] - want_l[0] > 1e-3 * top {
                let cos = got_n.dot(&want_n).abs();
                assert!(cos > 1.0 - 1e-6, "case {case}: {got_n:?} vs {want_n:?}");
            }
        }
    }

    #[test]
    fn closed_form_eigen_refuses_what_it_cannot_fix() {
        // A line: the two smallest eigenvalues are equal.
        let line = Vector3::new(1.0, 2.0, 3.0).normalize();
        assert!(smallest_eigen(&(line * line.transpose())).is_none());
        assert!(smallest_eigen(&Matrix3::identity()).is_none());
        assert!(smallest_eigen(&Matrix3::zeros()).is_none());
        assert!(smallest_eigen(&(Matrix3::identity() * f64::NAN)).is_none());
        // A line of points still gets a unit normal (from the iterative solver).
        let pts: Vec<[f32; 3]> = (0..10).map(|i| [i as f32 * 0.1, 0.0, 0.0]).collect();
        let (n, _, _) = shape_of(pts.iter());
        assert!(
            (dot(&n, &n) - 1.0).abs() < 1e-5 && n[0].abs() < 1e-5,
            "{n:?}"
        );
    }

    #[test]
    fn too_few_points_do_not_panic() {
        let pts = vec![[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0]];
        let tree = KdTree::build(&pts);
        let shape = estimate(&pts, &tree, &NormalParams::default());
        assert_eq!(shape.normals, vec![[0.0, 0.0, 1.0]; 2]);
        assert!(estimate(&[], &KdTree::build(&[]), &NormalParams::default())
            .normals
            .is_empty());
    }
}
