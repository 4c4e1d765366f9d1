//! Facility-level changes between two layouts (`diff.json` of the contract).
//!
//! Facilities are matched by their stable id first. Those left over on both sides
//! are then paired greedily by distance when they stand within a facility's own
//! size of each other, so two layouts registered independently (ids assigned
//! afresh) still diff as `moved`/`replaced` rather than as a removal plus an
//! arrival. A facility the new scan did not observe is never reported as changed.

use serde::{Deserialize, Serialize};

use super::overlap::footprint_iou;
use super::{Layout, Placement, Status};

/// Thresholds below which a pose difference is noise, not a move.
///
/// A pose is only as sure as the fit it came from: a small object fitted to a
/// sparse, noisy scan (an AGV's lidar) is placed a centimetre or two off
/// whether it moved or not. So the fixed thresholds widen with the fits'
/// residual: a move counts beyond `noise_factor ×` the larger `rmse_m` of the
/// two placements (up to `noise_max_m`), a turn beyond the angle that shifts
/// the facility's far ends by as much.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DiffParams {
    /// Translations up to this count as unchanged (default 0.02 m).
    pub translation_m: f64,
    /// Rotations up to this count as unchanged (default 1°).
    pub rotation_deg: f64,
    /// How many fit residuals a move must exceed (default 2; 0 = the fixed
    /// thresholds alone).
    pub noise_factor: f64,
    /// The residual widens the translation threshold up to this (default 0.04 m):
    /// a creep this long is a move however rough the fit.
    pub noise_max_m: f64,
    /// Another model in one place is `replaced` only when the two footprints'
    /// intersection over union is at least this; else a removal and an
    /// arrival (default 0.5).
    pub replaced_min_iou: f64,
}

impl Default for DiffParams {
    fn default() -> Self {
        DiffParams {
            translation_m: 0.02,
            rotation_deg: 1.0,
            noise_factor: 2.0,
            noise_max_m: 0.04,
            replaced_min_iou: 0.5,
        }
    }
}

impl DiffParams {
    /// The thresholds (m, degrees) for one facility's two placements: the fixed
    /// ones, widened by the fits' residual.
    pub fn thresholds(&self, before: &Placement, after: &Placement) -> (f64, f64) {
        let rmse_m = before.rmse_m.max(after.rmse_m);
        let noise_m =
            (self.noise_factor.max(0.0) * rmse_m).min(self.noise_max_m.max(self.translation_m));
        let translation_m = self.translation_m.max(noise_m);
        let half_length_m = 0.5
            * before.extent_m[0]
                .max(before.extent_m[1])
                .max(after.extent_m[0])
                .max(after.extent_m[1]);
        let noise_deg = if half_length_m > 0.0 {
            (noise_m / half_length_m).atan().to_degrees()
        } else {
            0.0
        };
        (translation_m, self.rotation_deg.max(noise_deg))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ChangeKind {
    /// An unknown object seen again where a previous scan first saw it
    /// (it was `pending`): now a facility.
    Added,
    Removed,
    Moved,
    Replaced,
    /// A person's edit through the API (confirmed, other model, corrected pose, named).
    Manual,
    /// An unknown object seen for the first time: a `pending` placement, not yet
    /// a facility (a cart or a pallet stack may be gone by the next scan).
    Appeared,
}

/// One facility's change.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Change {
    pub kind: ChangeKind,
    pub facility: String,
    /// The model after the change (before it, for `removed`).
    pub model: String,
    /// For `replaced`: the model that stood there before.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub model_before: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub translation_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub rotation_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub before: Option<[[f64; 4]; 4]>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub after: Option<[[f64; 4]; 4]>,
}

/// All changes from one layout to the next.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Diff {
    pub from: String,
    pub to: String,
    pub changes: Vec<Change>,
    /// Facilities seen in both and not moved.
    pub unchanged: Vec<String>,
    /// Facilities the new scan did not see enough of (kept at their last pose).
    #[serde(default)]
    pub not_observed: Vec<String>,
}

impl Diff {
    pub fn is_empty(&self) -> bool {
        self.changes.is_empty()
    }
}

