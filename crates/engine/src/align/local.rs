//! Local alignment: a rescan whose map is bent, corrected per neighbourhood.
//!
//! An AGV's or a mobile mapper's SLAM poses drift along its path: by its end
//! the map can be some centimetres and tenths of a degree off, and differently
//! so in each part of the hall. One rigid site transform ([`super::settle`])
//! cannot absorb that; unchanged machines would come out moved. After it, every
//! facility is corrected once more by its own neighbourhood: the facilities
//! that stayed (tracking re-registered them from their last poses) each show
//! the map's error where they stand, and a facility's correction is the upright
//! motion that best explains its neighbours' changes, each weighed by a
//! Gaussian of its distance — leaving the facility itself out, so that its own
//! move is measured against its surroundings and never absorbed.
//!
//! Which facilities stayed is decided with the same test: a tracked facility
//! whose change its neighbourhood does not explain (within `agree_m` at a
//! footprint corner) moved itself, and vouches for no one (a few rounds).
//! Nor does one that no other stayed facility is near enough to judge: alone,
//! its change is as likely its own move (a machine turned by 10°) as the
//! map's, and taking it for the map's would carry that move onto every
//! facility around it. So a correction always rests on at least two tracked
//! facilities that agree.
//!
//! The honest limit: where a whole neighbourhood moved together, its members
//! explain each other and none is reported moved. A correction larger than a
//! map plausibly bends (`max_shift_m`) makes its facilities `uncertain`, with
//! the reason said, rather than reporting them all moved or all unchanged.

use super::settle::{corner_pairs, SettleParams};
use super::upright::fit_upright_weighted;
use crate::fit::bank::ModelBank;
use scan2twin_geom::layout::{Layout, LocalShift, Pose, Status};

/// Settings of local alignment (`[align.local]`), with defaults for halls.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LocalParams {
    /// Correct each facility by its neighbourhood after settling. Default true.
    pub enabled: bool,
    /// Neighbours weigh by a Gaussian of their distance with this spread (m). Default 6.
    pub radius_m: f64,
    /// A correction needs its neighbours to weigh at least this in all (a
    /// neighbour standing at the facility weighs 1). Default 0.3.
    pub min_weight: f64,
    /// A tracked facility whose change its neighbourhood does not explain within
    /// this at every footprint corner moved itself (m). Default 0.015.
    pub agree_m: f64,
    /// A correction that moves a facility's box centre farther than this is no
    /// bent map but a neighbourhood that moved together: its facilities become
    /// `uncertain` (m). Default 0.12.
    pub max_shift_m: f64,
}

impl Default for LocalParams {
    fn default() -> Self {
        LocalParams {
            enabled: true,
            radius_m: 6.0,
            min_weight: 0.3,
            agree_m: 0.015,
            max_shift_m: 0.12,
        }
    }
}

/// Rounds of telling the facilities that stayed from those that moved.
const ROUNDS: usize = 4;

/// A tracked facility that may vouch for its neighbours.
struct Anchor {
    facility: String,
    /// Its box centre at the last pose, on the plan (m).
    centre_m: [f64; 2],
    /// Footprint corners at the new pose and at the last.
    pairs: Vec<([f64; 3], [f64; 3])>,
}

/// Corrects every placement of `layout` by its neighbourhood (module doc), from
/// the facilities `tracked` re-registered from their poses in `previous`; a
/// corrected pose within `snap`'s distances of the last keeps the last. Returns
/// how many placements were corrected.
pub fn settle_locally(
    previous: &Layout,
    layout: &mut Layout,
    tracked: &[&str],
    bank: &ModelBank,
    snap: &SettleParams,
    params: &LocalParams,
) -> usize {
    if !params.enabled {
        return 0;
    }
    let anchors: Vec<Anchor> = tracked
        .iter()
        .filter_map(|id| {
            let pairs = corner_pairs(previous, layout, id, bank)?;
            let c = previous.facility(id)?.centre_m();
            Some(Anchor {
                facility: id.to_string(),
                centre_m: [c[0], c[1]],
                pairs,
            })
        })
        .collect();
    let stayed = stayed(&anchors, params);
    let mut corrected = 0;
    for p in &mut layout.placements {
        let c = p.centre_m();
        let own = anchors.iter().position(|a| a.facility == p.facility);
        let Some((field, neighbours)) = field_at(&anchors, &stayed, [c[0], c[1]], own, params)
        else {
            continue;
        };
        let moved = field.compose(&p.pose());
        let shift = [0, 1, 2].map(|k| field.apply(c)[k] - c[k]);
        let last = previous.facility(&p.facility).map(|q| q.pose());
        match last {
            Some(last)
                if moved.translation_to(&last) < snap.snap_m
                    && moved.rotation_to_deg(&last) < snap.snap_deg =>
            {
                p.set_pose(&last)
            }
            _ => p.set_pose(&moved),
        }
        if shift.iter().map(|v| v * v).sum::<f64>().sqrt() > params.max_shift_m {
            p.status = Status::Uncertain;
            p.reason = Some(format!(
                "its neighbourhood moved together by {:.0} mm against the site: a bent map or a moved group, the scan cannot tell",
                1000.0 * (shift[0].hypot(shift[1]))
            ));
        }
        p.local_shift = Some(LocalShift {
            shift_m: shift,
            yaw_deg: field.yaw_deg(),
            neighbours,
        });
        corrected += 1;
    }
    corrected
}

