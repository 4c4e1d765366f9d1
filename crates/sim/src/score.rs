//! Scoring a rescan's diff against the simulator's true changes.
//!
//! The twin gives facilities its own ids (`F-0001` in the order it found
//! them); the simulator has its own. [`IdMap::by_footprint`] matches a first
//! layout's facilities to the true machines by footprint centre, and
//! [`score_rescan`] then judges every true change as found (same kind, same
//! facility; a move or an arrival: standing where the machine now stands) or
//! missed, and every reported change nobody explains as false. The demo prints
//! this; the rescan benchmark counts it.
//!
//! Machines of one model look alike, so a scan cannot always tell which one
//! went where: "press A removed, an identical press added at P" is, in the
//! scan, "press A moved to P", and two identical benches can trade places.
//! What is left unmatched of one model is therefore also judged by what a
//! planner sees ([`RescanScore::equivalent`]): the same machines vacated
//! their places, the same new places are taken, and no more changes were
//! reported than happened — so a lost id (a move reported as removed plus
//! added) is still wrong.
//!
//! An unknown object seen for the first time is reported `appeared` (a
//! `pending` placement) and becomes `added` when a later scan sees it again:
//! a true arrival is found when reported either way. A transient (a person, a
//! cart) is right when nothing is reported near it or only `appeared`; an
//! `added`, `moved` or `replaced` near one is a false change. The score counts
//! both ([`RescanScore::transients_appeared`], [`RescanScore::transients_as_facilities`]).

use std::collections::BTreeMap;

use serde::Serialize;

use super::truth::{ChangeKind as TrueKind, GroundTruth, TrueChange, TrueTransient};
use scan2twin_geom::layout::{Change, ChangeKind, Diff, Layout, Placement};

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
    /// True changes reported right up to which of several identical machines
    /// did what (module doc), with the facility ids the twin used for them.
    pub equivalent: Vec<(TrueChange, String)>,
    pub missed: Vec<TrueChange>,
    /// Reported changes no true change explains.
    pub false_changes: Vec<Change>,
    /// Transients that were reported `appeared` (right: pending, no facility).
    pub transients_appeared: usize,
    /// Transients that became a facility: an `added`, `moved` or `replaced`
    /// placement near them (each also among the false changes).
    pub transients_as_facilities: usize,
}

impl RescanScore {
    pub fn all_right(&self) -> bool {
        self.missed.is_empty() && self.false_changes.is_empty()
    }
}

/// Judges `diff` (of `after`, the rescan's layout) against the `truth` changes;
/// `ids` maps the first layout's facilities, `after_truth` is the rescan's
/// ground truth (where arrivals stand). Arrivals count when an added (or
/// appeared) facility's footprint centre is within `arrival_m` of the true one.
pub fn score_rescan(
    diff: &Diff,
    after: &Layout,
    ids: &IdMap,
    truth: &[TrueChange],
    after_truth: &GroundTruth,
    centre: &dyn Fn(&Placement) -> [f64; 2],
    arrival_m: f64,
) -> RescanScore {
    score_rescan_with_transients(diff, after, ids, truth, &[], after_truth, centre, arrival_m)
}

/// [`score_rescan`] of a rescan with `transients` in it (module doc).
#[allow(clippy::too_many_arguments)]
pub fn score_rescan_with_transients(
    diff: &Diff,
    after: &Layout,
    ids: &IdMap,
    truth: &[TrueChange],
    transients: &[TrueTransient],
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
                        matches!(g.kind, ChangeKind::Added | ChangeKind::Appeared)
                            && match (after.facility(&g.facility), arrived.get(&c.facility)) {
                                (Some(p), Some(t)) => distance(centre(p), *t) <= arrival_m,
                                _ => false,
                            }
                    }
                    TrueKind::Moved => {
                        g.kind == ChangeKind::Moved
                            && ids.truth_of(&g.facility) == Some(c.facility.as_str())
                            && match (after.facility(&g.facility), arrived.get(&c.facility)) {
                                (Some(p), Some(t)) => distance(centre(p), *t) <= arrival_m,
                                _ => false,
                            }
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
    judge_alike(
        diff, after, ids, &arrived, centre, arrival_m, &mut used, &mut score,
    );
    judge_transients(
        diff, after, transients, centre, arrival_m, &mut used, &mut score,
    );
    score.false_changes = diff
        .changes
        .iter()
        .zip(&used)
        .filter(|(_, u)| !**u)
        .map(|(g, _)| g.clone())
        .collect();
    score
}

