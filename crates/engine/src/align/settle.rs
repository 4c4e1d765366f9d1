//! Settling an alignment on the facilities that stayed.
//!
//! Site alignment ([`super::align_to_site`]) fits the whole scan to the last
//! layout's model surfaces; moved, turned and creeping machines and the first
//! registration's own errors leave it a few centimetres off at the far end of a
//! hall. Tracking then re-registers every facility from its last pose, each to
//! a few millimetres. The facilities that stayed all show one common pose
//! change — the alignment's residual — while moved ones disagree; [`settle`]
//! finds the largest group that agrees (within `agree_m` at every footprint
//! corner; corrections tried from each facility's change and each two
//! facilities' joint change, ties going to the best fit, never to the order),
//! fits one upright rigid correction to their footprint corners, and
//! applies it to the whole new layout. A facility the correction brings back
//! to within `snap_m` / `snap_deg` of its last pose keeps that pose exactly, so
//! noise never becomes a move.

use super::upright::fit_upright;
use crate::fit::bank::ModelBank;
use scan2twin_geom::layout::{Layout, Pose};

/// Settings of [`settle`], with defaults for factory halls.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SettleParams {
    /// Two facilities agree when their pose changes differ by less than this at
    /// every footprint corner (m). Default 0.015.
    pub agree_m: f64,
    /// Fewer agreeing facilities than this leave the alignment as it is. Default 2.
    pub min_agreeing: usize,
    /// A corrected pose this close to the last one keeps the last one (m, degrees). Default 0.005, 0.1.
    pub snap_m: f64,
    pub snap_deg: f64,
}

impl Default for SettleParams {
    fn default() -> Self {
        SettleParams {
            agree_m: 0.015,
            min_agreeing: 2,
            snap_m: 0.005,
            snap_deg: 0.1,
        }
    }
}

/// The correction applied (new site frame from the old), and how many facilities agreed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settled {
    pub correction: Pose,
    pub agreeing: usize,
}

/// Corrects `layout` (module doc) from the facilities `tracked` re-registered
/// from their poses in `previous`. `None` when too few agree.
pub fn settle(
    previous: &Layout,
    layout: &mut Layout,
    tracked: &[&str],
    bank: &ModelBank,
    params: &SettleParams,
) -> Option<Settled> {
    let (ids, pairs): (Vec<&str>, Vec<CornerPairs>) = tracked
        .iter()
        .filter_map(|&id| Some((id, corner_pairs(previous, layout, id, bank)?)))
        .unzip();
    let best = best_group(&pairs, params.agree_m)?;
    if best.len() < params.min_agreeing.max(1) {
        return None;
    }
    let correction = fit_group(&pairs, &best);
    let agreeing: Vec<&str> = best.iter().map(|&j| ids[j]).collect();
    tracing::debug!(?agreeing, shift_m = ?correction.translation(), yaw_deg = correction.yaw_deg(), "settle: the facilities that agree");
    for p in &mut layout.placements {
        let moved = correction.compose(&p.pose());
        let last = previous.facility(&p.facility).map(|q| q.pose());
        match last {
            Some(last)
                if moved.translation_to(&last) < params.snap_m
                    && moved.rotation_to_deg(&last) < params.snap_deg =>
            {
                p.set_pose(&last)
            }
            _ => p.set_pose(&moved),
        }
    }
    Some(Settled {
        correction,
        agreeing: best.len(),
    })
}

/// One facility's footprint corners at its new pose and at its last.
type CornerPairs = Vec<([f64; 3], [f64; 3])>;

/// Rounds of refitting a group on its members.
const REFITS: usize = 4;

/// The largest group of facilities that one correction explains (within
/// `agree_m` at every footprint corner). Corrections are tried from each
/// facility's own change and from each two facilities' joint change (a small
/// box's own turn is noise; two far apart fix it), each refitted on the group
/// it explains. Of groups equally large, the one its correction fits best — so
/// the answer does not hang on the facilities' order or numbering.
fn best_group(pairs: &[CornerPairs], agree_m: f64) -> Option<Vec<usize>> {
    let n = pairs.len();
    let seeds = (0..n)
        .map(|a| vec![a])
        .chain((0..n).flat_map(|a| (a + 1..n).map(move |b| vec![a, b])));
    let mut best: Option<(Vec<usize>, f64)> = None;
    for seed in seeds {
        let mut group = supporters(pairs, &fit_group(pairs, &seed), agree_m);
        for _ in 0..REFITS {
            let again = supporters(pairs, &fit_group(pairs, &group), agree_m);
            if again.is_empty() || again == group {
                break;
            }
            group = again;
        }
        if group.is_empty() {
            continue;
        }
        let worst_m = worst_residual_m(pairs, &group, &fit_group(pairs, &group));
        let better = best
            .as_ref()
            .is_none_or(|(g, w)| group.len() > g.len() || (group.len() == g.len() && worst_m < *w));
        if better {
            best = Some((group, worst_m));
        }
    }
    best.map(|(g, _)| g)
}

