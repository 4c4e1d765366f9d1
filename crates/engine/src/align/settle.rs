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

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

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
    // Footprint corners of each tracked facility: at its new and at its last pose.
    let pairs: Vec<Vec<([f64; 3], [f64; 3])>> = tracked
        .iter()
        .filter_map(|id| {
            let (old, new) = (previous.facility(id)?, layout.facility(id)?);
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
        })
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

/// The upright rigid motion (yaw about z, then x, y, z) taking points `a` onto
/// `b` in the least-squares sense (2-D Kabsch; height by the mean difference).
fn fit_upright(a: &[[f64; 3]], b: &[[f64; 3]]) -> Pose {
    let n = a.len().max(1) as f64;
    let mean = |v: &[[f64; 3]]| {
        let s = v
            .iter()
            .fold([0.0; 3], |s, p| [s[0] + p[0], s[1] + p[1], s[2] + p[2]]);
        s.map(|x| x / n)
    };
    let (ma, mb) = (mean(a), mean(b));
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for (p, q) in a.iter().zip(b) {
        let (ax, ay) = (p[0] - ma[0], p[1] - ma[1]);
        let (bx, by) = (q[0] - mb[0], q[1] - mb[1]);
        sxx += ax * bx + ay * by;
        sxy += ax * by - ay * bx;
    }
    let yaw = sxy.atan2(sxx);
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    let ra = rot * Vector3::from(ma);
    let t = Vector3::from(mb) - ra;
    Pose(Isometry3::from_parts(Translation3::from(t), rot))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_upright_fit_recovers_a_motion() {
        let truth = Pose::from_xyz_yaw([0.3, -0.2, 0.01], 1.5);
        let a: Vec<[f64; 3]> = (0..8)
            .map(|i| [i as f64 * 3.0, (i % 3) as f64 * 2.0, 0.0])
            .collect();
        let b: Vec<[f64; 3]> = a.iter().map(|p| truth.apply(*p)).collect();
        let got = fit_upright(&a, &b);
        assert!(got.translation_to(&truth) < 1e-9 && got.rotation_to_deg(&truth) < 1e-9);
    }
}
