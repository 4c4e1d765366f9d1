//! `POST /api/v1/regions` and `POST /api/v1/regions/accept`: the paper's
//! region "drawn by two points", from the dashboard's floor plan.
//!
//! The first registers the box of the last scan against the library
//! ([`scan2twin_twin::Twin::register_box`]) — every model the size
//! preselection proposes, or the models a filter of tags and attributes
//! leaves — and answers the ranked candidates; nothing is stored. The second
//! is a person's final choice: the chosen candidate (re-fitted by ICP from
//! its pose) or, when none fits, a dummy of the box becomes a new facility in
//! a `manual` version recorded with the caller's token name, through the
//! same commit as `PUT /facilities/{id}` ([`super::edit::commit_manual`]):
//! `If-Match` → 412 when stale, editor role.

use std::collections::BTreeMap;
use std::sync::Arc;

use axum::extract::State;
use axum::http::{header, HeaderMap, StatusCode};
use axum::Json;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::auth::Caller;
use super::edit::{commit_manual, Manual};
use super::error::{ApiError, ApiResult, JsonBody};
use super::precondition::{stale, IfMatch};
use super::site::Site;
use super::workbench::{layout_and_scan, refused, with_twin, Candidates};
use crate::state::Hub;
use scan2twin_geom::layout::{FacilityId, Pose};
use scan2twin_library::filter::Filter;
use scan2twin_twin::edit::EditError;
use scan2twin_twin::workbench::{add_facility, BoxQuery, NewFacility};

/// Which models may stand in the box (the library filter's tags and attributes).
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RegionFilter {
    /// Every one of these tags.
    #[serde(default)]
    pub tags: Vec<String>,
    /// Attributes with exactly these values (`type`, `layer`, free keys).
    #[serde(default)]
    pub attributes: BTreeMap<String, String>,
}

/// A box drawn by two points.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RegionRequest {
    /// One corner, metres, site frame (any two opposite corners, in any order).
    pub min: [f64; 3],
    pub max: [f64; 3],
    pub filter: Option<RegionFilter>,
    /// Relative size tolerance of the preselection (0.15 = ±15 %).
    pub tolerance: Option<f64>,
}

/// A person's choice for a box: a model where its candidate stood, or none
/// (a dummy of the box).
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AcceptRequest {
    pub min: [f64; 3],
    pub max: [f64; 3],
    /// The chosen candidate's model; absent: none fits, a dummy of the box.
    pub model: Option<String>,
    /// The chosen candidate's pose (row-major 4×4); needed with `model`.
    pub world_from_model: Option<[[f64; 4]; 4]>,
}

/// The facility added and the version that holds it.
#[derive(Debug, Serialize, ToSchema)]
pub struct Added {
    pub facility: String,
    pub model: String,
    /// `placed` or `dummy`.
    pub status: String,
    pub world_from_model: [[f64; 4]; 4],
    pub rmse_m: f64,
    pub fitness: f64,
    pub coverage: f64,
    /// The new layout version and its ETag (`"v12"`).
    pub version: i64,
    pub etag: String,
    /// The token name recorded with it.
    pub by: Option<String>,
}

#[utoipa::path(post, path = "/regions", tag = "workbench",
    request_body = RegionRequest,
    responses((status = 200, description = "The box's ranked candidates on the last scan", body = Candidates),
        (status = 400, description = "A flat or broken box, a bad tolerance, a filter that leaves no model", body = super::openapi::ErrorBody),
        (status = 401, description = "Token missing or unknown", body = super::openapi::ErrorBody),
        (status = 403, description = "The token's role is below editor", body = super::openapi::ErrorBody),
        (status = 404, description = "No layout yet, or no library", body = super::openapi::ErrorBody),
        (status = 409, description = "The model bank is being rebuilt; Retry-After says when to try again", body = super::openapi::ErrorBody)),
    security((), ("bearer" = [])))]
pub async fn candidates(
    State(hub): State<Arc<Hub>>,
    site: Site,
    JsonBody(request): JsonBody<RegionRequest>,
) -> ApiResult<Json<Candidates>> {
    let models = match &request.filter {
        Some(f) => Some(filtered_models(&hub, f).await?),
        None => None,
    };
    let (info, layout, cloud) = layout_and_scan(&hub, &site, None).await?;
    let query = BoxQuery {
        id: next_region(&layout),
        corners: [request.min, request.max],
        models,
        tolerance: request.tolerance,
    };
    let reg = with_twin(&hub, "registering the region".into(), move |twin| {
        twin.register_box(&cloud, &query).map_err(refused)
    })
    .await?;
    Ok(Json(Candidates::of(reg, &info, &layout)))
}

/// The library's models with all of the filter's tags and attributes.
async fn filtered_models(hub: &Arc<Hub>, f: &RegionFilter) -> ApiResult<Vec<String>> {
    let filter = Filter {
        tags: f.tags.clone(),
        attributes: f.attributes.clone(),
        ..Filter::default()
    };
    let location = hub.dirs.library.clone();
    let names = tokio::task::spawn_blocking(move || {
        let lib = location.open()?;
        lib.filter(&filter)
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))?
    .map_err(|e| ApiError::bad_request(format!("filter: {e}")))?
    .into_iter()
    .map(|m| m.model.name)
    .collect::<Vec<_>>();
    if names.is_empty() {
        return Err(ApiError::bad_request(
            "filter: no model of the library has all of these tags and attributes",
        ));
    }
    Ok(names)
}

