//! A rescan's new objects before they become facilities: a person in an aisle
//! (or a crumb below the smallest facility) is dropped; anything else new is
//! `pending` (the diff says `appeared`) until the next scan that sees its
//! place sees it again — then tracking gives it its status and the diff says
//! `added`. A pending object the next scan did not see stays pending; one
//! whose place it saw empty was a transient and goes without a change.

use scan2twin_engine::track::new_objects::NewObjectParams;
use scan2twin_engine::track::{FacilityTrack, Resolution};
use scan2twin_geom::layout::{Layout, Status, DUMMY_MODEL};

/// Applies the module doc to a rescan's tracked `layout` and `facilities`.
pub(super) fn settle_new_objects(
    previous: &Layout,
    layout: &mut Layout,
    facilities: &mut Vec<FacilityTrack>,
    params: &NewObjectParams,
) {
    let mut dropped: Vec<String> = Vec::new();
    for f in facilities.iter() {
        if !matches!(f.resolution, Resolution::Added { .. }) {
            continue;
        }
        let Some(p) = layout
            .placements
            .iter_mut()
            .find(|p| p.facility == f.facility)
        else {
            continue;
        };
        if p.model == DUMMY_MODEL {
            if let Some(why) = params.transient(p.extent_m) {
                tracing::info!(extent_m = ?p.extent_m, why, "a new object is not a facility");
                dropped.push(p.facility.clone());
                continue;
            }
        }
        if params.pending {
            p.status = Status::Pending;
            p.reason = Some(match p.reason.take() {
                Some(r) => format!("seen once ({r}); a facility when the next scan sees it again"),
                None => "seen once; a facility when the next scan sees it again".into(),
            });
        }
    }
    layout.placements.retain(|p| !dropped.contains(&p.facility));
    facilities.retain(|f| !dropped.contains(&f.facility));
    for p in &mut layout.placements {
        let was_pending = previous
            .facility(&p.facility)
            .is_some_and(|q| q.status == Status::Pending);
        if was_pending && p.status == Status::NotObserved {
            p.status = Status::Pending;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scan2twin_geom::layout::{Placement, Pose};

    fn new_object(id: &str, model: &str, extent_m: [f64; 3]) -> (Placement, FacilityTrack) {
        let p = Placement::new(
            id.into(),
            model.into(),
            Status::Dummy,
            &Pose::identity(),
            extent_m,
        );
        let added = Resolution::Added {
            region: "R1".into(),
        };
        (p, FacilityTrack::new(id, model, added))
    }

    #[test]
    fn a_person_goes_a_cart_waits_and_an_unseen_pending_object_keeps_waiting() {
        let (person, t1) = new_object("F-0002", DUMMY_MODEL, [0.5, 0.4, 1.8]);
        let (cart, t2) = new_object("F-0003", DUMMY_MODEL, [1.2, 0.8, 1.0]);
        let mut earlier = Placement::new(
            "F-0001".into(),
            "bin".into(),
            Status::Pending,
            &Pose::identity(),
            [1.0; 3],
        );
        let previous = Layout {
            placements: vec![earlier.clone()],
            ..Default::default()
        };
        earlier.status = Status::NotObserved;
        let mut layout = Layout {
            placements: vec![earlier, person, cart],
            ..Default::default()
        };
        let mut facilities = vec![t1, t2];
        settle_new_objects(
            &previous,
            &mut layout,
            &mut facilities,
            &NewObjectParams::default(),
        );
        let got: Vec<(&str, Status)> = layout
            .placements
            .iter()
            .map(|p| (p.facility.as_str(), p.status))
            .collect();
        assert_eq!(
            got,
            [("F-0001", Status::Pending), ("F-0003", Status::Pending)]
        );
        assert_eq!(facilities.len(), 1);
    }
}
