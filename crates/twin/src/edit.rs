//! A person's edit of one facility (the paper's human in the loop, behind
//! `PUT /api/v1/facilities/{id}`): confirm a placement, pick another model (its
//! pose re-fitted from the current one against the last scan), correct the
//! pose, or name a dummy. The result is a new layout and a `manual` change.

use serde::Deserialize;

use super::Twin;
use scan2twin_engine::track::crop::CropIndex;
use scan2twin_engine::track::refine::refine_from;
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::{Change, ChangeKind, Layout, Placement, Pose, Status};

/// What a person may change; every field is optional, at least one is needed.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FacilityEdit {
    /// `true`: the placement is right as it stands; tracking keeps its model.
    pub confirm: Option<bool>,
    /// Another library model (also turns a dummy into that model).
    pub model: Option<String>,
    /// A corrected pose, row-major 4×4 `world_from_model` (metres).
    pub world_from_model: Option<[[f64; 4]; 4]>,
    /// A corrected position (mm) and/or yaw (degrees), upright.
    pub position_mm: Option<[f64; 3]>,
    pub yaw_deg: Option<f64>,
    /// A name for the facility.
    pub name: Option<String>,
}

/// Why an edit was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EditError {
    #[error("no facility {0} in the current layout")]
    UnknownFacility(String),
    #[error("no model {0:?} in the library")]
    UnknownModel(String),
    #[error("world_from_model: {0}")]
    BadPose(String),
    #[error("{0}")]
    Invalid(String),
}

/// Applies `edit` to facility `id` of `layout`. `twin` (with the last scan's
/// `cloud`) re-fits a changed model; without them the model is put at the
/// current pose as it stands.
pub fn apply_edit(
    layout: &Layout,
    id: &str,
    edit: &FacilityEdit,
    twin: Option<&Twin>,
    cloud: Option<&PointCloud>,
) -> Result<(Layout, Change), EditError> {
    if *edit == FacilityEdit::default() {
        return Err(EditError::Invalid(
            "an edit needs at least one of confirm, model, world_from_model, position_mm, yaw_deg, name".into(),
        ));
    }
    let mut out = layout.clone();
    let p = out
        .placements
        .iter_mut()
        .find(|p| p.facility == id)
        .ok_or_else(|| EditError::UnknownFacility(id.to_string()))?;
    let before = p.world_from_model;
    let model_before = p.model.clone();
    let mut pose = p.pose();
    if let Some(rows) = &edit.world_from_model {
        pose = Pose::parse_rows(rows).map_err(EditError::BadPose)?;
    }
    if edit.position_mm.is_some() || edit.yaw_deg.is_some() {
        let t = edit
            .position_mm
            .map_or(pose.translation(), |mm| mm.map(|v| v / 1000.0));
        if t.iter().any(|v| !v.is_finite()) || edit.yaw_deg.is_some_and(|y| !y.is_finite()) {
            return Err(EditError::Invalid(
                "position_mm and yaw_deg must be finite numbers".into(),
            ));
        }
        pose = Pose::from_xyz_yaw(t, edit.yaw_deg.unwrap_or_else(|| pose.yaw_deg()));
    }
    if let Some(model) = &edit.model {
        let fitted = refit(p, model, &pose, twin, cloud)?;
        *p = Placement {
            facility: p.facility.clone(),
            region: p.region.clone(),
            name: p.name.clone(),
            ..fitted
        };
        if let Some(t) = twin {
            t.describe_shape(p);
        }
        pose = p.pose();
    }
    let moved = pose.to_rows() != before;
    p.set_pose(&pose);
    if edit.model.is_some() || moved || edit.confirm == Some(true) {
        p.confirmed = true;
        if p.model != scan2twin_geom::layout::DUMMY_MODEL {
            p.status = Status::Placed;
        }
    }
    if edit.confirm == Some(false) {
        p.confirmed = false;
    }
    if let Some(name) = &edit.name {
        p.name = Some(name.trim().to_string()).filter(|n| !n.is_empty());
    }
    let change = Change {
        kind: ChangeKind::Manual,
        facility: p.facility.clone(),
        model: p.model.clone(),
        model_before: (model_before != p.model).then_some(model_before),
        translation_m: Some(pose.translation_to(&Pose::from_rows(&before))),
        rotation_deg: Some(pose.rotation_to_deg(&Pose::from_rows(&before))),
        before: Some(before),
        after: Some(p.world_from_model),
    };
    Ok((out, change))
}

/// `model` placed from `start`: for a dummy, the model's footprint centre and
/// base go where the box's were; then ICP against the scan when there is one.
fn refit(
    current: &Placement,
    model: &str,
    start: &Pose,
    twin: Option<&Twin>,
    cloud: Option<&PointCloud>,
) -> Result<Placement, EditError> {
    let twin =
        twin.ok_or_else(|| EditError::Invalid("the model library is not available".into()))?;
    let bank = twin.bank();
    let (index, entry) = bank
        .entries()
        .iter()
        .enumerate()
        .find(|(_, e)| e.name == model)
        .ok_or_else(|| EditError::UnknownModel(model.to_string()))?;
    let mut guess = *start;
    if current.status == Status::Dummy {
        // A dummy's pose stands at its box's footprint centre on the floor; a
        // model's origin may be anywhere in its frame: put its footprint centre
        // and base there.
        let centre = [
            (entry.min[0] + entry.max[0]) / 2.0,
            (entry.min[1] + entry.max[1]) / 2.0,
            entry.min[2],
        ];
        guess = start.compose(&Pose::from_xyz_yaw(centre.map(|v| -v), 0.0));
    }
    let extent = [entry.length_m, entry.width_m, entry.height_m];
    let mut placed = Placement::new(
        current.facility.clone(),
        model.to_string(),
        Status::Placed,
        &guess,
        extent,
    );
    if let Some(cloud) = cloud {
        let track = &twin.params().track;
        let crop = CropIndex::build(cloud, track.crop_cell_m);
        match refine_from(cloud, &crop, index, &guess, bank, track, true) {
            Ok(r) => {
                placed = Placement::new(
                    current.facility.clone(),
                    model.to_string(),
                    Status::Placed,
                    &Pose(r.world_from_model),
                    extent,
                );
                placed.rmse_m = r.fit.rmse_m;
                placed.fitness = r.fit.fitness;
                placed.coverage = r.fit.coverage;
            }
            Err(why) => tracing::warn!(
                facility = %current.facility,
                model,
                why = ?why,
                "the model could not be fitted to the scan there: placed at the guess"
            ),
        }
    }
    Ok(placed)
}
