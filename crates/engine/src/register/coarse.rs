//! Coarse (global) registration by RANSAC over feature correspondences, and
//! yaw hypotheses from footprint directions.
//!
//! * 4-DOF upright mode: a hypothesis needs one correspondence plus the yaw
//!   between its two normals' horizontal parts (s = 1, so ~100 draws suffice
//!   where s = 3 needs ~50 000 at 5 % inliers: iterations ∝ 1/wˢ, Fischler &
//!   Bolles 1981). Where a normal is near vertical, a second correspondence
//!   gives the yaw from the horizontal direction between the two.
//! * 6-DOF mode: three correspondences, rejected early unless their edge
//!   lengths agree (PCL `SampleConsensusPrerejective`, Buch et al. ICRA 2013),
//!   then the rigid fit of Kabsch/Umeyama (Umeyama 1991).
//!
//! Each draw comes from `Rng::derive(seed, iteration)`, so draws run in
//! parallel and the result does not depend on the thread count. Hypotheses are
//! scored on the correspondences first (cheap); the best few are then scored
//! on a subsample of source points against the target's KD-tree.

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;

use crate::fit::icp::{self, Dof, IcpParams, IcpResult, Stage};
use crate::fit::prepared::{PreparedCloud, Pyramid};
use scan2twin_geom::rng::Rng;

/// Parameters of [`ransac`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoarseParams {
    /// 4-DOF (upright, default) or 6-DOF sampling.
    pub dof: Dof,
    /// Draws. Default 0 = by mode: 1 000 for 4-DOF, 50 000 for 6-DOF.
    pub iterations: usize,
    /// A correspondence or point within this distance is an inlier, metres. Default 0.1.
    pub inlier_distance_m: f64,
    /// 6-DOF prerejection: edge lengths must agree to this ratio. Default 0.9 (PCL).
    pub edge_similarity: f64,
    /// 4-DOF: a normal whose horizontal part is shorter than this gives no yaw. Default 0.3.
    pub min_horizontal_normal: f64,
    /// How many of the best correspondence-scored hypotheses are re-scored on points. Default 64.
    pub verify_hypotheses: usize,
    /// Source points (evenly strided) used for that re-scoring. Default 3 000.
    pub verify_points: usize,
    /// Seed of the draws. Default 0.
    pub seed: u64,
}

impl Default for CoarseParams {
    fn default() -> Self {
        CoarseParams {
            dof: Dof::Four,
            iterations: 0,
            inlier_distance_m: 0.1,
            edge_similarity: 0.9,
            min_horizontal_normal: 0.3,
            verify_hypotheses: 64,
            verify_points: 3000,
            seed: 0,
        }
    }
}

impl CoarseParams {
    fn draws(&self) -> usize {
        match (self.iterations, self.dof) {
            (0, Dof::Four) => 1_000,
            (0, Dof::Six) => 50_000,
            (n, _) => n,
        }
    }
}

/// The best hypothesis found.
#[derive(Debug, Clone, PartialEq)]
pub struct CoarseResult {
    /// Source local → target local.
    pub target_from_source: Isometry3<f64>,
    /// Correspondences within the inlier distance under this pose.
    pub correspondence_inliers: usize,
    /// Share of the verification points with a target point within the inlier distance.
    pub fitness: f64,
    /// RMS distance of those points, metres.
    pub rmse_m: f64,
    /// Hypotheses that passed prerejection and were scored.
    pub hypotheses: usize,
}

