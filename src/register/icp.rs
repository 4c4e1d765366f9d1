//! Fine registration: point-to-plane ICP and Generalized-ICP with a robust
//! kernel, coarse to fine, in 6 or 4 degrees of freedom.
//!
//! * Point-to-plane (Chen & Medioni 1992; linearised as in Low 2004): minimise
//!   Σ w·(nᵢ·(T pᵢ − qᵢ))², Jacobian `[(T p × n)ᵀ, nᵀ]` for a left perturbation.
//! * GICP (Segal, Hähnel, Thrun, RSS 2009, eq. 2): minimise
//!   Σ w·dᵢᵀ (C_qᵢ + R C_pᵢ Rᵀ)⁻¹ dᵢ with dᵢ = qᵢ − T pᵢ and plane covariances
//!   (ε, 1, 1) (see [`crate::cloud::normals::plane_covariance`]), solved by
//!   Gauss–Newton on SE(3) like small_gicp.
//! * Robust kernel by iteratively reweighted least squares on the Euclidean
//!   correspondence distance (Geman–McClure as KISS-ICP, or Huber).
//! * 4-DOF mode (upright machines): only yaw about world z and translation are
//!   free; the Gauss–Newton system is restricted to those four columns.
//!
//! Correspondences are the nearest target point within the stage's maximum
//! distance, via the target's reusable KD-tree. Sums over points run on rayon in
//! fixed-size chunks combined in chunk order, so the result does not depend on
//! the thread count. Degenerate input (too few points or correspondences, a
//! singular system) returns the initial guess with `degenerate = true`,
//! as KISS-ICP does, rather than an error.

use nalgebra::{
    Isometry3, Matrix3, Matrix4, Matrix6, Translation3, UnitQuaternion, Vector3, Vector6,
};
use rayon::prelude::*;

use super::prepared::{PreparedCloud, Pyramid};

/// Points per parallel chunk; fixed so that the reduction order is too.
const CHUNK: usize = 256;

/// Which error ICP minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    PointToPlane,
    Gicp,
}

/// Which motions are free; in settings files the number 4 or 6.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "u8", into = "u8")]
pub enum Dof {
    /// x, y, z and yaw about z: upright machines on a floor.
    Four,
    /// Any rigid motion.
    Six,
}

impl TryFrom<u8> for Dof {
    type Error = String;
    fn try_from(n: u8) -> Result<Self, String> {
        match n {
            4 => Ok(Dof::Four),
            6 => Ok(Dof::Six),
            _ => Err(format!("dof must be 4 or 6, not {n}")),
        }
    }
}

impl From<Dof> for u8 {
    fn from(d: Dof) -> u8 {
        match d {
            Dof::Four => 4,
            Dof::Six => 6,
        }
    }
}

/// Robust kernel on the Euclidean correspondence distance, with its scale as a
/// share of the stage's maximum correspondence distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kernel {
    None,
    /// Huber: weight 1 up to the scale, then scale/|e|.
    Huber {
        scale_share: f64,
    },
    /// Geman–McClure: weight (k² / (k² + e²))², as KISS-ICP.
    GemanMcClure {
        scale_share: f64,
    },
}

impl Kernel {
    fn weight(&self, distance_m: f64, max_distance_m: f64) -> f64 {
        match *self {
            Kernel::None => 1.0,
            Kernel::Huber { scale_share } => {
                let k = scale_share * max_distance_m;
                if distance_m <= k {
                    1.0
                } else {
                    k / distance_m
                }
            }
            Kernel::GemanMcClure { scale_share } => {
                let k2 = (scale_share * max_distance_m).powi(2);
                let s = k2 / (k2 + distance_m * distance_m);
                s * s
            }
        }
    }
}

