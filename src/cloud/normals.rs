//! Per-point local shape from the k nearest neighbours: PCA normals and
//! covariances, and the plane-like covariances GICP uses.
//!
//! The normal is the eigenvector of the neighbourhood covariance with the
//! smallest eigenvalue (Hoppe et al. 1992; PCL `NormalEstimation`), flipped to
//! face a viewpoint when one is given. For Generalized-ICP (Segal, Hähnel and
//! Thrun, "Generalized-ICP", RSS 2009, §III-B) every surface point is modelled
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
}

impl Default for NormalParams {
    fn default() -> Self {
        NormalParams {
            k_neighbours: 10,
            max_radius_m: f32::INFINITY,
            viewpoint: None,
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
/// (which must have been built from `points`). Parallel; each point's result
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
            let normal = match params.viewpoint {
                Some(v) if dot(&normal, &[v[0] - p[0], v[1] - p[1], v[2] - p[2]]) < 0.0 => {
                    normal.map(|c| -c)
                }
                _ => normal,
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
    let eig = SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let normal = eig.eigenvectors.column(order[0]);
    let total: f64 = eig.eigenvalues.iter().map(|l| l.max(0.0)).sum();
    let curvature = if total > 0.0 {
        (eig.eigenvalues[order[0]].max(0.0) / total) as f32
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
