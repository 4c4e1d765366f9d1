//! `POST /api/v1/facilities/{id}/register`: the paper's "trigger a
//! recalculation of the registration" for one facility. Its box on the last
//! scan (the model's box at its pose, grown by `margin_m`, so a pose a person
//! spoiled still holds the machine's points) is registered again — against
//! every candidate the size preselection proposes, or one `model` — and the
//! ranked candidates are answered; nothing is stored. Accepting one is a
//! `PUT /facilities/{id}` with its model and pose (the edit path: `If-Match`,
//! the editor role, a `manual` version).

use std::sync::Arc;

use axum::extract::State;
use axum::Json;
use serde::Deserialize;
use utoipa::ToSchema;

use super::error::{ApiError, ApiResult, JsonBody, PathArg};
use super::site::Site;
use super::workbench::{layout_and_scan, refused, with_twin, Candidates};
use crate::state::Hub;
use scan2twin_geom::layout::Placement;
use scan2twin_twin::scanned::box_of;
use scan2twin_twin::workbench::BoxQuery;

/// Default growth of the facility's box on every side, metres.
const MARGIN_M: f64 = 0.3;
/// The box reaches this far below the facility's base (the floor it stands on), metres.
const BELOW_BASE_M: f64 = 0.05;

/// What to register the facility's box with.
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RegisterRequest {
    /// Register with this library model only; absent: every candidate.
    pub model: Option<String>,
    /// Relative size tolerance of the preselection (0.15 = ±15 %).
    pub tolerance: Option<f64>,
    /// Grow the facility's box by this on every side (m). Default 0.3.
    pub margin_m: Option<f64>,
}

#[utoipa::path(post, path = "/facilities/{id}/register", tag = "workbench",
    params(("id" = String, Path, description = "Facility id, F-…")),
    request_body = RegisterRequest,
    responses((status = 200, description = "The facility's box re-registered on the last scan: ranked candidates", body = Candidates),
        (status = 400, description = "A bad tolerance or margin", body = super::openapi::ErrorBody),
        (status = 401, description = "Token missing or unknown", body = super::openapi::ErrorBody),
        (status = 403, description = "The token's role is below editor", body = super::openapi::ErrorBody),
        (status = 404, description = "No such facility, no layout, no library, or no such model", body = super::openapi::ErrorBody),
        (status = 409, description = "The model bank is being rebuilt; Retry-After says when to try again", body = super::openapi::ErrorBody)),
    security((), ("bearer" = [])))]
pub async fn register(
    State(hub): State<Arc<Hub>>,
    site: Site,
    PathArg(id): PathArg<String>,
    JsonBody(request): JsonBody<RegisterRequest>,
) -> ApiResult<Json<Candidates>> {
    let margin_m = request.margin_m.unwrap_or(MARGIN_M);
    if !(0.0..=5.0).contains(&margin_m) {
        return Err(ApiError::bad_request(format!(
            "margin_m must be between 0 and 5 m, got {margin_m}"
        )));
    }
    let (info, layout, cloud) = layout_and_scan(&hub, &site, None).await?;
    let placement = layout
        .facility(&id)
        .ok_or_else(|| ApiError::not_found(format!("no facility {id} in the current layout")))?;
    let query = BoxQuery {
        id: if placement.region.is_empty() {
            id.clone()
        } else {
            placement.region.clone()
        },
        corners: grown_box(placement, margin_m),
        models: request.model.map(|m| vec![m]),
        tolerance: request.tolerance,
    };
    let reg = with_twin(&hub, format!("re-registering {id}"), move |twin| {
        twin.register_box(&cloud, &query).map_err(refused)
    })
    .await?;
    Ok(Json(Candidates::of(reg, &info, &layout)))
}

/// The axis-aligned box around `p`'s model box at its pose, grown by `margin_m`
/// sideways and above, and reaching just below its base.
fn grown_box(p: &Placement, margin_m: f64) -> [[f64; 3]; 2] {
    let b = box_of(p);
    let [l, w, h] = b.extent_m;
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for sx in [-0.5, 0.5] {
        for sy in [-0.5, 0.5] {
            for z in [0.0, h] {
                let c = b.world_from_box.apply([sx * l, sy * w, z]);
                for k in 0..3 {
                    lo[k] = lo[k].min(c[k]);
                    hi[k] = hi[k].max(c[k]);
                }
            }
        }
    }
    [
        [lo[0] - margin_m, lo[1] - margin_m, lo[2] - BELOW_BASE_M],
        [hi[0] + margin_m, hi[1] + margin_m, hi[2] + margin_m],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use scan2twin_geom::layout::{Pose, Status, DUMMY_MODEL};

    #[test]
    fn a_turned_box_grows_to_hold_its_corners_and_the_margin() {
        let p = Placement::new(
            "F-0001".into(),
            DUMMY_MODEL.into(),
            Status::Dummy,
            &Pose::from_xyz_yaw([5.0, 3.0, 0.0], 90.0),
            [2.0, 1.0, 1.5],
        );
        let [lo, hi] = grown_box(&p, 0.3);
        let near = |a: f64, b: f64| (a - b).abs() < 1e-9;
        assert!(near(lo[0], 4.2) && near(hi[0], 5.8), "{lo:?} {hi:?}");
        assert!(near(lo[1], 1.7) && near(hi[1], 4.3), "{lo:?} {hi:?}");
        assert!(near(lo[2], -0.05) && near(hi[2], 1.8), "{lo:?} {hi:?}");
    }
}
