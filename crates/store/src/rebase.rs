//! Carrying people's edits onto a scan's result (issue 31).
//!
//! A scan is processed against the version that was current when it started
//! (`base`); people may confirm, name or re-model facilities while it runs
//! (`edited` is the newest version, their last edit). When the scan commits, it
//! takes each edited facility's person-made fields from `edited` — what the
//! person changed relative to `base` — onto the scan's placement:
//!
//! - a name carries over;
//! - a confirmation (or its withdrawal) carries over, and a confirmed
//!   facility that is not a dummy is `placed`;
//! - a model or pose the person chose wins whole (model, pose, extent, fit);
//!   so does the person's placement of a confirmed facility whose model the
//!   scan changed (the person wins for what they confirmed);
//! - an edit of a facility the scan no longer holds is reported as dropped,
//!   never lost silently (the caller turns it into an `edit_dropped` event).
//!
//! Pure: no SQL, so the rules are tested on plain layouts.

use scan2twin_geom::layout::{Layout, Placement, Status, DUMMY_MODEL};

/// One manual change since the scan's base: which facility, whose, in which version.
#[derive(Debug, Clone, PartialEq)]
pub struct Touched {
    pub facility: String,
    pub by: Option<String>,
    pub version: i64,
}

/// The scan's layout with the edits carried over, and what was and was not.
#[derive(Debug, Clone, PartialEq)]
pub struct Rebased {
    pub layout: Layout,
    pub carried: Vec<Touched>,
    pub dropped: Vec<Touched>,
}

impl Rebased {
    /// The new version's note: which manual versions it was rebased onto.
    pub fn note(&self) -> String {
        let mut versions: Vec<i64> = self
            .carried
            .iter()
            .chain(&self.dropped)
            .map(|t| t.version)
            .collect();
        versions.sort_unstable();
        versions.dedup();
        if versions.is_empty() {
            return String::new();
        }
        let list: Vec<String> = versions.iter().map(|v| format!("v{v}")).collect();
        let mut note = format!("rebased onto manual edits {}", list.join(", "));
        if !self.dropped.is_empty() {
            let gone: Vec<&str> = self.dropped.iter().map(|t| t.facility.as_str()).collect();
            note.push_str(&format!(
                "; dropped (facility removed): {}",
                gone.join(", ")
            ));
        }
        note
    }
}

/// `scanned` with the person-made fields of every `touched` facility taken
/// from `edited` (relative to `base`, the version the scan started from).
pub fn rebase(
    base: Option<&Layout>,
    edited: &Layout,
    touched: &[Touched],
    scanned: &Layout,
) -> Rebased {
    let mut out = Rebased {
        layout: scanned.clone(),
        carried: Vec::new(),
        dropped: Vec::new(),
    };
    // The last edit of each facility stands for all of them.
    let mut last: Vec<&Touched> = Vec::new();
    for t in touched {
        match last.iter_mut().find(|l| l.facility == t.facility) {
            Some(l) => *l = t,
            None => last.push(t),
        }
    }
    for t in last {
        let Some(person) = edited.facility(&t.facility) else {
            continue;
        };
        let before = base.and_then(|b| b.facility(&t.facility));
        match out
            .layout
            .placements
            .iter_mut()
            .find(|p| p.facility == t.facility)
        {
            Some(target) => {
                carry(before, person, target);
                out.carried.push(t.clone());
            }
            None => out.dropped.push(t.clone()),
        }
    }
    out
}

/// The person's fields of `person` (what differs from `before`) onto `target`.
fn carry(before: Option<&Placement>, person: &Placement, target: &mut Placement) {
    let changed_model = before.is_none_or(|b| b.model != person.model);
    let changed_pose =
        before.is_none_or(|b| !same_pose(&b.world_from_model, &person.world_from_model));
    let overruled = person.confirmed && target.model != person.model;
    if changed_model || changed_pose || overruled {
        let (name, confirmed) = (target.name.clone(), target.confirmed);
        *target = Placement {
            name,
            confirmed,
            ..person.clone()
        };
    }
    if before.is_none_or(|b| b.name != person.name) {
        target.name = person.name.clone();
    }
    if person.confirmed {
        target.confirmed = true;
    }
    if before.is_some_and(|b| b.confirmed) && !person.confirmed {
        target.confirmed = false;
    }
    if target.confirmed && target.model != DUMMY_MODEL {
        target.status = Status::Placed;
    }
}