fn v3(p: &[f32; 3]) -> Vector3<f64> {
    Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

/// Rotation about z by `yaw` taking source point `ps` onto target point `pt`.
fn upright_pose(yaw: f64, ps: &Vector3<f64>, pt: &Vector3<f64>) -> Isometry3<f64> {
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    Isometry3::from_parts(Translation3::from(pt - rot * ps), rot)
}

/// Least-squares rigid transform mapping `src` onto `dst` (Kabsch/Umeyama, no scale).
pub fn kabsch(src: &[Vector3<f64>], dst: &[Vector3<f64>]) -> Option<Isometry3<f64>> {
    if src.len() < 3 || src.len() != dst.len() {
        return None;
    }
    let n = src.len() as f64;
    let cs = src.iter().sum::<Vector3<f64>>() / n;
    let cd = dst.iter().sum::<Vector3<f64>>() / n;
    let mut h = Matrix3::zeros();
    for (s, d) in src.iter().zip(dst) {
        h += (s - cs) * (d - cd).transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut d = Matrix3::identity();
    if (vt.transpose() * u.transpose()).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = vt.transpose() * d * u.transpose();
    let rot = UnitQuaternion::from_matrix(&r);
    let t = cd - rot * cs;
    t.iter()
        .all(|v| v.is_finite())
        .then(|| Isometry3::from_parts(Translation3::from(t), rot))
}

/// Hypotheses of one draw (4-DOF gives two: the normals' yaw and yaw + π, for
/// normals whose sign the two clouds disagree on).
fn hypotheses(
    draw: usize,
    source: &PreparedCloud,
    target: &PreparedCloud,
    corrs: &[(usize, usize)],
    p: &CoarseParams,
) -> Vec<Isometry3<f64>> {
    let mut rng = Rng::derive(p.seed, draw as u64);
    let n = corrs.len();
    let pick = |rng: &mut Rng| corrs[rng.below(n)];
    match p.dof {
        Dof::Four => {
            let (i, j) = pick(&mut rng);
            let (ps, pt) = (v3(&source.points[i]), v3(&target.points[j]));
            let (ns, nt) = (v3(&source.normals[i]), v3(&target.normals[j]));
            let hs = (ns.x * ns.x + ns.y * ns.y).sqrt();
            let ht = (nt.x * nt.x + nt.y * nt.y).sqrt();
            let yaw = if hs >= p.min_horizontal_normal && ht >= p.min_horizontal_normal {
                nt.y.atan2(nt.x) - ns.y.atan2(ns.x)
            } else {
                let (i2, j2) = pick(&mut rng);
                let ds = v3(&source.points[i2]) - ps;
                let dt = v3(&target.points[j2]) - pt;
                let (ls, lt) = (ds.xy().norm(), dt.xy().norm());
                let min_len = 2.0 * p.inlier_distance_m;
                if ls < min_len
                    || lt < min_len
                    || (ls - lt).abs() > (1.0 - p.edge_similarity) * ls.max(lt)
                {
                    return Vec::new();
                }
                dt.y.atan2(dt.x) - ds.y.atan2(ds.x)
            };
            vec![
                upright_pose(yaw, &ps, &pt),
                upright_pose(yaw + std::f64::consts::PI, &ps, &pt),
            ]
        }
        Dof::Six => {
            let picks = [pick(&mut rng), pick(&mut rng), pick(&mut rng)];
            let s: Vec<Vector3<f64>> = picks.iter().map(|c| v3(&source.points[c.0])).collect();
            let t: Vec<Vector3<f64>> = picks.iter().map(|c| v3(&target.points[c.1])).collect();
            for (a, b) in [(0, 1), (1, 2), (0, 2)] {
                let (ls, lt) = ((s[a] - s[b]).norm(), (t[a] - t[b]).norm());
                if ls < p.inlier_distance_m
                    || (ls - lt).abs() > (1.0 - p.edge_similarity) * ls.max(lt)
                {
                    return Vec::new();
                }
            }
            // Reject nearly collinear triples: the rotation about their line is free.
            let area = (s[1] - s[0]).cross(&(s[2] - s[0])).norm();
            if area < p.inlier_distance_m * p.inlier_distance_m {
                return Vec::new();
            }
            kabsch(&s, &t).into_iter().collect()
        }
    }
}

/// RANSAC over `corrs` (`(source index, target index)`). `None` when there are
/// no correspondences or no hypothesis survives.
pub fn ransac(
    source: &PreparedCloud,
    target: &PreparedCloud,
    corrs: &[(usize, usize)],
    params: &CoarseParams,
) -> Option<CoarseResult> {
    let corrs: Vec<(usize, usize)> = corrs
        .iter()
        .copied()
        .filter(|&(i, j)| i < source.len() && j < target.len())
        .collect();
    let needed = if params.dof == Dof::Six { 3 } else { 1 };
    if corrs.len() < needed {
        return None;
    }
    let inlier_sq = params.inlier_distance_m * params.inlier_distance_m;
    let src: Vec<Vector3<f64>> = corrs.iter().map(|c| v3(&source.points[c.0])).collect();
    let dst: Vec<Vector3<f64>> = corrs.iter().map(|c| v3(&target.points[c.1])).collect();
    // (correspondence inliers, draw, hypothesis within the draw, pose)
    let mut scored: Vec<(usize, usize, usize, Isometry3<f64>)> = (0..params.draws())
        .into_par_iter()
        .flat_map_iter(|draw| {
            hypotheses(draw, source, target, &corrs, params)
                .into_iter()
                .enumerate()
                .map(move |(k, pose)| (draw, k, pose))
        })
        .map(|(draw, k, pose)| {
            let rot = pose.rotation.to_rotation_matrix().into_inner();
            let t = pose.translation.vector;
            let count = src
                .iter()
                .zip(&dst)
                .filter(|(s, d)| (rot * *s + t - *d).norm_squared() <= inlier_sq)
                .count();
            (count, draw, k, pose)
        })
        .collect();
    let hypotheses = scored.len();
    scored.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    scored.truncate(params.verify_hypotheses.max(1));
    let stride = (source.len() / params.verify_points.max(1)).max(1);
    let sample: Vec<[f32; 3]> = source.points.iter().step_by(stride).copied().collect();
    let verified: Vec<CoarseResult> = scored
        .par_iter()
        .map(|&(count, _, _, pose)| {
            let (fitness, rmse_m) = icp::evaluate(&sample, target, &pose, params.inlier_distance_m);
            CoarseResult {
                target_from_source: pose,
                correspondence_inliers: count,
                fitness,
                rmse_m,
                hypotheses,
            }
        })
        .collect();
    // Highest point fitness wins; ties go to the better correspondence score, then to
    // the earlier draw (the order of `verified`), so the choice is deterministic.
    let mut best: Option<CoarseResult> = None;
    for r in verified {
        let better = match &best {
            None => true,
            Some(b) => r.fitness > b.fitness + 1e-12,
        };
        if better {
            best = Some(r);
        }
    }
    best
}

/// Principal direction of the points' horizontal footprint, radians in (−π/2, π/2];
/// `None` for fewer than 3 points or an isotropic footprint.
pub fn footprint_yaw(points: &[[f32; 3]]) -> Option<f64> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p[0] as f64, a.1 + p[1] as f64));
    let (mx, my) = (mx / n, my / n);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let (dx, dy) = (p[0] as f64 - mx, p[1] as f64 - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let anisotropy = ((sxx - syy).powi(2) + 4.0 * sxy * sxy).sqrt();
    (anisotropy > 1e-9 * (sxx + syy)).then(|| 0.5 * (2.0 * sxy).atan2(sxx - syy))
}

