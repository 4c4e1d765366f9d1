//! Fine registration: point-to-plane ICP and Generalized-ICP with a robust
//! kernel, coarse to fine, in 6 or 4 degrees of freedom.
//!
//! * Point-to-plane (Chen & Medioni 1992; linearised as in Low 2004): minimise
//!   Σ w·(nᵢ·(T pᵢ − qᵢ))², Jacobian `[(T p × n)ᵀ, nᵀ]` for a left perturbation.
//! * GICP (Segal, Hähnel, Thrun, RSS 2009, eq. 2): minimise
//!   Σ w·dᵢᵀ (C_qᵢ + R C_pᵢ Rᵀ)⁻¹ dᵢ with dᵢ = qᵢ − T pᵢ and plane covariances
//!   (ε, 1, 1) (see [`scan2twin_geom::cloud::normals::plane_covariance`]), solved by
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

use nalgebra::Isometry3;

mod run;
mod system;

pub use run::{align, align_multiscale, align_unscored, evaluate, pose_error};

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

/// A number of degrees of freedom other than 4 or 6.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("dof must be 4 or 6, not {0}")]
pub struct DofError(pub u8);

impl TryFrom<u8> for Dof {
    type Error = DofError;
    fn try_from(n: u8) -> Result<Self, DofError> {
        match n {
            4 => Ok(Dof::Four),
            6 => Ok(Dof::Six),
            _ => Err(DofError(n)),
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::fit::prepared::{PrepareParams, PreparedCloud};
    use nalgebra::{Translation3, UnitQuaternion, Vector3};
    use scan2twin_geom::rng::Rng;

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
