//! Settling an alignment on the facilities that stayed.
//!
//! Site alignment ([`super::align_to_site`]) fits the whole scan to the last
//! layout's model surfaces; moved, turned and creeping machines and the first
//! registration's own errors leave it a few centimetres off at the far end of a
//! hall. Tracking then re-registers every facility from its last pose, each to
//! a few millimetres. The facilities that stayed all show one common pose
//! change — the alignment's residual — while moved ones disagree; [`settle`]
//! finds the largest group that agrees (within `agree_m` at every footprint
//! corner), fits one upright rigid correction to their footprint corners, and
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
    let pairs: Vec<Vec<([f64; 3], [f64; 3])>> = tracked
        .iter()
        .filter_map(|id| corner_pairs(previous, layout, id, bank))
        .collect();
    let change = |k: usize| -> Pose {
        let (a, b): (Vec<[f64; 3]>, Vec<[f64; 3]>) = pairs[k].iter().copied().unzip();
        fit_upright(&a, &b)
    };
    let supporters = |c: &Pose| -> Vec<usize> {
        (0..pairs.len())
            .filter(|&j| {
                pairs[j].iter().all(|(n, o)| {
                    let m = c.apply(*n);
                    (0..3).map(|k| (m[k] - o[k]).powi(2)).sum::<f64>().sqrt() < params.agree_m
                })
            })
            .collect()
    };
    let best = (0..pairs.len())
        .map(|k| supporters(&change(k)))
        .max_by_key(|s| s.len())?;
    if best.len() < params.min_agreeing.max(1) {
        return None;
    }
    let (a, b): (Vec<[f64; 3]>, Vec<[f64; 3]>) =
        best.iter().flat_map(|&j| pairs[j].iter().copied()).unzip();
    let correction = fit_upright(&a, &b);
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

/// A facility's footprint corners at its new pose (in `layout`) and at its
/// last (in `previous`), pair by pair; `None` when either layout lacks it or
/// the bank its model.
pub(super) fn corner_pairs(
    previous: &Layout,
    layout: &Layout,
    facility: &str,
    bank: &ModelBank,
) -> Option<Vec<([f64; 3], [f64; 3])>> {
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
