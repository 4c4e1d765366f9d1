//! A facility a person adds: the candidate they chose for a box (re-fitted
//! by ICP from its pose, so its figures are this scan's), or — when no model
//! fits — a dummy of the box, which `POST /facilities/{id}/scanned-model`
//! can later turn into a scanned model. The new layout has one `manual`
//! change whose `before` is absent (the facility was not there).

use super::super::edit::{apply_edit, EditError, FacilityEdit};
use super::super::Twin;
use scan2twin_geom::cloud::{Aabb, PointCloud};
use scan2twin_geom::layout::{Change, ChangeKind, Layout, Placement, Pose, Status, DUMMY_MODEL};

/// What a person adds.
#[derive(Debug, Clone, PartialEq)]
pub struct NewFacility {
    /// Its id (`F-…`), one past every id the twin ever issued.
    pub id: String,
    /// The box it was found in (recorded as its `region`, e.g. `W1`).
    pub region: String,
    pub bounds: Aabb,
    /// The chosen model and where it stands; `None`: a dummy of the box.
    pub model: Option<(String, Pose)>,
}

/// `layout` with `new` added (module doc). The twin and the scan re-fit a
/// model; without the scan the candidate's pose is kept as it is.
pub fn add_facility(
    layout: &Layout,
    new: &NewFacility,
    twin: &Twin,
    cloud: Option<&PointCloud>,
) -> Result<(Layout, Change), EditError> {
    if layout.facility(&new.id).is_some() {
        return Err(EditError::Invalid(format!(
            "{} is in the layout already",
            new.id
        )));
    }
    let mut out = layout.clone();
    let placed = match &new.model {
        Some((model, pose)) => {
            let entry = twin
                .bank()
                .entries()
                .iter()
                .find(|e| &e.name == model)
                .ok_or_else(|| EditError::UnknownModel(model.clone()))?;
            let extent = [entry.length_m, entry.width_m, entry.height_m];
            let mut p = Placement::new(new.id.clone(), model.clone(), Status::Placed, pose, extent);
            p.region = new.region.clone();
            out.placements.push(p);
            let refit = FacilityEdit {
                model: Some(model.clone()),
                world_from_model: Some(pose.to_rows()),
                ..FacilityEdit::default()
            };
            apply_edit(&out, &new.id, &refit, Some(twin), cloud)?.0
        }
        None => {
            out.placements.push(dummy_of(new));
            out
        }
    };
    let p = placed
        .facility(&new.id)
        .ok_or_else(|| EditError::UnknownFacility(new.id.clone()))?;
    let change = Change {
        kind: ChangeKind::Manual,
        facility: p.facility.clone(),
        model: p.model.clone(),
        model_before: None,
        translation_m: None,
        rotation_deg: None,
        before: None,
        after: Some(p.world_from_model),
    };
    Ok((placed, change))
}

/// A dummy standing at the box's footprint centre on its floor, of its size.
fn dummy_of(new: &NewFacility) -> Placement {
    let (c, e) = (new.bounds.center(), new.bounds.extent());
    let pose = Pose::from_xyz_yaw([c[0], c[1], new.bounds.min[2]], 0.0);
    let mut p = Placement::new(new.id.clone(), DUMMY_MODEL.into(), Status::Dummy, &pose, e);
    p.region = new.region.clone();
    p.confirmed = true;
    p.reason = Some("a person's box: no library model fits it".into());
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dummy_stands_on_the_floor_of_its_box_at_its_centre() {
        let new = NewFacility {
            id: "F-0009".into(),
            region: "W1".into(),
            bounds: Aabb {
                min: [1.0, 2.0, 0.1],
                max: [3.0, 3.0, 1.6],
            },
            model: None,
        };
        let p = dummy_of(&new);
        assert_eq!(p.position_mm, [2000.0, 2500.0, 100.0]);
        assert_eq!(p.extent_m, [2.0, 1.0, 1.5]);
        assert_eq!((p.status, p.region.as_str()), (Status::Dummy, "W1"));
    }
}