/// Parameters of one ICP run at one resolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpParams {
    /// Default GICP.
    pub method: Method,
    /// Default six.
    pub dof: Dof,
    /// Default Geman–McClure with scale = ⅓ of the maximum distance.
    pub kernel: Kernel,
    /// Correspondences farther apart are ignored, metres. Default 1.0 (small_gicp's).
    pub max_distance_m: f64,
    /// Default 30.
    pub max_iterations: usize,
    /// Converged once an update moves less than this, metres. Default 1e-4.
    pub translation_tolerance_m: f64,
    /// … and turns less than this, radians. Default 1e-4 (0.006°).
    pub rotation_tolerance_rad: f64,
    /// … or once an update moves the source's points by less than this share of
    /// the target's voxel (its centroid's shift plus the turn times the source's
    /// RMS radius): a tolerance that follows the resolution, so a coarse level
    /// stops after two or three iterations as small_gicp does, and a fine one
    /// still polishes to a small share of its voxel. 0 turns it off. Default 0
    /// (off); [`crate::register::pairwise`] and tracking set it (see
    /// [`TOLERANCE_VOXELS`]).
    pub tolerance_voxels: f64,
    /// GICP plane covariance ε (eigenvalue along the normal). Default 1e-3 (small_gicp).
    pub gicp_epsilon: f64,
    /// Fewer source points or correspondences than this is degenerate. Default 6.
    pub min_correspondences: usize,
}

impl Default for IcpParams {
    fn default() -> Self {
        IcpParams {
            method: Method::Gicp,
            dof: Dof::Six,
            kernel: Kernel::GemanMcClure {
                scale_share: 1.0 / 3.0,
            },
            max_distance_m: 1.0,
            max_iterations: 30,
            translation_tolerance_m: 1e-4,
            rotation_tolerance_rad: 1e-4,
            tolerance_voxels: 0.0,
            gicp_epsilon: 1e-3,
            min_correspondences: 6,
        }
    }
}

/// The voxel-relative tolerance ([`IcpParams::tolerance_voxels`]) where it is
/// on: an update that moves the source by less than 5 % of a voxel. At small_gicp's
/// 25 cm voxels that is 1.25 cm of motion (its own criterion is 1 mm and 0.1°,
/// 1.3 cm at the pair's 7.5 m radius); at tracking's 2 cm fine level, 1 mm.
pub const TOLERANCE_VOXELS: f64 = 0.05;

/// One stage of a coarse-to-fine schedule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stage {
    pub voxel_m: f32,
    pub max_distance_m: f64,
}

/// The outcome of an ICP run.
#[derive(Debug, Clone, PartialEq)]
pub struct IcpResult {
    /// Maps source local coordinates onto target local coordinates.
    pub target_from_source: Isometry3<f64>,
    /// Root mean square distance of source points to their nearest target point,
    /// over those within `max_distance_m`, metres.
    pub rmse_m: f64,
    /// Share of source points with a target point within `max_distance_m`.
    pub fitness: f64,
    /// Gauss–Newton iterations done (summed over stages for multi-scale).
    pub iterations: usize,
    /// An update fell below both tolerances before the iteration limit.
    pub converged: bool,
    /// Too few points or correspondences, or a singular system: the transform is the
    /// best one reached before that (the initial guess if it happened at once).
    pub degenerate: bool,
}

/// Per-chunk sums of the Gauss–Newton system.
#[derive(Clone, Copy)]
struct Sums {
    h: Matrix6<f64>,
    b: Vector6<f64>,
    count: usize,
}

impl Sums {
    fn zero() -> Self {
        Sums {
            h: Matrix6::zeros(),
            b: Vector6::zeros(),
            count: 0,
        }
    }
    fn add(mut self, o: &Sums) -> Self {
        self.h += o.h;
        self.b += o.b;
        self.count += o.count;
        self
    }
}