/// The next free workbench region id of `layout` (`W1`, `W2`, …).
fn next_region(layout: &scan2twin_geom::layout::Layout) -> String {
    let n = layout
        .placements
        .iter()
        .filter_map(|p| p.region.strip_prefix('W')?.parse::<u32>().ok())
        .max()
        .unwrap_or(0);
    format!("W{}", n + 1)
}

#[utoipa::path(post, path = "/regions/accept", tag = "workbench",
    params(("If-Match" = Option<String>, Header, description = "The ETag (\"v12\") of the version the region was drawn on; 412 when the layout is newer")),
    request_body = AcceptRequest,
    responses((status = 201, description = "The new facility and its version; the ETag in the header", body = Added),
        (status = 400, description = "A broken box, a model without its pose", body = super::openapi::ErrorBody),
        (status = 401, description = "Token missing or unknown", body = super::openapi::ErrorBody),
        (status = 403, description = "The token's role is below editor", body = super::openapi::ErrorBody),
        (status = 404, description = "No layout, no library, or no such model", body = super::openapi::ErrorBody),
        (status = 409, description = "The model bank is being rebuilt; Retry-After says when to try again", body = super::openapi::ErrorBody),
        (status = 412, description = "If-Match names an older version; `current` and the ETag are the newest", body = super::openapi::StaleBody,
            headers(("ETag" = String, description = "The current version's entity tag (\"v12\")")))),
    security((), ("bearer" = [])))]
pub async fn accept(
    State(hub): State<Arc<Hub>>,
    site: Site,
    caller: Caller,
    headers: HeaderMap,
    JsonBody(request): JsonBody<AcceptRequest>,
) -> ApiResult<(StatusCode, [(header::HeaderName, String); 1], Json<Added>)> {
    let wanted = IfMatch::of(&headers)?;
    let model = chosen(&request)?;
    let (info, layout, cloud) = layout_and_scan(&hub, &site, None).await?;
    if !wanted.accepts(info.version) {
        return Err(stale(&wanted, &info));
    }
    let bounds = BoxQuery {
        id: String::new(),
        corners: [request.min, request.max],
        models: None,
        tolerance: None,
    }
    .bounds()
    .map_err(refused)?;
    let new = NewFacility {
        id: next_id(&hub, &site, &layout).await?,
        region: next_region(&layout),
        bounds,
        model,
    };
    let on = layout.clone();
    let (next, change) = with_twin(&hub, "adding the facility".into(), move |twin| {
        add_facility(&on, &new, twin, Some(&cloud)).map_err(|e| match e {
            EditError::UnknownModel(_) => ApiError::not_found(e.to_string()),
            _ => ApiError::bad_request(e.to_string()),
        })
    })
    .await?;
    let id = change.facility.clone();
    let made = Manual {
        on: info.version,
        by: caller.by(),
        action: "facility_add",
        note: Some("added on the workbench"),
    };
    let stored = commit_manual(&hub, &site, next, change, made).await.map_err(|e| {
        if e.status == StatusCode::PRECONDITION_FAILED {
            ApiError::new(
                StatusCode::PRECONDITION_FAILED,
                "the layout changed while the region was being added; nothing was added, draw it again on the newest version",
            )
        } else {
            e
        }
    })?;
    let added = added_of(&stored, &id)?;
    Ok((
        StatusCode::CREATED,
        [(header::ETAG, added.etag.clone())],
        Json(added),
    ))
}

/// The chosen model and its pose; `None` for none (a dummy).
fn chosen(request: &AcceptRequest) -> ApiResult<Option<(String, Pose)>> {
    match (request.model.clone(), request.world_from_model) {
        (Some(m), Some(rows)) => Ok(Some((
            m,
            Pose::parse_rows(&rows)
                .map_err(|e| ApiError::bad_request(format!("world_from_model: {e}")))?,
        ))),
        (Some(m), None) => Err(ApiError::bad_request(format!(
            "model {m:?} needs the candidate's world_from_model"
        ))),
        (None, _) => Ok(None),
    }
}

/// One past every facility id the twin ever issued at the site (and the layout holds).
async fn next_id(
    hub: &Arc<Hub>,
    site: &Site,
    layout: &scan2twin_geom::layout::Layout,
) -> ApiResult<String> {
    let ids: Vec<String> = hub
        .db_at(site.id(), |s| {
            Ok(s.facilities()?.into_iter().map(|f| f.id).collect())
        })
        .await?;
    let held = layout.placements.iter().map(|p| p.facility.as_str());
    Ok(FacilityId::next_after(ids.iter().map(String::as_str).chain(held)).to_string())
}

/// The answer for facility `id` of the stored version.
fn added_of(stored: &super::layout::VersionedLayout, id: &str) -> ApiResult<Added> {
    let p = stored
        .layout
        .facility(id)
        .ok_or_else(|| ApiError::internal("the added facility is not in the new version"))?;
    let dummy = p.status == scan2twin_geom::layout::Status::Dummy;
    Ok(Added {
        facility: id.to_string(),
        model: p.model.clone(),
        status: if dummy { "dummy" } else { "placed" }.into(),
        world_from_model: p.world_from_model,
        rmse_m: p.rmse_m,
        fitness: p.fitness,
        coverage: p.coverage,
        version: stored.version.version,
        etag: stored.version.etag(),
        by: stored.version.by.clone(),
    })
}
