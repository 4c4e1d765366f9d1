//! Transients in a rescan: people standing or walking in the aisles, and carts
//! or pallet stacks parked there. They are in the scan but are no changes: the
//! truth lists them apart ([`crate::truth::TrueTransient`]).
//!
//! This module owns where they go: on free floor of the changed hall, clear of
//! every machine (and of the old places of moved and removed ones), of the
//! columns, of the scanner stations and of each other.

use std::sync::Arc;

use scan2twin_geom::rng::Rng;

use super::footprint::Footprint;
use super::layout::FloorPlan;
use super::scene::{Transient, TransientKind};
use super::shapes::{cart_mesh, person_mesh};

/// How many transients a rescan gets and where they may stand (none by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransientParams {
    /// People in the aisles.
    pub people: usize,
    /// Carts and pallet stacks in the aisles.
    pub carts: usize,
    /// A person's height is drawn from this range, metres.
    pub person_height_m: [f64; 2],
    /// Share of the people walking (legs striding, arms swinging); the rest stand.
    pub walking_share: f64,
    /// Free floor between a transient and a machine, a column or another transient.
    pub clearance_m: f64,
    /// Free floor between a transient and a wall.
    pub wall_margin_m: f64,
    /// Free floor between a transient and a scanner station (a person right
    /// beside the tripod would hide half the hall).
    pub station_clearance_m: f64,
    /// Draws per transient before giving up on it.
    pub attempts: usize,
}

impl Default for TransientParams {
    fn default() -> Self {
        TransientParams {
            people: 0,
            carts: 0,
            person_height_m: [1.6, 1.9],
            walking_share: 0.5,
            clearance_m: 0.4,
            wall_margin_m: 0.5,
            station_clearance_m: 1.5,
            attempts: 2000,
        }
    }
}

/// Places `params.people` people and `params.carts` carts on the free floor of
/// `plan` (machines and old places in it), clear of `stations`. A transient
/// that finds no room after `params.attempts` draws is left out (a full hall
/// has fewer people in its aisles); the caller sees how many were placed.
pub fn place(
    plan: &FloorPlan,
    stations: &[[f64; 3]],
    params: &TransientParams,
    rng: &mut Rng,
) -> Vec<Transient> {
    let mut plan = plan.clone();
    plan.params.clearance_m = params.clearance_m;
    plan.params.wall_margin_m = params.wall_margin_m;
    plan.params.attempts = params.attempts;
    // Gap tests use the plan's clearance; a square this big keeps the rest.
    let side = 2.0 * (params.station_clearance_m - params.clearance_m).max(0.0);
    plan.fixed.extend(
        stations
            .iter()
            .map(|s| Footprint::square([s[0], s[1]], side)),
    );
    let kinds = std::iter::repeat_n(TransientKind::Person, params.people)
        .chain(std::iter::repeat_n(TransientKind::Cart, params.carts));
    let mut out = Vec::new();
    for kind in kinds {
        let mesh = match kind {
            TransientKind::Person => {
                let h = rng.range(params.person_height_m[0], params.person_height_m[1]);
                person_mesh(h, rng.uniform() < params.walking_share)
            }
            TransientKind::Cart => cart_mesh(rng.next_u64()),
        };
        let Some((world_from_model, outline)) = plan.draw_free_pose(&mesh, rng, None) else {
            continue;
        };
        plan.fixed.push(outline);
        out.push(Transient {
            kind,
            mesh: Arc::new(mesh),
            world_from_model,
        });
    }
    out
}