fn to_v(p: &[f32; 3]) -> Vector3<f64> {
    Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Builds the linear system at `pose`.
fn linearise(
    source: &PreparedCloud,
    target: &PreparedCloud,
    pose: &Isometry3<f64>,
    p: &IcpParams,
) -> Sums {
    let rot = pose.rotation.to_rotation_matrix().into_inner();
    let t = pose.translation.vector;
    let max_d = p.max_distance_m as f32;
    let eps = p.gicp_epsilon;
    let partial: Vec<Sums> = source
        .points
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut s = Sums::zero();
            for (k, sp) in chunk.iter().enumerate() {
                let i = c * CHUNK + k;
                let q = rot * to_v(sp) + t;
                let qf = [q.x as f32, q.y as f32, q.z as f32];
                let Some(nb) = target.tree.nearest_within(&qf, max_d) else {
                    continue;
                };
                let y = to_v(&target.points[nb.index]);
                let d = y - q;
                let w = p.kernel.weight(d.norm(), p.max_distance_m);
                let nt = to_v(&target.normals[nb.index]);
                match p.method {
                    Method::PointToPlane => {
                        // r = nᵀ(q − y), J = [(q × n)ᵀ, nᵀ]
                        let r = -nt.dot(&d);
                        let qxn = q.cross(&nt);
                        let j = Vector6::new(qxn.x, qxn.y, qxn.z, nt.x, nt.y, nt.z);
                        s.h += w * j * j.transpose();
                        s.b += w * r * j;
                    }
                    Method::Gicp => {
                        // r = y − q; dr/dξ = [[q]×, −I]; M = (C_y + R C_p Rᵀ)⁻¹
                        let ns = rot * to_v(&source.normals[i]);
                        let c = Matrix3::identity() * 2.0
                            - (1.0 - eps) * (nt * nt.transpose() + ns * ns.transpose());
                        let Some(m) = c.try_inverse() else { continue };
                        let qx = skew(&q);
                        let mut j = nalgebra::Matrix3x6::<f64>::zeros();
                        j.fixed_view_mut::<3, 3>(0, 0).copy_from(&qx);
                        j.fixed_view_mut::<3, 3>(0, 3)
                            .copy_from(&(-Matrix3::identity()));
                        let jt_m = j.transpose() * m;
                        s.h += w * jt_m * j;
                        s.b += w * jt_m * d;
                    }
                }
                s.count += 1;
            }
            s
        })
        .collect();
    partial.iter().fold(Sums::zero(), |a, b| a.add(b))
}

/// Solves H δ = −b in the free coordinates; `None` when singular.
fn solve(sums: &Sums, dof: Dof) -> Option<Vector6<f64>> {
    match dof {
        Dof::Six => {
            let h = sums.h + Matrix6::identity() * 1e-9 * sums.h.trace().max(1e-12);
            let x = h.cholesky()?.solve(&(-sums.b));
            x.iter().all(|v| v.is_finite()).then_some(x)
        }
        Dof::Four => {
            let idx = [2usize, 3, 4, 5];
            let h4 = nalgebra::Matrix4::from_fn(|r, c| sums.h[(idx[r], idx[c])]);
            let b4 = nalgebra::Vector4::from_fn(|r, _| sums.b[idx[r]]);
            let h4 = h4 + Matrix4::identity() * 1e-9 * h4.trace().max(1e-12);
            let x4 = h4.cholesky()?.solve(&(-b4));
            let x = Vector6::new(0.0, 0.0, x4[0], x4[1], x4[2], x4[3]);
            x.iter().all(|v| v.is_finite()).then_some(x)
        }
    }
}

/// Share of `source` points (under `pose`) with a target point within
/// `max_distance_m`, and the RMS of those distances. (0, 0) on empty input.
pub fn evaluate(
    source: &[[f32; 3]],
    target: &PreparedCloud,
    pose: &Isometry3<f64>,
    max_distance_m: f64,
) -> (f64, f64) {
    if source.is_empty() {
        return (0.0, 0.0);
    }
    let rot = pose.rotation.to_rotation_matrix().into_inner();
    let t = pose.translation.vector;
    let max_d = max_distance_m as f32;
    let partial: Vec<(usize, f64)> = source
        .par_chunks(CHUNK)
        .map(|chunk| {
            let mut n = 0usize;
            let mut sq = 0.0f64;
            for sp in chunk {
                let q = rot * to_v(sp) + t;
                if let Some(nb) = target
                    .tree
                    .nearest_within(&[q.x as f32, q.y as f32, q.z as f32], max_d)
                {
                    n += 1;
                    sq += nb.distance_sq_m2 as f64;
                }
            }
            (n, sq)
        })
        .collect();
    let (n, sq) = partial
        .iter()
        .fold((0usize, 0.0f64), |a, b| (a.0 + b.0, a.1 + b.1));
    let rmse = if n > 0 { (sq / n as f64).sqrt() } else { 0.0 };
    (n as f64 / source.len() as f64, rmse)
}