/// Yaw candidates turning the source footprint onto the target's: the
/// difference of principal directions plus k·90°, k = 0..3 (a footprint's axis
/// has no sign, and a near-square one may swap axes). Four evenly spaced yaws
/// when either footprint has no principal direction.
pub fn yaw_candidates(source: &[[f32; 3]], target: &[[f32; 3]]) -> Vec<f64> {
    let base = match (footprint_yaw(source), footprint_yaw(target)) {
        (Some(s), Some(t)) => t - s,
        _ => 0.0,
    };
    (0..4)
        .map(|k| base + k as f64 * std::f64::consts::FRAC_PI_2)
        .collect()
}

fn centroid(points: &[[f32; 3]]) -> Vector3<f64> {
    let n = points.len().max(1) as f64;
    points.iter().map(v3).sum::<Vector3<f64>>() / n
}

/// Evaluates each yaw by coarse-to-fine ICP from "source centroid on target
/// centroid, turned by yaw" and returns the best (highest fitness, then lowest
/// RMSE, then first in `yaws`), with its yaw. `None` for no yaws or empty pyramids.
pub fn best_yaw_by_icp(
    source: &Pyramid,
    target: &Pyramid,
    stages: &[Stage],
    yaws: &[f64],
    params: &IcpParams,
) -> Option<(f64, IcpResult)> {
    let (s0, t0) = (source.levels.first()?, target.levels.first()?);
    if s0.is_empty() || t0.is_empty() {
        return None;
    }
    let (cs, ct) = (centroid(&s0.points), centroid(&t0.points));
    let results: Vec<(f64, IcpResult)> = yaws
        .par_iter()
        .map(|&yaw| {
            let init = upright_pose(yaw, &cs, &ct);
            (
                yaw,
                icp::align_multiscale(source, target, stages, &init, params),
            )
        })
        .collect();
    let mut best: Option<(f64, IcpResult)> = None;
    for (yaw, r) in results {
        let better = match &best {
            None => true,
            Some((_, b)) => {
                r.fitness > b.fitness + 1e-9
                    || (r.fitness > b.fitness - 1e-9 && r.rmse_m < b.rmse_m)
            }
        };
        if better {
            best = Some((yaw, r));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::features::{correspondences, fpfh, FpfhParams, MatchParams};
    use crate::fit::icp::pose_error;
    use crate::fit::icp::tests::{l_shape, transform};
    use crate::fit::prepared::PrepareParams;
    use nalgebra::Point3;
    use scan2twin_geom::cloud::normals::NormalParams;

    fn run(dof: Dof, pose: Isometry3<f64>) -> (f64, f64, CoarseResult) {
        let target_pts = l_shape(8000, 31);
        let source_pts = transform(&l_shape(8000, 32), &pose.inverse());
        // Viewpoints above the object, moving with it: consistent normal signs.
        let vp_t = [1.0f32, 1.0, 5.0];
        let q = pose.inverse() * Point3::new(1.0, 1.0, 5.0);
        let vp_s = [q.x as f32, q.y as f32, q.z as f32];
        let prep = |v| PrepareParams {
            voxel_m: 0.05,
            normals: NormalParams {
                viewpoint: Some(v),
                k_neighbours: 15,
                ..Default::default()
            },
            ..Default::default()
        };
        let s = PreparedCloud::new(&source_pts, None, &prep(vp_s));
        let t = PreparedCloud::new(&target_pts, None, &prep(vp_t));
        let fp = FpfhParams {
            radius_m: 0.25,
            max_neighbours: 100,
        };
        let corrs = correspondences(&fpfh(&s, &fp), &fpfh(&t, &fp), &MatchParams::default());
        let p = CoarseParams {
            dof,
            inlier_distance_m: 0.08,
            ..Default::default()
        };
        let r = ransac(&s, &t, &corrs, &p).expect("a hypothesis");
        let (deg, m) = pose_error(&r.target_from_source, &pose);
        (deg, m, r)
    }

    #[test]
    fn ransac_4dof_finds_large_yaw() {
        let pose = Isometry3::from_parts(
            Translation3::new(3.0, -2.0, 0.1),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 2.3),
        );
        let (deg, m, r) = run(Dof::Four, pose);
        assert!(deg < 5.0 && m < 0.15, "{deg}° {m} m {r:?}");
    }

    #[test]
    fn ransac_6dof_finds_any_rotation() {
        let pose = Isometry3::from_parts(
            Translation3::new(1.0, 0.5, -0.4),
            UnitQuaternion::from_euler_angles(1.1, -0.6, 2.0),
        );
        let (deg, m, r) = run(Dof::Six, pose);
        assert!(deg < 5.0 && m < 0.15, "{deg}° {m} m {r:?}");
    }

    #[test]
    fn ransac_is_deterministic_and_handles_no_input() {
        let prep = PrepareParams::default();
        let a = PreparedCloud::new(&l_shape(2000, 1), None, &prep);
        assert!(ransac(&a, &a, &[], &CoarseParams::default()).is_none());
        let corrs: Vec<(usize, usize)> = (0..a.len()).step_by(7).map(|i| (i, i)).collect();
        let p = CoarseParams {
            dof: Dof::Six,
            iterations: 2000,
            ..Default::default()
        };
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| ransac(&a, &a, &corrs, &p));
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(|| ransac(&a, &a, &corrs, &p));
        assert_eq!(one, two);
    }

    #[test]
    fn yaw_helper_recovers_turn() {
        let pts = l_shape(6000, 41);
        let pose = Isometry3::from_parts(
            Translation3::new(0.4, 0.3, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 1.2),
        );
        let moved = transform(&pts, &pose.inverse());
        let prep = PrepareParams::default();
        let stages = [
            Stage {
                voxel_m: 0.1,
                max_distance_m: 0.5,
            },
            Stage {
                voxel_m: 0.05,
                max_distance_m: 0.2,
            },
        ];
        let vs: Vec<f32> = stages.iter().map(|s| s.voxel_m).collect();
        let s = Pyramid::build(&moved, None, &vs, &prep);
        let t = Pyramid::build(&pts, None, &vs, &prep);
        let yaws = yaw_candidates(&moved, &pts);
        let (_, r) = best_yaw_by_icp(
            &s,
            &t,
            &stages,
            &yaws,
            &IcpParams {
                dof: Dof::Four,
                ..Default::default()
            },
        )
        .unwrap();
        let (deg, m) = pose_error(&r.target_from_source, &pose);
        assert!(deg < 0.5 && m < 0.02, "{deg}° {m} m");
        assert!(footprint_yaw(&[]).is_none());
    }
}
