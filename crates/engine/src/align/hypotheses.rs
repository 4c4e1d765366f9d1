//! The coarse hypotheses of site alignment and the decision between them:
//! the identity and the plan correlation's peaks polished on finer plans
//! ([`hypotheses`]), which is best, whether the identity stands, whether a
//! distinct one rivals the best ([`decide`]), and the alternatives kept.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::coarse;
use super::correlate::search;
use super::inputs::{Plans, SiteSurface};
use super::AlignParams;
use scan2twin_geom::layout::Pose;

/// The local frames a hypothesis maps between: the scan's cloud origin, the
/// site surface's origin, and the floor heights' difference (site − scan).
pub(super) struct Frames {
    pub(super) o_s: Vector3<f64>,
    pub(super) o_t: Vector3<f64>,
    pub(super) dz_m: f64,
    /// The fine step's last stages free the tilt too (6-DOF): against a site
    /// map, whose walls keep their lean, a scan levelled on its floor is still
    /// turned by what the floor alone cannot say.
    pub(super) free_tilt: bool,
}

impl Frames {
    /// A local hypothesis as the scan's pose in the site frame.
    pub(super) fn to_world(&self, local: &Isometry3<f64>) -> Pose {
        Pose(Translation3::from(self.o_t) * local * Translation3::from(-self.o_s))
    }

    /// Where the fine step starts from a plan peak.
    pub(super) fn start_of(&self, p: &coarse::Peak) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(p.shift_m[0], p.shift_m[1], self.dz_m),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), p.yaw_deg.to_radians()),
        )
    }
}

/// The identity's fine plan overlap, and the identity (first) and the coarse
/// peaks each polished on the middle and fine plans.
pub(super) fn hypotheses(
    plans: &Plans,
    target: &SiteSurface,
    frames: &Frames,
    params: &AlignParams,
) -> (f64, Vec<coarse::Peak>) {
    let (o_s, o_t) = (frames.o_s, frames.o_t);
    let identity = coarse::Peak {
        yaw_deg: 0.0,
        shift_m: [o_s.x - o_t.x, o_s.y - o_t.y],
        overlap: 0.0,
    };
    let identity_score = target.fine.score(&plans.fine, 0.0, identity.shift_m);
    let mut peaks = search(
        &plans.coarse,
        &target.coarse,
        params.yaw_step_deg,
        params.peaks,
        params.distinct_deg,
        params.distinct_m,
    );
    peaks.insert(0, identity);
    let half_step = params.yaw_step_deg;
    let polished = peaks
        .iter()
        .map(|p| {
            let mid = coarse::polish(
                p,
                &plans.middle,
                &target.middle,
                half_step,
                1.0,
                2.0 * params.cell_m,
            );
            coarse::polish(&mid, &plans.fine, &target.fine, 1.0, 0.25, 0.3)
        })
        .collect();
    (identity_score, polished)
}

/// What the plans say: the best hypothesis, whether the identity stands,
/// whether a distinct one rivals the best.
pub(super) struct Decision {
    pub(super) best_index: usize,
    pub(super) keep_identity: bool,
    pub(super) rival: bool,
}

pub(super) fn decide(
    polished: &[coarse::Peak],
    identity_score: f64,
    fine_plan: &coarse::Plan,
    params: &AlignParams,
) -> Decision {
    let best_index = (0..polished.len())
        .max_by(|&a, &b| polished[a].overlap.total_cmp(&polished[b].overlap))
        .unwrap_or(0);
    let best = polished[best_index];
    // The identity stands when it explains about as much as the best, or the
    // best is the identity give or take a cell (the plans cannot tell apart).
    let keep_identity = identity_score >= params.identity_share * best.overlap
        || !distinct_peaks(&polished[0], &best, fine_plan, params)
            && polished[0].overlap >= params.identity_share * best.overlap;
    let rival = polished.iter().enumerate().find(|(i, p)| {
        *i != best_index
            && p.overlap >= params.ambiguity_share * best.overlap
            && distinct_peaks(p, &best, fine_plan, params)
    });
    tracing::debug!(?best, ?rival, keep_identity, "decision");
    Decision {
        best_index,
        keep_identity,
        rival: rival.is_some(),
    }
}

/// Two hypotheses are distinct when they put the scan's plan more than
/// `distinct_m` apart (at its centroid) or turn it by more than `distinct_deg`.
fn distinct_peaks(
    a: &coarse::Peak,
    b: &coarse::Peak,
    plan: &coarse::Plan,
    params: &AlignParams,
) -> bool {
    let dyaw = ((a.yaw_deg - b.yaw_deg + 540.0).rem_euclid(360.0) - 180.0).abs();
    let c = plan.centroid();
    let at = |p: &coarse::Peak| {
        let (s, co) = p.yaw_deg.to_radians().sin_cos();
        [
            co * c[0] - s * c[1] + p.shift_m[0],
            s * c[0] + co * c[1] + p.shift_m[1],
        ]
    };
    let (pa, pb) = (at(a), at(b));
    dyaw > params.distinct_deg || (pa[0] - pb[0]).hypot(pa[1] - pb[1]) > params.distinct_m
}

/// The next best hypotheses distinct from `best` and from each other, best
/// first, at most [`AlignParams::alternatives`].
pub(super) fn alternatives_of<'a>(
    best: &coarse::Peak,
    polished: &'a [coarse::Peak],
    fine_plan: &coarse::Plan,
    params: &AlignParams,
) -> Vec<&'a coarse::Peak> {
    let mut others: Vec<&coarse::Peak> = Vec::new();
    let mut order: Vec<&coarse::Peak> = polished.iter().collect();
    order.sort_by(|a, b| b.overlap.total_cmp(&a.overlap));
    for p in order {
        if others.len() >= params.alternatives {
            break;
        }
        if p.overlap >= params.alternative_share * best.overlap
            && distinct_peaks(p, best, fine_plan, params)
            && others
                .iter()
                .all(|q| distinct_peaks(p, q, fine_plan, params))
        {
            others.push(p);
        }
    }
    others
}
