//! The fine step of site alignment: the chosen hypothesis refined by robust
//! 4-DOF GICP of the scan's band points onto the facilities' surfaces, or the
//! identity kept and measured.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};

use super::hypotheses::{alternatives_of, Decision, Frames};
use super::{coarse, is_small, AlignParams, SiteAlignment};
use crate::fit::icp::{self, Dof, IcpParams, Kernel, Method};
use crate::fit::prepared::PreparedCloud;
use scan2twin_geom::layout::{AlignStatus, Alignment, Pose};

/// The identity, trusted as it is: tracking re-registers every facility
/// anyway, and settling corrects a frame that is off by more than the tolerances.
pub(super) fn kept_identity(
    prepared: &PreparedCloud,
    surface: &PreparedCloud,
    frames: &Frames,
    params: &AlignParams,
) -> (Pose, AlignStatus, Hypothesis) {
    let local = Isometry3::from_parts(
        Translation3::from(frames.o_s - frames.o_t),
        UnitQuaternion::identity(),
    );
    let (explained, rmse_m) = icp::evaluate(&prepared.points, surface, &local, params.explained_m);
    let fit = Hypothesis {
        local,
        explained,
        rmse_m,
    };
    (Pose::identity(), AlignStatus::Identity, fit)
}

/// The best hypothesis refined, its status, and the next best distinct ones
/// refined for tracking to confirm instead.
pub(super) fn aligned(
    prepared: &PreparedCloud,
    surface: &PreparedCloud,
    polished: &[coarse::Peak],
    decision: &Decision,
    fine_plan: &coarse::Plan,
    frames: &Frames,
    params: &AlignParams,
) -> (Pose, AlignStatus, Hypothesis, Vec<SiteAlignment>) {
    let best = polished[decision.best_index];
    let fit = refine(
        prepared,
        surface,
        &frames.start_of(&best),
        frames.free_tilt,
        params,
    );
    let pose = frames.to_world(&fit.local);
    let alternatives = alternatives_of(&best, polished, fine_plan, params)
        .into_iter()
        .map(|p| {
            let f = refine(
                prepared,
                surface,
                &frames.start_of(p),
                frames.free_tilt,
                params,
            );
            SiteAlignment {
                site_from_scan: frames.to_world(&f.local),
                alignment: Alignment {
                    status: AlignStatus::Aligned,
                    rmse_m: f.rmse_m,
                    explained: f.explained,
                },
                hypotheses: 0,
                alternatives: Vec::new(),
                secs: 0.0,
            }
        })
        .collect();
    let status = if decision.rival {
        AlignStatus::Ambiguous
    } else if is_small(&pose, params) {
        AlignStatus::Identity
    } else {
        AlignStatus::Aligned
    };
    let pose = if status == AlignStatus::Identity {
        Pose::identity()
    } else {
        pose
    };
    (pose, status, fit, alternatives)
}

/// A refined hypothesis (cloud-local frames).
#[derive(Debug, Clone, Copy)]
pub(super) struct Hypothesis {
    pub(super) local: Isometry3<f64>,
    /// Share of the scan's band points within `explained_m` of a facility surface.
    pub(super) explained: f64,
    pub(super) rmse_m: f64,
}

/// Robust 4-DOF GICP from `start`, the correspondence distance shrinking
/// through [`AlignParams::distances_m`]; with `free_tilt`, the last two
/// distances run again with all six degrees of freedom.
fn refine(
    source: &PreparedCloud,
    target: &PreparedCloud,
    start: &Isometry3<f64>,
    free_tilt: bool,
    params: &AlignParams,
) -> Hypothesis {
    let icp = robust_icp();
    let upright = refine_upright(
        source,
        target,
        start,
        &params.distances_m,
        params.explained_m,
    );
    if !free_tilt {
        return upright;
    }
    let mut pose = upright.local;
    let last = &params.distances_m[params.distances_m.len().saturating_sub(2)..];
    for &d in last {
        let r = icp::align(
            source,
            target,
            &pose,
            &IcpParams {
                max_distance_m: d,
                dof: Dof::Six,
                ..icp
            },
        );
        if !r.degenerate || r.iterations > 0 {
            pose = r.target_from_source;
        }
    }
    let (explained, rmse_m) = icp::evaluate(&source.points, target, &pose, params.explained_m);
    Hypothesis {
        local: pose,
        explained,
        rmse_m,
    }
}

/// Robust 4-DOF GICP (x, y, z, yaw) from `start` through the shrinking
/// correspondence distances `distances_m`, measured at the end: the share of
/// `source` within `explained_m` of `target` and its RMSE.
pub(super) fn refine_upright(
    source: &PreparedCloud,
    target: &PreparedCloud,
    start: &Isometry3<f64>,
    distances_m: &[f64],
    explained_m: f64,
) -> Hypothesis {
    let icp = robust_icp();
    let mut pose = *start;
    for &d in distances_m {
        let r = icp::align(
            source,
            target,
            &pose,
            &IcpParams {
                max_distance_m: d,
                ..icp
            },
        );
        if !r.degenerate || r.iterations > 0 {
            pose = r.target_from_source;
        }
    }
    let (explained, rmse_m) = icp::evaluate(&source.points, target, &pose, explained_m);
    Hypothesis {
        local: pose,
        explained,
        rmse_m,
    }
}

/// Upright GICP whose Geman-McClure kernel lets what moved fall out.
fn robust_icp() -> IcpParams {
    IcpParams {
        method: Method::Gicp,
        dof: Dof::Four,
        kernel: Kernel::GemanMcClure {
            scale_share: 1.0 / 3.0,
        },
        max_iterations: 15,
        ..Default::default()
    }
}