/// A transient's floor outline.
pub fn footprint(t: &Transient) -> Footprint {
    Footprint::of_mesh(&t.mesh, &t.world_from_model)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::{random_scene, Candidate, LayoutParams, RandomSceneParams};
    use crate::shapes::machine_mesh;

    #[test]
    fn people_and_carts_stand_in_the_aisles_clear_of_machines_and_stations() {
        let cands: Vec<Candidate> = (0..4)
            .map(|i| Candidate::new(format!("m{i}"), machine_mesh(i, [2.5, 1.2, 1.5])))
            .collect();
        let scene = random_scene(&cands, &RandomSceneParams::default(), 3).unwrap();
        let plan = FloorPlan::of_scene(&scene, LayoutParams::default());
        let params = TransientParams {
            people: 5,
            carts: 2,
            ..Default::default()
        };
        let ts = place(&plan, &scene.stations, &params, &mut Rng::new(4));
        assert_eq!(ts.len(), 7);
        assert_eq!(
            ts.iter()
                .filter(|t| t.kind == TransientKind::Person)
                .count(),
            5
        );
        for (i, t) in ts.iter().enumerate() {
            let f = footprint(t);
            for o in &scene.objects {
                assert!(
                    o.footprint().clear_of(&f, 0.4 - 1e-6),
                    "{i} touches {}",
                    o.facility
                );
            }
            for s in &scene.stations {
                assert!(
                    Footprint::point([s[0], s[1]]).clear_of(&f, 1.5 - 1e-6),
                    "{i}"
                );
            }
            for u in &ts[i + 1..] {
                assert!(footprint(u).clear_of(&f, 0.4 - 1e-6));
            }
            let (lo, hi) = t.world_bounds();
            assert!(lo[2].abs() < 1e-5);
            if t.kind == TransientKind::Person {
                assert!((1.6..=1.9 + 1e-5).contains(&hi[2]), "{hi:?}");
            }
        }
        assert_eq!(place(&plan, &scene.stations, &params, &mut Rng::new(4)), ts);
    }

    #[test]
    fn a_rescan_with_people_lists_them_and_scans_them_apart_from_the_machines() {
        use crate::rescan::{rescan, RescanParams};
        use crate::scanner::{simulate, LABEL_TRANSIENT};
        use crate::truth::GroundTruth;
        let cands: Vec<Candidate> = (0..4)
            .map(|i| Candidate::new(format!("m{i}"), machine_mesh(i, [2.5, 1.2, 1.5])))
            .collect();
        let mut scene = random_scene(&cands, &RandomSceneParams::default(), 8).unwrap();
        scene.scanner.step_deg = 1.0;
        let plain = rescan(&scene, &cands, 9, &RescanParams::default()).unwrap();
        let p = RescanParams {
            transients: TransientParams {
                people: 4,
                carts: 1,
                ..Default::default()
            },
            ..Default::default()
        };
        let re = rescan(&scene, &cands, 9, &p).unwrap();
        // The same changes and stations as without people.
        assert_eq!(re.changes.changes, plain.changes.changes);
        assert_eq!(re.scene.stations, plain.scene.stations);
        assert_eq!(re.changes.transients.len(), 5);
        for t in &re.changes.transients {
            for o in &re.scene.objects {
                let (lo, hi) = o.world_bounds();
                let inside = (0..2).all(|k| t.centre_m[k] > lo[k] && t.centre_m[k] < hi[k]);
                assert!(!inside, "{t:?} inside {}", o.facility);
            }
        }
        let scan = simulate(&re.scene).unwrap();
        assert!(
            scan.labels
                .iter()
                .filter(|&&l| l == LABEL_TRANSIENT)
                .count()
                > 100
        );
        let gt = GroundTruth::of_scene(&re.scene, Some(&scan));
        assert_eq!(gt.placements.len(), re.scene.objects.len());
        // The scene written beside the rescan holds no people.
        assert!(crate::scene::Scene::resolve(&re.scene.to_file(), |m| {
            cands
                .iter()
                .find(|c| c.name == m)
                .map(|c| (*c.mesh).clone())
                .ok_or("no such model")
        })
        .unwrap()
        .transients
        .is_empty());
        let json = crate::truth::to_json(&re.changes).unwrap();
        let back: crate::truth::Changes = serde_json::from_str(&json).unwrap();
        assert_eq!(back, re.changes);
        let old: crate::truth::Changes =
            serde_json::from_str(r#"{"from": "a", "to": "b", "changes": [], "unchanged": []}"#)
                .unwrap();
        assert!(old.transients.is_empty() && old.unseen.is_empty());
    }
}