/// Whether two poses are the same but for rounding (an edit that only
/// confirms writes its pose back through `Pose`, which may move the last bit).
fn same_pose(a: &[[f64; 4]; 4], b: &[[f64; 4]; 4]) -> bool {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .all(|(x, y)| (x - y).abs() <= POSE_TOLERANCE)
}

/// Below this (metres, or rotation-matrix entries) two poses are one.
const POSE_TOLERANCE: f64 = 1e-9;

#[cfg(test)]
mod tests {
    use super::*;
    use scan2twin_geom::layout::Pose;

    fn layout(placements: Vec<Placement>) -> Layout {
        Layout {
            placements,
            ..Layout::default()
        }
    }

    fn at(id: &str, model: &str, x: f64) -> Placement {
        Placement::new(
            id.into(),
            model.into(),
            Status::Uncertain,
            &Pose::from_xyz_yaw([x, 0.0, 0.0], 0.0),
            [1.0, 1.0, 1.0],
        )
    }

    fn touched(id: &str, version: i64) -> Touched {
        Touched {
            facility: id.into(),
            by: Some("anna".into()),
            version,
        }
    }

    #[test]
    fn a_name_and_a_confirmation_carry_onto_the_scans_pose() {
        let base = layout(vec![at("F-0001", "press", 1.0), at("F-0002", "bin", 5.0)]);
        let mut edited = base.clone();
        edited.placements[0].name = Some("press-A".into());
        edited.placements[0].confirmed = true;
        let scanned = layout(vec![at("F-0001", "press", 1.5), at("F-0002", "bin", 6.0)]);
        let r = rebase(Some(&base), &edited, &[touched("F-0001", 2)], &scanned);
        let p = &r.layout.placements[0];
        assert_eq!(p.name.as_deref(), Some("press-A"));
        assert!(p.confirmed);
        assert_eq!(p.status, Status::Placed);
        assert!(
            (p.world_from_model[0][3] - 1.5).abs() < 1e-12,
            "the scan's pose stays"
        );
        assert_eq!(
            r.layout.placements[1], scanned.placements[1],
            "untouched facility"
        );
        assert!(r.dropped.is_empty());
        assert_eq!(r.note(), "rebased onto manual edits v2");
    }

    #[test]
    fn a_chosen_model_wins_and_a_removed_facility_is_reported() {
        let base = layout(vec![at("F-0001", "press", 1.0), at("F-0002", "bin", 5.0)]);
        let mut edited = base.clone();
        edited.placements[0] = at("F-0001", "lathe", 1.2);
        edited.placements[0].confirmed = true;
        edited.placements[1].name = Some("old bin".into());
        let scanned = layout(vec![at("F-0001", "press", 1.0)]);
        let r = rebase(
            Some(&base),
            &edited,
            &[touched("F-0001", 2), touched("F-0002", 3)],
            &scanned,
        );
        assert_eq!(r.layout.placements[0].model, "lathe");
        assert!((r.layout.placements[0].world_from_model[0][3] - 1.2).abs() < 1e-12);
        assert_eq!(r.dropped, vec![touched("F-0002", 3)]);
        assert!(
            r.note().contains("dropped (facility removed): F-0002"),
            "{}",
            r.note()
        );
    }

    #[test]
    fn a_confirmation_whose_pose_only_rounded_keeps_the_scans_pose() {
        let base = layout(vec![at("F-0001", "press", 1.0)]);
        let mut edited = base.clone();
        edited.placements[0].world_from_model[0][3] += 1e-13;
        edited.placements[0].confirmed = true;
        let scanned = layout(vec![at("F-0001", "press", 3.0)]);
        let r = rebase(Some(&base), &edited, &[touched("F-0001", 2)], &scanned);
        assert!((r.layout.placements[0].world_from_model[0][3] - 3.0).abs() < 1e-12);
        assert!(r.layout.placements[0].confirmed);
    }

    #[test]
    fn nothing_touched_leaves_the_scan_as_it_is() {
        let base = layout(vec![at("F-0001", "press", 1.0)]);
        let scanned = layout(vec![at("F-0001", "press", 2.0)]);
        let r = rebase(Some(&base), &base, &[], &scanned);
        assert_eq!(r.layout, scanned);
        assert_eq!(r.note(), "");
    }
}