/// Which anchors stayed: those whose change their neighbourhood explains,
/// decided over a few rounds (each round's verdicts weigh in the next).
fn stayed(anchors: &[Anchor], params: &LocalParams) -> Vec<bool> {
    let mut stayed = vec![true; anchors.len()];
    for _ in 0..ROUNDS {
        let next: Vec<bool> = anchors
            .iter()
            .enumerate()
            .map(
                |(j, a)| match field_at(anchors, &stayed, a.centre_m, Some(j), params) {
                    Some((field, _)) => a.pairs.iter().all(|(new, old)| {
                        let m = field.apply(*new);
                        (0..3).map(|k| (m[k] - old[k]).powi(2)).sum::<f64>().sqrt() < params.agree_m
                    }),
                    // Nobody near enough to judge it: unconfirmed, it vouches for no one.
                    None => false,
                },
            )
            .collect();
        if next == stayed {
            break;
        }
        stayed = next;
    }
    stayed
}

/// The correction at plan point `at`: the upright motion that best takes the
/// stayed anchors' new footprint corners onto their last, each anchor weighed
/// by its distance (leaving out anchor `own`), and how many anchors weighed in;
/// `None` when they weigh less than `min_weight` in all.
fn field_at(
    anchors: &[Anchor],
    stayed: &[bool],
    at: [f64; 2],
    own: Option<usize>,
    params: &LocalParams,
) -> Option<(Pose, usize)> {
    let (mut a, mut b, mut w) = (Vec::new(), Vec::new(), Vec::new());
    let (mut total, mut neighbours) = (0.0, 0);
    for (k, anchor) in anchors.iter().enumerate() {
        if Some(k) == own || !stayed[k] {
            continue;
        }
        let d = (anchor.centre_m[0] - at[0]).hypot(anchor.centre_m[1] - at[1]);
        let weight = (-0.5 * (d / params.radius_m).powi(2)).exp();
        total += weight;
        neighbours += usize::from(weight >= 0.05);
        for (new, old) in &anchor.pairs {
            a.push(*new);
            b.push(*old);
            w.push(weight / anchor.pairs.len() as f64);
        }
    }
    (total >= params.min_weight).then(|| (fit_upright_weighted(&a, &b, &w), neighbours))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::tests::{cube_bank, cube_entry};
    use scan2twin_geom::layout::Placement;

    /// A layout of cubes at the given plan positions, facility ids F-1, F-2, ….
    fn cubes(at: &[([f64; 2], f64)]) -> Layout {
        let e = cube_entry();
        Layout {
            placements: at
                .iter()
                .enumerate()
                .map(|(i, (xy, yaw))| {
                    let pose = Pose::from_xyz_yaw([xy[0], xy[1], 0.0], *yaw);
                    let mut p = Placement::new(
                        format!("F-{}", i + 1),
                        e.name.clone(),
                        Status::Placed,
                        &pose,
                        [1.0, 1.0, 1.0],
                    );
                    p.box_centre_m = Some([0.0, 0.0, 0.5]);
                    p
                })
                .collect(),
            ..Layout::default()
        }
    }

    /// The hall of the tests: nine cubes on a 5 m grid.
    fn grid() -> Vec<([f64; 2], f64)> {
        (0..9)
            .map(|i| {
                (
                    [(i % 3) as f64 * 5.0, (i / 3) as f64 * 5.0],
                    10.0 * i as f64,
                )
            })
            .collect()
    }

    /// `layout` bent as a drifting map bends it: shifted by `per_m` per metre
    /// along x and turned by `deg_per_m` per metre.
    fn bent(layout: &Layout, per_m: [f64; 2], deg_per_m: f64) -> Layout {
        let mut out = layout.clone();
        for p in &mut out.placements {
            let x = p.centre_m()[0];
            let drift = Pose::from_xyz_yaw([per_m[0] * x, per_m[1] * x, 0.0], deg_per_m * x);
            let c = p.centre_m();
            let about = Pose::from_xyz_yaw([c[0], c[1], 0.0], 0.0);
            let local = about.compose(&drift).compose(&about.inverse());
            p.set_pose(&local.compose(&p.pose()));
        }
        out
    }

    fn ids(layout: &Layout) -> Vec<String> {
        layout
            .placements
            .iter()
            .map(|p| p.facility.clone())
            .collect()
    }

    #[test]
    fn a_bent_map_is_straightened_and_a_creep_in_it_measured() {
        let previous = cubes(&grid());
        let mut now = bent(&previous, [0.0015, 0.001], 0.01);
        // F-5 (the middle) crept 6 cm along y as well.
        let p = &mut now.placements[4];
        let crept = Pose::from_xyz_yaw([0.0, 0.06, 0.0], 0.0).compose(&p.pose());
        p.set_pose(&crept);
        let all = ids(&previous);
        let tracked: Vec<&str> = all.iter().map(String::as_str).collect();
        let bank = cube_bank();
        let n = settle_locally(
            &previous,
            &mut now,
            &tracked,
            &bank,
            &SettleParams::default(),
            &LocalParams::default(),
        );
        assert_eq!(n, 9);
        for (p, q) in now.placements.iter().zip(&previous.placements) {
            let (d, t) = (
                p.pose().translation_to(&q.pose()),
                p.pose().rotation_to_deg(&q.pose()),
            );
            if p.facility == "F-5" {
                assert!((d - 0.06).abs() < 0.01 && t < 0.2, "the creep: {d} m, {t}°");
            } else {
                assert!(d < 0.01 && t < 0.1, "{}: {d} m {t}° left", p.facility);
            }
        }
    }

    #[test]
    fn an_unbent_map_keeps_every_pose_and_a_moved_group_is_uncertain() {
        let previous = cubes(&grid());
        let all = ids(&previous);
        let tracked: Vec<&str> = all.iter().map(String::as_str).collect();
        let bank = cube_bank();
        let mut same = previous.clone();
        let snap = SettleParams::default();
        settle_locally(
            &previous,
            &mut same,
            &tracked,
            &bank,
            &snap,
            &LocalParams::default(),
        );
        for (p, q) in same.placements.iter().zip(&previous.placements) {
            assert!(p.pose().translation_to(&q.pose()) < 1e-9, "{}", p.facility);
            assert!(p.pose().rotation_to_deg(&q.pose()) < 1e-9, "{}", p.facility);
        }
        // The whole hall's left column (x = 0) and middle moved 0.3 m together.
        let mut group = previous.clone();
        for p in group
            .placements
            .iter_mut()
            .filter(|p| p.centre_m()[0] < 6.0)
        {
            let moved = Pose::from_xyz_yaw([0.0, 0.3, 0.0], 0.0).compose(&p.pose());
            p.set_pose(&moved);
        }
        let params = LocalParams {
            radius_m: 3.0,
            ..LocalParams::default()
        };
        settle_locally(&previous, &mut group, &tracked, &bank, &snap, &params);
        let uncertain = group
            .placements
            .iter()
            .filter(|p| p.status == Status::Uncertain);
        assert!(uncertain.count() >= 3, "{:#?}", group.placements);
    }

    /// A rescan of a hall whose one tracked facility turned by 10° and moved,
    /// with two facilities found afresh around it: nothing confirms that the
    /// map bent there, so the found ones keep the poses registration gave.
    #[test]
    fn one_facility_that_moved_alone_corrects_no_one() {
        let previous = cubes(&[([0.0, 0.0], 0.0)]);
        let mut now = cubes(&[([0.0, 0.0], 0.0), ([3.0, 1.0], 30.0), ([-2.0, 2.0], 70.0)]);
        let turned = Pose::from_xyz_yaw([0.2, 0.1, 0.0], 10.0).compose(&now.placements[0].pose());
        now.placements[0].set_pose(&turned);
        let before = now.clone();
        let bank = cube_bank();
        let n = settle_locally(
            &previous,
            &mut now,
            &["F-1"],
            &bank,
            &SettleParams::default(),
            &LocalParams::default(),
        );
        assert_eq!(n, 0, "{:#?}", now.placements);
        assert_eq!(now, before);
    }

    #[test]
    fn disabled_or_alone_it_changes_nothing() {
        let previous = cubes(&[([0.0, 0.0], 0.0)]);
        let mut now = bent(&previous, [0.01, 0.0], 0.0);
        let before = now.clone();
        let all = ids(&previous);
        let tracked: Vec<&str> = all.iter().map(String::as_str).collect();
        let bank = cube_bank();
        let snap = SettleParams::default();
        assert_eq!(
            settle_locally(
                &previous,
                &mut now,
                &tracked,
                &bank,
                &snap,
                &LocalParams::default()
            ),
            0
        );
        let off = LocalParams {
            enabled: false,
            ..LocalParams::default()
        };
        assert_eq!(
            settle_locally(&previous, &mut now, &tracked, &bank, &snap, &off),
            0
        );
        assert_eq!(now, before);
    }
}
