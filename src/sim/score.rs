//! Scoring a rescan's diff against the simulator's true changes.
//!
//! The twin gives facilities its own ids (`F-0001` in the order it found
//! them); the simulator has its own. [`IdMap::by_footprint`] matches a first
//! layout's facilities to the true machines by footprint centre, and
//! [`score_rescan`] then judges every true change as found (same kind, same
//! facility; an arrival: an `added` facility standing where it arrived) or
//! missed, and every reported change nobody explains as false. The demo prints
//! this; the rescan benchmark counts it.

use std::collections::BTreeMap;

use serde::Serialize;

use super::truth::{ChangeKind as TrueKind, GroundTruth, TrueChange};
use crate::layout::{Change, ChangeKind, Diff, Layout, Placement};

/// The twin's facility id → the simulator's.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct IdMap(pub BTreeMap<String, String>);

/// Footprint centres (x, y) of the true machines, by the simulator's id.
pub fn true_centres(truth: &GroundTruth) -> BTreeMap<String, [f64; 2]> {
    truth
        .placements
        .iter()
        .map(|t| {
            (
                t.facility.clone(),
                [
                    0.5 * (t.world_min_m[0] + t.world_max_m[0]),
                    0.5 * (t.world_min_m[1] + t.world_max_m[1]),
                ],
            )
        })
        .collect()
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

impl IdMap {
    /// Each placement of `layout` to the true machine whose footprint centre is
    /// nearest its own (`centre`), within `within_m`.
    pub fn by_footprint(
        layout: &Layout,
        truth: &GroundTruth,
        centre: &dyn Fn(&Placement) -> [f64; 2],
        within_m: f64,
    ) -> IdMap {
        let truth = true_centres(truth);
        let mut map = BTreeMap::new();
        for p in &layout.placements {
            let c = centre(p);
            let best = truth
                .iter()
                .map(|(id, t)| (id, distance(*t, c)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((id, _)) = best.filter(|b| b.1 <= within_m) {
                map.insert(p.facility.clone(), id.clone());
            }
        }
        IdMap(map)
    }

    pub fn truth_of(&self, facility: &str) -> Option<&str> {
        self.0.get(facility).map(String::as_str)
    }
}

/// How a rescan's diff compares with the truth.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct RescanScore {
    /// True changes reported right, with the facility id the twin used.
    pub found: Vec<(TrueChange, String)>,
    pub missed: Vec<TrueChange>,
    /// Reported changes no true change explains.
    pub false_changes: Vec<Change>,
}

impl RescanScore {
    pub fn all_right(&self) -> bool {
        self.missed.is_empty() && self.false_changes.is_empty()
    }
}

/// Judges `diff` (of `after`, the rescan's layout) against the `truth` changes;
/// `ids` maps the first layout's facilities, `after_truth` is the rescan's
/// ground truth (where arrivals stand). Arrivals count when an added facility's
/// footprint centre is within `arrival_m` of the true one.
pub fn score_rescan(
    diff: &Diff,
    after: &Layout,
    ids: &IdMap,
    truth: &[TrueChange],
    after_truth: &GroundTruth,
    centre: &dyn Fn(&Placement) -> [f64; 2],
    arrival_m: f64,
) -> RescanScore {
    let arrived = true_centres(after_truth);
    let mut used = vec![false; diff.changes.len()];
    let mut score = RescanScore::default();
    for c in truth {
        let hit = diff.changes.iter().enumerate().find(|(i, g)| {
            !used[*i]
                && match c.kind {
                    TrueKind::Added => {
                        g.kind == ChangeKind::Added
                            && match (after.facility(&g.facility), arrived.get(&c.facility)) {
                                (Some(p), Some(t)) => distance(centre(p), *t) <= arrival_m,
                                _ => false,
                            }
                    }
                    TrueKind::Moved => {
                        g.kind == ChangeKind::Moved
                            && ids.truth_of(&g.facility) == Some(c.facility.as_str())
                    }
                    TrueKind::Removed => {
                        g.kind == ChangeKind::Removed
                            && ids.truth_of(&g.facility) == Some(c.facility.as_str())
                    }
                }
        });
        match hit {
            Some((i, g)) => {
                used[i] = true;
                score.found.push((c.clone(), g.facility.clone()));
            }
            None => score.missed.push(c.clone()),
        }
    }
    score.false_changes = diff
        .changes
        .iter()
        .zip(&used)
        .filter(|(_, u)| !**u)
        .map(|(g, _)| g.clone())
        .collect();
    score
}