/// The centroid of `points` and their RMS distance from it (zeros when empty).
fn centroid_and_radius(points: &[[f32; 3]]) -> (Vector3<f64>, f64) {
    if points.is_empty() {
        return (Vector3::zeros(), 0.0);
    }
    let n = points.len() as f64;
    let c = points.iter().map(to_v).sum::<Vector3<f64>>() / n;
    let sq: f64 = points.iter().map(|p| (to_v(p) - c).norm_squared()).sum();
    (c, (sq / n).sqrt())
}

/// When ICP stops: both absolute tolerances met, or the update moved the
/// source by less than [`IcpParams::tolerance_voxels`] of the target's voxel.
struct Convergence {
    centroid: Vector3<f64>,
    radius_m: f64,
    relative_m: f64,
}

impl Convergence {
    fn new(source: &PreparedCloud, target: &PreparedCloud, p: &IcpParams) -> Self {
        let (centroid, radius_m) = centroid_and_radius(&source.points);
        let voxel_m = target.voxel_m as f64;
        Convergence {
            centroid,
            radius_m,
            relative_m: if voxel_m.is_finite() && voxel_m > 0.0 {
                p.tolerance_voxels.max(0.0) * voxel_m
            } else {
                0.0
            },
        }
    }

    /// `pose` is the pose before the update (ω, v) was applied.
    fn reached(
        &self,
        pose: &Isometry3<f64>,
        omega: &Vector3<f64>,
        v: &Vector3<f64>,
        p: &IcpParams,
    ) -> bool {
        if v.norm() < p.translation_tolerance_m && omega.norm() < p.rotation_tolerance_rad {
            return true;
        }
        // A left update moves a point q by about v + ω × q.
        let c = pose * nalgebra::Point3::from(self.centroid);
        let moved_m = (v + omega.cross(&c.coords)).norm() + omega.norm() * self.radius_m;
        moved_m < self.relative_m
    }
}

/// ICP at one resolution from `initial` (target_from_source in local coordinates).
pub fn align(
    source: &PreparedCloud,
    target: &PreparedCloud,
    initial: &Isometry3<f64>,
    params: &IcpParams,
) -> IcpResult {
    let mut result = align_unscored(source, target, initial, params);
    let (fitness, rmse_m) = evaluate(
        &source.points,
        target,
        &result.target_from_source,
        params.max_distance_m,
    );
    result.fitness = fitness;
    result.rmse_m = rmse_m;
    result
}

/// [`align`] without the closing pass that measures fitness and RMSE (both
/// left 0): for callers that score the pose their own way, as refinement does.
pub fn align_unscored(
    source: &PreparedCloud,
    target: &PreparedCloud,
    initial: &Isometry3<f64>,
    params: &IcpParams,
) -> IcpResult {
    let mut pose = *initial;
    let mut iterations = 0;
    let mut converged = false;
    let mut degenerate =
        source.len() < params.min_correspondences || target.len() < params.min_correspondences;
    let convergence = Convergence::new(source, target, params);
    while !degenerate && iterations < params.max_iterations {
        let sums = linearise(source, target, &pose, params);
        if sums.count < params.min_correspondences {
            degenerate = true;
            break;
        }
        let Some(delta) = solve(&sums, params.dof) else {
            degenerate = true;
            break;
        };
        iterations += 1;
        let omega = Vector3::new(delta[0], delta[1], delta[2]);
        let v = Vector3::new(delta[3], delta[4], delta[5]);
        let update = Isometry3::from_parts(
            Translation3::from(v),
            UnitQuaternion::from_scaled_axis(omega),
        );
        let reached = convergence.reached(&pose, &omega, &v, params);
        pose = update * pose;
        if reached {
            converged = true;
            break;
        }
    }
    IcpResult {
        target_from_source: pose,
        rmse_m: 0.0,
        fitness: 0.0,
        iterations,
        converged,
        degenerate,
    }
}