/// The upright correction fitted to the corners of the facilities `group`.
fn fit_group(pairs: &[CornerPairs], group: &[usize]) -> Pose {
    let (a, b): (Vec<[f64; 3]>, Vec<[f64; 3]>) =
        group.iter().flat_map(|&j| pairs[j].iter().copied()).unzip();
    fit_upright(&a, &b)
}

/// The facilities whose every corner `correction` takes within `agree_m` of its last place.
fn supporters(pairs: &[CornerPairs], correction: &Pose, agree_m: f64) -> Vec<usize> {
    (0..pairs.len())
        .filter(|&j| worst_residual_m(pairs, &[j], correction) < agree_m)
        .collect()
}

/// The farthest any corner of `group` lands from its last place under `correction` (m).
fn worst_residual_m(pairs: &[CornerPairs], group: &[usize], correction: &Pose) -> f64 {
    group
        .iter()
        .flat_map(|&j| pairs[j].iter())
        .map(|(n, o)| {
            let m = correction.apply(*n);
            (0..3).map(|k| (m[k] - o[k]).powi(2)).sum::<f64>().sqrt()
        })
        .fold(0.0, f64::max)
}

/// A facility's footprint corners at its new pose (in `layout`) and at its
/// last (in `previous`), pair by pair; `None` when either layout lacks it or
/// the bank its model.
pub(super) fn corner_pairs(
    previous: &Layout,
    layout: &Layout,
    facility: &str,
    bank: &ModelBank,
) -> Option<CornerPairs> {
    let (old, new) = (previous.facility(facility)?, layout.facility(facility)?);
    let e = bank.entries().iter().find(|e| e.name == new.model)?;
    let corners = [
        [e.min[0], e.min[1], e.min[2]],
        [e.max[0], e.min[1], e.min[2]],
        [e.max[0], e.max[1], e.min[2]],
        [e.min[0], e.max[1], e.min[2]],
    ];
    let (po, pn) = (old.pose(), new.pose());
    Some(
        corners
            .iter()
            .map(|c| (pn.apply(*c), po.apply(*c)))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A facility's footprint corners around `centre_m` (0.8 × 0.6 m) at its
    /// new pose, and where `change` (new → last) takes them.
    fn facility(centre_m: [f64; 2], change: &Pose) -> CornerPairs {
        [[-0.4, -0.3], [0.4, -0.3], [0.4, 0.3], [-0.4, 0.3]]
            .iter()
            .map(|d| {
                let n = [centre_m[0] + d[0], centre_m[1] + d[1], 0.0];
                (n, change.apply(n))
            })
            .collect()
    }

    /// `change` turned a further `yaw_deg` about `centre_m` (a small box's own noise).
    fn twisted(change: &Pose, centre_m: [f64; 2], yaw_deg: f64) -> Pose {
        let to = Pose::from_xyz_yaw([centre_m[0], centre_m[1], 0.0], 0.0);
        let turn = to
            .compose(&Pose::from_xyz_yaw([0.0; 3], yaw_deg))
            .compose(&to.inverse());
        turn.compose(change)
    }

    /// The residual of a 30 × 20 m hall: 3.7 cm and 0.09°, about 2 mm where
    /// two facilities stand near (18, 13) — their step 1 kept their last poses.
    fn residual() -> Pose {
        Pose::from_xyz_yaw([-0.022, 0.030, 0.0], -0.09)
    }

    #[test]
    fn a_pair_of_facilities_fixes_the_turn_a_small_one_cannot() {
        let truth = residual();
        let far = [20.4, 3.8];
        let pairs = vec![
            facility([18.0, 12.8], &Pose::identity()),
            facility([18.4, 15.6], &Pose::identity()),
            // Right at its centre, but its own turn 0.1° off: alone it
            // explains nobody 9 m away.
            facility(far, &twisted(&truth, far, 0.1)),
            // Moved by itself.
            facility([23.7, 3.9], &Pose::from_xyz_yaw([0.05, -0.04, 0.0], 0.3)),
        ];
        assert_eq!(best_group(&pairs, 0.015), Some(vec![0, 1, 2]));
        let c = fit_group(&pairs, &[0, 1, 2]);
        let corner = [30.0, 0.0, 0.0];
        let (got, want) = (c.apply(corner), truth.apply(corner));
        let off_m = ((got[0] - want[0]).powi(2) + (got[1] - want[1]).powi(2)).sqrt();
        assert!(off_m < 0.01, "{off_m} m at the far corner");
    }

    #[test]
    fn ties_go_to_the_best_fit_whatever_the_order() {
        let shifted = Pose::from_xyz_yaw([0.05, 0.0, 0.0], 0.0);
        let jiggled = Pose::from_xyz_yaw([0.058, 0.004, 0.0], 0.0);
        let mut pairs = vec![
            facility([2.0, 2.0], &shifted),
            facility([2.0, 8.0], &jiggled),
            facility([20.0, 2.0], &Pose::identity()),
            facility([20.0, 8.0], &Pose::identity()),
        ];
        let group = best_group(&pairs, 0.015);
        assert_eq!(group, Some(vec![2, 3]));
        pairs.reverse();
        assert_eq!(best_group(&pairs, 0.015), Some(vec![0, 1]));
    }
}