/// Compares `old` to `new`. Output is sorted by facility id, so it is deterministic.
pub fn diff(old: &Layout, new: &Layout, params: &DiffParams) -> Diff {
    let mut out = Diff {
        from: old.scan.file.clone(),
        to: new.scan.file.clone(),
        ..Default::default()
    };
    let (old_left, new_left) = compare_same_ids(old, new, params, &mut out);
    // Pair what is left by proximity: closest pairs first, within the larger footprint.
    let mut old_used = vec![false; old_left.len()];
    let mut new_used = vec![false; new_left.len()];
    for (_, i, j) in proximity_pairs(&old_left, &new_left) {
        if old_used[i] || new_used[j] {
            continue;
        }
        if old_left[i].model != new_left[j].model
            && footprint_iou(old_left[i], new_left[j]) < params.replaced_min_iou
        {
            continue;
        }
        old_used[i] = true;
        new_used[j] = true;
        let mut renamed = new_left[j].clone();
        renamed.facility = old_left[i].facility.clone();
        compare(old_left[i], &renamed, params, &mut out);
    }
    for (p, used) in old_left.iter().zip(&old_used) {
        // A pending object gone by this scan was a transient: no change.
        if !used && p.status != Status::Pending {
            push_whole(ChangeKind::Removed, p, &mut out);
        }
    }
    for (p, used) in new_left.iter().zip(&new_used) {
        if *used || p.status == Status::NotObserved {
            continue;
        }
        let kind = if p.status == Status::Pending {
            ChangeKind::Appeared
        } else {
            ChangeKind::Added
        };
        push_whole(kind, p, &mut out);
    }
    out.changes
        .sort_by(|a, b| a.facility.cmp(&b.facility).then(a.kind.cmp(&b.kind)));
    out.unchanged.sort();
    out.not_observed.sort();
    out
}

/// Compares the placements whose facility id is in both layouts; returns the
/// old and the new placements left without a partner, in layout order.
fn compare_same_ids<'a>(
    old: &'a Layout,
    new: &'a Layout,
    params: &DiffParams,
    out: &mut Diff,
) -> (Vec<&'a Placement>, Vec<&'a Placement>) {
    let mut old_left: Vec<&Placement> = Vec::new();
    let mut new_matched = vec![false; new.placements.len()];
    for before in &old.placements {
        match new
            .placements
            .iter()
            .position(|p| p.facility == before.facility)
        {
            Some(j) => {
                new_matched[j] = true;
                compare(before, &new.placements[j], params, out);
            }
            None => old_left.push(before),
        }
    }
    let new_left: Vec<&Placement> = new
        .placements
        .iter()
        .zip(&new_matched)
        .filter(|(_, m)| !**m)
        .map(|(p, _)| p)
        .collect();
    (old_left, new_left)
}

/// Every (distance, old index, new index) of two placements whose centres lie
/// within half the larger footprint side, closest first (ties by index).
fn proximity_pairs(old_left: &[&Placement], new_left: &[&Placement]) -> Vec<(f64, usize, usize)> {
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, a) in old_left.iter().enumerate() {
        for (j, b) in new_left.iter().enumerate() {
            let (ca, cb) = (a.centre_m(), b.centre_m());
            let d = ((ca[0] - cb[0]).powi(2) + (ca[1] - cb[1]).powi(2) + (ca[2] - cb[2]).powi(2))
                .sqrt();
            let reach = 0.5
                * a.extent_m[0]
                    .max(b.extent_m[0])
                    .max(a.extent_m[1])
                    .max(b.extent_m[1]);
            if d <= reach {
                pairs.push((d, i, j));
            }
        }
    }
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    pairs
}

/// Compares one facility's two placements and records the outcome.
fn compare(before: &Placement, after: &Placement, params: &DiffParams, out: &mut Diff) {
    if after.status == Status::NotObserved {
        out.not_observed.push(before.facility.clone());
        return;
    }
    match (
        before.status == Status::Pending,
        after.status == Status::Pending,
    ) {
        // Seen again where it first appeared: now a facility.
        (true, false) => return push_whole(ChangeKind::Added, after, out),
        // Still only seen once, or not again yet.
        (true, true) => return,
        _ => {}
    }
    if before.model != after.model && footprint_iou(before, after) < params.replaced_min_iou {
        push_whole(ChangeKind::Removed, before, out);
        return push_whole(ChangeKind::Added, after, out);
    }
    let (translation_m, rotation_deg) = pose_change(before, after);
    let (noise_m, noise_deg) = params.thresholds(before, after);
    let kind = if before.model != after.model {
        ChangeKind::Replaced
    } else if translation_m > noise_m || rotation_deg > noise_deg {
        ChangeKind::Moved
    } else {
        out.unchanged.push(before.facility.clone());
        return;
    };
    out.changes.push(Change {
        kind,
        facility: before.facility.clone(),
        model: after.model.clone(),
        model_before: (kind == ChangeKind::Replaced).then(|| before.model.clone()),
        translation_m: Some(translation_m),
        rotation_deg: Some(rotation_deg),
        before: Some(before.world_from_model),
        after: Some(after.world_from_model),
    });
}