/// What is left unmatched, model by model, judged as identical machines
/// (module doc): true changes become [`RescanScore::equivalent`] and the
/// reported ones are used when they vacate the same machines' places, take
/// the same new places (within `arrival_m`), and are no more.
#[allow(clippy::too_many_arguments)]
fn judge_alike(
    diff: &Diff,
    after: &Layout,
    ids: &IdMap,
    arrived: &BTreeMap<String, [f64; 2]>,
    centre: &dyn Fn(&Placement) -> [f64; 2],
    arrival_m: f64,
    used: &mut [bool],
    score: &mut RescanScore,
) {
    let models: std::collections::BTreeSet<String> =
        score.missed.iter().map(|c| c.model.clone()).collect();
    for model in models {
        let truth: Vec<&TrueChange> = score.missed.iter().filter(|c| c.model == model).collect();
        let ours: Vec<usize> = (0..diff.changes.len())
            .filter(|&i| !used[i] && diff.changes[i].model == model)
            .collect();
        if ours.len() > truth.len() {
            continue;
        }
        let leaves = |k: TrueKind| matches!(k, TrueKind::Removed | TrueKind::Moved);
        let mut vacated_truth: Vec<&str> = truth
            .iter()
            .filter(|c| leaves(c.kind))
            .map(|c| c.facility.as_str())
            .collect();
        let mut vacated_ours: Vec<&str> = ours
            .iter()
            .map(|&i| &diff.changes[i])
            .filter(|g| matches!(g.kind, ChangeKind::Removed | ChangeKind::Moved))
            .map(|g| ids.truth_of(&g.facility).unwrap_or("?"))
            .collect();
        vacated_truth.sort_unstable();
        vacated_ours.sort_unstable();
        let taken_truth: Vec<[f64; 2]> = truth
            .iter()
            .filter(|c| c.kind != TrueKind::Removed)
            .filter_map(|c| arrived.get(&c.facility).copied())
            .collect();
        let taken_ours: Vec<[f64; 2]> = ours
            .iter()
            .map(|&i| &diff.changes[i])
            .filter(|g| g.kind != ChangeKind::Removed)
            .filter_map(|g| after.facility(&g.facility).map(centre))
            .collect();
        if vacated_truth != vacated_ours || !same_places(&taken_truth, &taken_ours, arrival_m) {
            continue;
        }
        let facilities: Vec<&str> = ours
            .iter()
            .map(|&i| diff.changes[i].facility.as_str())
            .collect();
        for &i in &ours {
            used[i] = true;
        }
        let by = facilities.join(", ");
        let (alike, rest): (Vec<TrueChange>, Vec<TrueChange>) =
            score.missed.drain(..).partition(|c| c.model == model);
        score.missed = rest;
        score
            .equivalent
            .extend(alike.into_iter().map(|c| (c, by.clone())));
    }
}

/// The changes left unexplained that lie near a transient (within
/// `arrival_m` of its bounds' half diagonal): an `appeared` there is right
/// and used, an `added`, `moved` or `replaced` one made it a facility (it
/// stays a false change). Each transient is counted once per outcome.
fn judge_transients(
    diff: &Diff,
    after: &Layout,
    transients: &[TrueTransient],
    centre: &dyn Fn(&Placement) -> [f64; 2],
    arrival_m: f64,
    used: &mut [bool],
    score: &mut RescanScore,
) {
    for t in transients {
        let reach = arrival_m + 0.5 * t.extent_m[0].hypot(t.extent_m[1]);
        let near = |g: &Change| {
            after
                .facility(&g.facility)
                .is_some_and(|p| distance(centre(p), [t.centre_m[0], t.centre_m[1]]) <= reach)
        };
        let (mut appeared, mut facility) = (false, false);
        for (i, g) in diff.changes.iter().enumerate() {
            if used[i] || !near(g) {
                continue;
            }
            match g.kind {
                ChangeKind::Appeared => {
                    used[i] = true;
                    appeared = true;
                }
                ChangeKind::Added | ChangeKind::Moved | ChangeKind::Replaced => facility = true,
                _ => {}
            }
        }
        score.transients_appeared += usize::from(appeared);
        score.transients_as_facilities += usize::from(facility);
    }
}