/// Coarse-to-fine ICP: stage `i` aligns `source.levels[i]` to `target.levels[i]`
/// with `stages[i].max_distance_m`, starting where stage `i − 1` ended. A stage
/// that comes out degenerate keeps the previous pose and the next stage goes on.
pub fn align_multiscale(
    source: &Pyramid,
    target: &Pyramid,
    stages: &[Stage],
    initial: &Isometry3<f64>,
    params: &IcpParams,
) -> IcpResult {
    let mut result = IcpResult {
        target_from_source: *initial,
        rmse_m: 0.0,
        fitness: 0.0,
        iterations: 0,
        converged: false,
        degenerate: true,
    };
    let mut iterations = 0;
    for ((s, t), stage) in source.levels.iter().zip(&target.levels).zip(stages) {
        let p = IcpParams {
            max_distance_m: stage.max_distance_m,
            ..*params
        };
        let r = align(s, t, &result.target_from_source, &p);
        iterations += r.iterations;
        result = r;
    }
    result.iterations = iterations;
    result
}

/// Rotation angle (degrees) and translation (metres) between two poses.
pub fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let d = a.inverse() * b;
    (
        d.rotation.angle().to_degrees(),
        (a.translation.vector - b.translation.vector).norm(),
    )
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::register::prepared::PrepareParams;
    use crate::rng::Rng;

    /// Points on the surface of an L made of two boxes plus a small off-centre
    /// box on top: no symmetry, planes in all three directions.
    pub(crate) fn l_shape(n: usize, seed: u64) -> Vec<[f32; 3]> {
        let boxes = [
            ([0.0, 0.0, 0.0], [2.0, 0.6, 1.0]),
            ([0.0, 0.6, 0.0], [0.7, 1.8, 1.0]),
            ([1.2, 0.1, 1.0], [1.6, 0.4, 1.5]),
        ];
        let mut rng = Rng::new(seed);
        let mut out = Vec::with_capacity(n);
        while out.len() < n {
            let (lo, hi): ([f64; 3], [f64; 3]) = boxes[rng.below(3)];
            let face = rng.below(6);
            let axis = face / 2;
            let mut p = [0.0; 3];
            for a in 0..3 {
                p[a] = rng.range(lo[a], hi[a]);
            }
            p[axis] = if face.is_multiple_of(2) {
                lo[axis]
            } else {
                hi[axis]
            };
            out.push(p.map(|c| c as f32));
        }
        out
    }

    pub(crate) fn transform(points: &[[f32; 3]], pose: &Isometry3<f64>) -> Vec<[f32; 3]> {
        points
            .iter()
            .map(|p| {
                let q = pose * nalgebra::Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                [q.x as f32, q.y as f32, q.z as f32]
            })
            .collect()
    }

    fn random_pose(
        rng: &mut Rng,
        max_angle_deg: f64,
        max_shift_m: f64,
        upright: bool,
    ) -> Isometry3<f64> {
        let axis = if upright {
            Vector3::z()
        } else {
            Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()).normalize()
        };
        let angle = rng.range(-max_angle_deg, max_angle_deg).to_radians();
        let t = Vector3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        ) * max_shift_m;
        Isometry3::from_parts(
            Translation3::from(t),
            UnitQuaternion::from_scaled_axis(axis * angle),
        )
    }

    fn check(method: Method, dof: Dof, noise_m: f64, seed: u64) {
        let mut rng = Rng::new(seed);
        let target_pts = l_shape(6000, seed);
        let truth = random_pose(&mut rng, 15.0, 0.2, dof == Dof::Four);
        // source = truth⁻¹ · target, sampled independently, with noise
        let mut source_pts = transform(&l_shape(6000, seed + 100), &truth.inverse());
        for p in &mut source_pts {
            for c in p.iter_mut() {
                *c += (rng.gaussian() * noise_m) as f32;
            }
        }
        let prep = PrepareParams {
            voxel_m: 0.05,
            ..Default::default()
        };
        let source = PreparedCloud::new(&source_pts, None, &prep);
        let target = PreparedCloud::new(&target_pts, None, &prep);
        let params = IcpParams {
            method,
            dof,
            max_distance_m: 0.5,
            ..Default::default()
        };
        let r = align(&source, &target, &Isometry3::identity(), &params);
        let (deg, m) = pose_error(&r.target_from_source, &truth);
        assert!(!r.degenerate);
        assert!(
            deg < 0.3 && m < 0.01,
            "{method:?} {dof:?} noise {noise_m}: {deg}° {m} m, {r:?}"
        );
        assert!(r.fitness > 0.95, "{r:?}");
    }

    #[test]
    fn gicp_recovers_rigid_transform_6dof() {
        check(Method::Gicp, Dof::Six, 0.0, 1);
    }

    #[test]
    fn point_to_plane_recovers_rigid_transform_6dof() {
        check(Method::PointToPlane, Dof::Six, 0.0, 2);
    }

    #[test]
    fn gicp_and_point_to_plane_recover_4dof() {
        check(Method::Gicp, Dof::Four, 0.0, 3);
        check(Method::PointToPlane, Dof::Four, 0.0, 4);
    }

    #[test]
    fn robust_to_noise() {
        check(Method::Gicp, Dof::Six, 0.005, 5);
        check(Method::PointToPlane, Dof::Six, 0.005, 6);
    }

    #[test]
    fn four_dof_keeps_upright() {
        let pts = l_shape(3000, 9);
        let prep = PrepareParams {
            voxel_m: 0.05,
            ..Default::default()
        };
        let target = PreparedCloud::new(&pts, None, &prep);
        let tilt = Isometry3::from_parts(
            Translation3::new(0.05, 0.0, 0.0),
            UnitQuaternion::from_euler_angles(0.05, 0.0, 0.1),
        );
        let source = PreparedCloud::new(&transform(&pts, &tilt), None, &prep);
        let p = IcpParams {
            dof: Dof::Four,
            max_distance_m: 0.5,
            ..Default::default()
        };
        let r = align(&source, &target, &Isometry3::identity(), &p);
        let z = r.target_from_source.rotation * Vector3::z();
        assert!(
            (z - Vector3::z()).norm() < 1e-9,
            "4-DOF must not tilt: {z:?}"
        );
    }

    #[test]
    fn empty_and_tiny_inputs_return_initial_guess() {
        let prep = PrepareParams::default();
        let empty = PreparedCloud::new(&[], None, &prep);
        let some = PreparedCloud::new(&l_shape(500, 1), None, &prep);
        let init = Isometry3::translation(1.0, 2.0, 3.0);
        for (s, t) in [(&empty, &some), (&some, &empty), (&empty, &empty)] {
            let r = align(s, t, &init, &IcpParams::default());
            assert!(r.degenerate);
            assert_eq!(r.target_from_source, init);
        }
        let two = PreparedCloud::new(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], None, &prep);
        assert!(align(&two, &some, &init, &IcpParams::default()).degenerate);
        // Far apart: no correspondences at all.
        let far = Isometry3::translation(100.0, 0.0, 0.0);
        let r = align(&some, &some, &far, &IcpParams::default());
        assert!(r.degenerate && r.fitness == 0.0);
    }

    #[test]
    fn deterministic_across_thread_counts() {
        let pts = l_shape(5000, 11);
        let prep = PrepareParams {
            voxel_m: 0.03,
            ..Default::default()
        };
        let target = PreparedCloud::new(&pts, None, &prep);
        let pose = Isometry3::from_parts(
            Translation3::new(0.1, -0.05, 0.02),
            UnitQuaternion::from_euler_angles(0.05, -0.03, 0.2),
        );
        let source = PreparedCloud::new(&transform(&pts, &pose), None, &prep);
        let run = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                align(
                    &source,
                    &target,
                    &Isometry3::identity(),
                    &IcpParams::default(),
                )
            })
        };
        assert_eq!(run(1), run(3));
    }
}