/// A change of a whole placement (`added`, `appeared` with its pose after,
/// `removed` with its pose before).
fn push_whole(kind: ChangeKind, p: &Placement, out: &mut Diff) {
    let gone = kind == ChangeKind::Removed;
    out.changes.push(Change {
        kind,
        facility: p.facility.clone(),
        model: p.model.clone(),
        model_before: None,
        translation_m: None,
        rotation_deg: None,
        before: gone.then_some(p.world_from_model),
        after: (!gone).then_some(p.world_from_model),
    });
}

/// How far a facility moved (m, between its box centres) and turned (degrees).
/// For the same model a turn by its symmetry is no turn: an upright turn is
/// reduced by `symmetry_deg`, and its box centre, unlike the model's origin,
/// stays put under such a turn. A layout written before box centres were
/// recorded takes the other side's (the same model has the same box).
pub fn pose_change(before: &Placement, after: &Placement) -> (f64, f64) {
    let (a, b) = (before.pose(), after.pose());
    if before.model != after.model {
        let d = sub(after.centre_m(), before.centre_m());
        return (
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt(),
            a.rotation_to_deg(&b),
        );
    }
    let centre = before
        .box_centre_m
        .or(after.box_centre_m)
        .unwrap_or([0.0; 3]);
    let d = sub(b.apply(centre), a.apply(centre));
    let translation_m = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let symmetry = before.symmetry_deg.or(after.symmetry_deg);
    let relative = a.0.rotation.inverse() * b.0.rotation;
    let axis = relative.scaled_axis();
    let angle_deg = relative.angle().to_degrees();
    // An upright turn: the rotation's axis is vertical (or the turn is nil).
    let upright = angle_deg < 1e-9 || axis.z.abs() >= axis.norm() * (1.0f64).to_radians().cos();
    let rotation_deg = if upright && symmetry.is_some() {
        yaw_change_deg(0.0, angle_deg.copysign(axis.z), symmetry)
    } else {
        angle_deg
    };
    (translation_m, rotation_deg)
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The turn between two yaws (degrees) reduced by a symmetry: the smallest
/// |a − b − k·symmetry| over whole k, or the plain difference in (−180, 180].
pub fn yaw_change_deg(yaw_before_deg: f64, yaw_after_deg: f64, symmetry_deg: Option<f64>) -> f64 {
    let period = symmetry_deg.filter(|s| *s > 0.0).unwrap_or(360.0);
    let d = (yaw_after_deg - yaw_before_deg).rem_euclid(period);
    d.min(period - d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::Pose;
    use crate::rng::Rng;

    #[test]
    fn a_pending_object_appears_then_is_added_when_seen_again_or_goes_quietly() {
        let mut cart = placement("F-0002", "dummy", [5.0, 5.0, 0.0], 0.0);
        cart.status = Status::Pending;
        let before = Layout {
            placements: vec![placement("F-0001", "press", [0.0; 3], 0.0)],
            ..Default::default()
        };
        let mut seen_once = before.clone();
        seen_once.placements.push(cart.clone());
        let d = diff(&before, &seen_once, &DiffParams::default());
        assert_eq!(kinds(&d), [(ChangeKind::Appeared, "F-0002")]);
        // Not seen again yet: nothing; seen again: added; gone: nothing.
        assert!(diff(&seen_once, &seen_once, &DiffParams::default()).is_empty());
        let mut again = seen_once.clone();
        again.placements[1].status = Status::Dummy;
        assert_eq!(
            kinds(&diff(&seen_once, &again, &DiffParams::default())),
            [(ChangeKind::Added, "F-0002")]
        );
        assert!(diff(&seen_once, &before, &DiffParams::default()).is_empty());
    }

    #[test]
    fn another_model_over_one_end_of_the_old_place_is_a_removal_and_an_arrival() {
        let mut conveyor = placement("F-0001", "conveyor", [0.0; 3], 0.0);
        conveyor.extent_m = [9.0, 1.0, 1.0];
        let mut barrier = placement("F-0002", "barrier", [3.7, 0.3, 0.0], 25.0);
        barrier.extent_m = [2.0, 0.6, 0.8];
        let old = Layout {
            placements: vec![conveyor.clone()],
            ..Default::default()
        };
        let new = Layout {
            placements: vec![barrier.clone()],
            ..Default::default()
        };
        let d = diff(&old, &new, &DiffParams::default());
        assert_eq!(
            kinds(&d),
            [
                (ChangeKind::Removed, "F-0001"),
                (ChangeKind::Added, "F-0002")
            ]
        );
        // The same footprint, another model: replaced.
        let mut lathe = conveyor.clone();
        lathe.model = "lathe".into();
        lathe.facility = "F-0003".into();
        let d = diff(
            &old,
            &Layout {
                placements: vec![lathe],
                ..Default::default()
            },
            &DiffParams::default(),
        );
        assert_eq!(kinds(&d), [(ChangeKind::Replaced, "F-0001")]);
    }

    fn kinds(d: &Diff) -> Vec<(ChangeKind, &str)> {
        d.changes
            .iter()
            .map(|c| (c.kind, c.facility.as_str()))
            .collect()
    }

    fn placement(id: &str, model: &str, t: [f64; 3], yaw: f64) -> Placement {
        Placement::new(
            id.into(),
            model.into(),
            Status::Placed,
            &Pose::from_xyz_yaw(t, yaw),
            [2.0, 1.0, 1.5],
        )
    }

    fn random_layout(seed: u64) -> Layout {
        let mut rng = Rng::new(seed);
        let placements = (0..10)
            .map(|i| {
                placement(
                    &format!("F-{:04}", i + 1),
                    &format!("m{}", rng.below(3)),
                    [rng.range(0.0, 30.0), rng.range(0.0, 20.0), 0.0],
                    rng.range(-180.0, 180.0),
                )
            })
            .collect();
        Layout {
            placements,
            ..Default::default()
        }
    }

    #[test]
    fn diff_of_a_layout_with_itself_is_empty() {
        for seed in 0..20 {
            let a = random_layout(seed);
            let d = diff(&a, &a, &DiffParams::default());
            assert!(d.is_empty(), "seed {seed}: {:?}", d.changes);
            assert_eq!(d.unchanged.len(), 10);
        }
    }

    #[test]
    fn each_kind_is_reported() {
        let old = Layout {
            placements: vec![
                placement("F-0001", "lathe", [1.0, 1.0, 0.0], 0.0),
                placement("F-0002", "rack", [5.0, 1.0, 0.0], 0.0),
                placement("F-0003", "press", [9.0, 1.0, 0.0], 0.0),
                placement("F-0004", "mill", [13.0, 1.0, 0.0], 0.0),
                placement("F-0005", "mill", [17.0, 1.0, 0.0], 0.0),
            ],
            ..Default::default()
        };
        let mut new = old.clone();
        new.placements[0] = placement("F-0001", "lathe", [1.01, 1.0, 0.0], 0.5); // noise
        new.placements[1] = placement("F-0002", "rack", [5.0, 4.0, 0.0], 0.0); // moved
        new.placements[2] = placement("F-0003", "drill", [9.0, 1.0, 0.0], 0.0); // replaced
        new.placements.remove(3); // removed
        new.placements[3].status = Status::NotObserved; // F-0005 occluded
        new.placements[3].world_from_model = Pose::from_xyz_yaw([0.0; 3], 0.0).to_rows();
        new.placements
            .push(placement("F-0006", "agv", [20.0, 10.0, 0.0], 0.0)); // added
        let d = diff(&old, &new, &DiffParams::default());
        let kinds: Vec<(&str, ChangeKind)> = d
            .changes
            .iter()
            .map(|c| (c.facility.as_str(), c.kind))
            .collect();
        assert_eq!(
            kinds,
            vec![
                ("F-0002", ChangeKind::Moved),
                ("F-0003", ChangeKind::Replaced),
                ("F-0004", ChangeKind::Removed),
                ("F-0006", ChangeKind::Added)
            ]
        );
        assert_eq!(d.unchanged, vec!["F-0001"]);
        assert_eq!(d.not_observed, vec!["F-0005"]);
        assert!((d.changes[0].translation_m.unwrap() - 3.0).abs() < 1e-9);
    }

    #[test]
    fn fresh_ids_are_paired_by_place() {
        let old = Layout {
            placements: vec![placement("F-0001", "lathe", [1.0, 1.0, 0.0], 0.0)],
            ..Default::default()
        };
        let new = Layout {
            placements: vec![placement("F-0009", "lathe", [1.3, 1.0, 0.0], 0.0)],
            ..Default::default()
        };
        let d = diff(&old, &new, &DiffParams::default());
        assert_eq!(d.changes.len(), 1);
        assert_eq!(d.changes[0].kind, ChangeKind::Moved);
        assert_eq!(d.changes[0].facility, "F-0001");
    }
    #[test]
    fn yaw_changes_are_reduced_by_the_symmetry() {
        assert!((yaw_change_deg(10.0, 99.8, Some(90.0)) - 0.2).abs() < 1e-9);
        assert!((yaw_change_deg(10.0, 99.8, None) - 89.8).abs() < 1e-9);
        assert!((yaw_change_deg(-170.0, 170.0, None) - 20.0).abs() < 1e-9);
        assert!((yaw_change_deg(0.0, 181.0, Some(180.0)) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_symmetric_model_turned_by_its_symmetry_is_unchanged_and_moves_are_measured_at_its_centre()
    {
        let mut old = Layout::default();
        let mut bin = placement("F-0001", "bin", [2.0, 3.0, 0.0], 10.0);
        // The model's origin at a corner of its 1 × 1 m box.
        bin.box_centre_m = Some([0.5, 0.5, 0.6]);
        bin.symmetry_deg = Some(90.0);
        old.placements.push(bin.clone());
        // Turned by a quarter about its box centre (+0.2° of noise): the same surface.
        let turn = |p: &Placement, deg: f64, shift: [f64; 3]| {
            let c = p.centre_m();
            let yaw = (p.yaw_deg + deg).to_radians();
            let origin = [
                c[0] + shift[0] - (0.5 * yaw.cos() - 0.5 * yaw.sin()),
                c[1] + shift[1] - (0.5 * yaw.sin() + 0.5 * yaw.cos()),
                0.0,
            ];
            let mut q = p.clone();
            q.set_pose(&Pose::from_xyz_yaw(origin, p.yaw_deg + deg));
            q
        };
        let mut new = old.clone();
        new.placements[0] = turn(&bin, 90.2, [0.0; 3]);
        let d = diff(&old, &new, &DiffParams::default());
        assert!(d.changes.is_empty(), "{:?}", d.changes);
        // Without the symmetry it is a quarter turn.
        let mut plain = new.clone();
        plain.placements[0].symmetry_deg = None;
        let mut old_plain = old.clone();
        old_plain.placements[0].symmetry_deg = None;
        let d = diff(&old_plain, &plain, &DiffParams::default());
        assert!((d.changes[0].rotation_deg.unwrap() - 90.2).abs() < 1e-6);
        // A true move of 3 m with a half turn: 3 m at the centre, no turn left.
        new.placements[0] = turn(&bin, 180.0, [3.0, 0.0, 0.0]);
        let d = diff(&old, &new, &DiffParams::default());
        assert_eq!(d.changes[0].kind, ChangeKind::Moved);
        assert!((d.changes[0].translation_m.unwrap() - 3.0).abs() < 1e-6);
        assert!(d.changes[0].rotation_deg.unwrap() < 1e-6);
    }

    #[test]
    fn a_rough_fits_noise_is_not_a_move_but_a_creep_beyond_it_is() {
        let one = |shift_m: f64, yaw_deg: f64, rmse_m: f64| {
            let mut before = placement("F-0001", "pallet", [5.0, 5.0, 0.0], 0.0);
            before.rmse_m = rmse_m;
            let mut after = placement("F-0001", "pallet", [5.0 + shift_m, 5.0, 0.0], yaw_deg);
            after.rmse_m = rmse_m;
            let (mut old, mut new) = (Layout::default(), Layout::default());
            old.placements.push(before);
            new.placements.push(after);
            diff(&old, &new, &DiffParams::default()).changes.len()
        };
        // A sharp fit (3 mm): the fixed 2 cm / 1° hold.
        assert_eq!(one(0.025, 0.0, 0.003), 1);
        assert_eq!(one(0.0, 1.5, 0.003), 1);
        // A sparse, noisy fit (15 mm): 2.5 cm and 1.5° are within its noise.
        assert_eq!(one(0.025, 0.0, 0.015), 0);
        assert_eq!(one(0.0, 1.5, 0.015), 0);
        // A 5 cm creep is a move however rough the fit (the widening stops at 4 cm).
        assert_eq!(one(0.05, 0.0, 0.015), 1);
        assert_eq!(one(0.05, 0.0, 0.080), 1);
        // Turned by 10°, a 2 m pallet's ends move 17 cm: a turn.
        assert_eq!(one(0.0, 10.0, 0.015), 1);
        // Off, the fixed thresholds alone decide.
        let params = DiffParams {
            noise_factor: 0.0,
            ..DiffParams::default()
        };
        let mut before = placement("F-0001", "pallet", [5.0, 5.0, 0.0], 0.0);
        before.rmse_m = 0.015;
        let mut after = placement("F-0001", "pallet", [5.025, 5.0, 0.0], 0.0);
        after.rmse_m = 0.015;
        let (mut old, mut new) = (Layout::default(), Layout::default());
        old.placements.push(before);
        new.placements.push(after);
        assert_eq!(diff(&old, &new, &params).changes.len(), 1);
    }
}