/// Whether two sets of places pair up one to one, each pair within `within_m`
/// (greedy nearest pairs: the places of one model's changes lie metres apart).
fn same_places(a: &[[f64; 2]], b: &[[f64; 2]], within_m: f64) -> bool {
    if a.len() != b.len() {
        return false;
    }
    let mut free = vec![true; b.len()];
    a.iter().all(|p| {
        let best = (0..b.len())
            .filter(|&j| free[j])
            .min_by(|&i, &j| distance(*p, b[i]).total_cmp(&distance(*p, b[j])));
        match best.filter(|&j| distance(*p, b[j]) <= within_m) {
            Some(j) => {
                free[j] = false;
                true
            }
            None => false,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::truth::TruePlacement;
    use scan2twin_geom::layout::{Pose, Status};

    const ID: [[f64; 4]; 4] = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];

    fn at(x: f64) -> [[f64; 4]; 4] {
        let mut m = ID;
        m[0][3] = x;
        m
    }

    /// The twin's layout: (facility, model, x); the centre is the origin.
    fn layout(ps: &[(&str, &str, f64)]) -> Layout {
        Layout {
            placements: ps
                .iter()
                .map(|(f, m, x)| {
                    Placement::new(
                        f.to_string(),
                        m.to_string(),
                        Status::Placed,
                        &Pose::from_rows(&at(*x)),
                        [1.0, 1.0, 1.0],
                    )
                })
                .collect(),
            ..Default::default()
        }
    }

    fn truth(ps: &[(&str, &str, f64)]) -> GroundTruth {
        GroundTruth {
            units: "m".into(),
            hall_m: [30.0, 20.0, 7.0],
            seed: 1,
            stations: Vec::new(),
            columns: Vec::new(),
            placements: ps
                .iter()
                .map(|(f, m, x)| TruePlacement {
                    facility: f.to_string(),
                    model: m.to_string(),
                    world_from_model: at(*x),
                    position_mm: [x * 1000.0, 0.0, 0.0],
                    yaw_deg: 0.0,
                    extent_m: [1.0, 1.0, 1.0],
                    world_min_m: [x - 0.5, -0.5, 0.0],
                    world_max_m: [x + 0.5, 0.5, 1.0],
                    points: None,
                    scan_variant: None,
                })
                .collect(),
        }
    }

    fn true_change(kind: TrueKind, f: &str, m: &str) -> TrueChange {
        TrueChange {
            kind,
            facility: f.into(),
            model: m.into(),
            motion: None,
            translation_m: None,
            rotation_deg: None,
            before: None,
            after: None,
        }
    }

    fn change(kind: ChangeKind, f: &str, m: &str) -> Change {
        Change {
            kind,
            facility: f.into(),
            model: m.into(),
            model_before: None,
            translation_m: None,
            rotation_deg: None,
            before: None,
            after: None,
        }
    }

    fn judge(
        after: &Layout,
        after_truth: &GroundTruth,
        t: &[TrueChange],
        g: Vec<Change>,
    ) -> RescanScore {
        let ids = IdMap(
            [("F-1", "T-1"), ("F-2", "T-2")]
                .iter()
                .map(|(a, b)| (a.to_string(), b.to_string()))
                .collect(),
        );
        let diff = Diff {
            changes: g,
            ..Default::default()
        };
        let centre = |p: &Placement| [p.position_mm[0] / 1000.0, p.position_mm[1] / 1000.0];
        score_rescan(&diff, after, &ids, t, after_truth, &centre, 0.5)
    }

    #[test]
    fn a_removal_and_an_identical_arrival_reported_as_one_move_is_right() {
        // Truth: press T-1 (at 0 m) removed, another press T-9 added at 10 m.
        let after_truth = truth(&[("T-2", "bench", 5.0), ("T-9", "press", 10.0)]);
        let t = [
            true_change(TrueKind::Removed, "T-1", "press"),
            true_change(TrueKind::Added, "T-9", "press"),
        ];
        let after = layout(&[("F-1", "press", 10.02), ("F-2", "bench", 5.0)]);
        let s = judge(
            &after,
            &after_truth,
            &t,
            vec![change(ChangeKind::Moved, "F-1", "press")],
        );
        assert!(s.all_right(), "{s:?}");
        assert_eq!(s.equivalent.len(), 2);
        // Moved to the wrong place, it is not.
        let wrong = layout(&[("F-1", "press", 13.0), ("F-2", "bench", 5.0)]);
        let s = judge(
            &wrong,
            &after_truth,
            &t,
            vec![change(ChangeKind::Moved, "F-1", "press")],
        );
        assert_eq!((s.missed.len(), s.false_changes.len()), (2, 1), "{s:?}");
    }

    #[test]
    fn a_move_reported_as_removed_plus_added_loses_the_id_and_is_wrong() {
        let after_truth = truth(&[("T-1", "press", 10.0), ("T-2", "bench", 5.0)]);
        let t = [true_change(TrueKind::Moved, "T-1", "press")];
        let after = layout(&[("F-2", "bench", 5.0), ("F-3", "press", 10.0)]);
        let s = judge(
            &after,
            &after_truth,
            &t,
            vec![
                change(ChangeKind::Removed, "F-1", "press"),
                change(ChangeKind::Added, "F-3", "press"),
            ],
        );
        assert!(!s.all_right(), "{s:?}");
        assert!(s.equivalent.is_empty());
    }

    #[test]
    fn a_move_counts_only_where_the_machine_now_stands() {
        let after_truth = truth(&[("T-1", "press", 10.0), ("T-2", "bench", 5.0)]);
        let t = [true_change(TrueKind::Moved, "T-1", "press")];
        let right = layout(&[("F-1", "press", 10.1), ("F-2", "bench", 5.0)]);
        let s = judge(
            &right,
            &after_truth,
            &t,
            vec![change(ChangeKind::Moved, "F-1", "press")],
        );
        assert_eq!(s.found.len(), 1, "{s:?}");
        let elsewhere = layout(&[("F-1", "press", 3.0), ("F-2", "bench", 5.0)]);
        let s = judge(
            &elsewhere,
            &after_truth,
            &t,
            vec![change(ChangeKind::Moved, "F-1", "press")],
        );
        assert!(s.found.is_empty() && !s.all_right(), "{s:?}");
    }

    #[test]
    fn identical_machines_that_trade_places_are_right() {
        // Truth: bench T-1 removed, bench T-2 moved from 5 m to 12 m. The twin
        // says the other way round: F-2 (T-2) removed, F-1 (T-1) moved to 12 m.
        let after_truth = truth(&[("T-2", "bench", 12.0)]);
        let t = [
            true_change(TrueKind::Removed, "T-1", "bench"),
            true_change(TrueKind::Moved, "T-2", "bench"),
        ];
        let after = layout(&[("F-1", "bench", 12.0)]);
        let s = judge(
            &after,
            &after_truth,
            &t,
            vec![
                change(ChangeKind::Moved, "F-1", "bench"),
                change(ChangeKind::Removed, "F-2", "bench"),
            ],
        );
        assert!(s.all_right(), "{s:?}");
    }

    fn person_at(x: f64) -> TrueTransient {
        TrueTransient {
            kind: crate::scene::TransientKind::Person,
            centre_m: [x, 0.0, 0.9],
            extent_m: [0.4, 0.55, 1.8],
        }
    }

    #[test]
    fn an_arrival_reported_appeared_is_right() {
        let after_truth = truth(&[("T-1", "press", 0.0), ("T-9", "press", 10.0)]);
        let t = [true_change(TrueKind::Added, "T-9", "press")];
        let after = layout(&[("F-1", "press", 0.0), ("F-3", "press", 10.1)]);
        for kind in [ChangeKind::Added, ChangeKind::Appeared] {
            let s = judge(&after, &after_truth, &t, vec![change(kind, "F-3", "press")]);
            assert!(s.all_right(), "{kind:?}: {s:?}");
        }
        let s = judge(
            &after,
            &after_truth,
            &t,
            vec![change(ChangeKind::Moved, "F-3", "press")],
        );
        assert!(!s.all_right());
    }

    #[test]
    fn a_transient_is_right_unreported_or_appeared_and_wrong_as_a_facility() {
        let after_truth = truth(&[("T-1", "press", 0.0)]);
        let after = layout(&[("F-1", "press", 0.0), ("F-7", "dummy", 6.1)]);
        let ids = IdMap::default();
        let centre = |p: &Placement| [p.position_mm[0] / 1000.0, p.position_mm[1] / 1000.0];
        let people = [person_at(6.0), person_at(12.0)];
        let run = |g: Vec<Change>| {
            let diff = Diff {
                changes: g,
                ..Default::default()
            };
            score_rescan_with_transients(
                &diff,
                &after,
                &ids,
                &[],
                &people,
                &after_truth,
                &centre,
                0.5,
            )
        };
        let s = run(vec![change(ChangeKind::Appeared, "F-7", "dummy")]);
        assert!(s.all_right(), "{s:?}");
        assert_eq!((s.transients_appeared, s.transients_as_facilities), (1, 0));
        let s = run(vec![change(ChangeKind::Added, "F-7", "dummy")]);
        assert_eq!(s.false_changes.len(), 1, "{s:?}");
        assert_eq!((s.transients_appeared, s.transients_as_facilities), (0, 1));
        let s = run(vec![]);
        assert!(s.all_right() && s.transients_appeared == 0);
        // Without the transients, the same `appeared` is a false change.
        let diff = Diff {
            changes: vec![change(ChangeKind::Appeared, "F-7", "dummy")],
            ..Default::default()
        };
        let s = score_rescan(&diff, &after, &ids, &[], &after_truth, &centre, 0.5);
        assert_eq!(s.false_changes.len(), 1);
    }
}
