//! `POST /api/v1/facilities/{id}/scanned-model`: a person turns a dummy (or any
//! facility) into a scanned model from its points in the last scan — the
//! dashboard's way to `library import-from-scan --facility` ([`scan2twin_twin::scanned`]).
//! The model joins the library, the facility switches to it in a new layout
//! version with a `manual` change, and tracking uses it from the next scan on.

use std::sync::Arc;

use axum::extract::State;
use axum::http::{header, HeaderMap, StatusCode};
use axum::Json;
use serde::{Deserialize, Serialize};

use super::auth::Caller;
use super::edit::{commit_manual, Manual};
use super::error::{ApiError, ApiResult, JsonBody, PathArg};
use super::layout::VersionedLayout;
use super::precondition::{stale, IfMatch};
use super::site::Site;
use crate::state::Hub;
use scan2twin_library::ModelRecord;
use scan2twin_twin::scanned::{self, box_of, CutParams, Source};

/// The request: the new model's name, and optionally the margin around the box.
#[derive(Debug, Clone, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ScannedRequest {
    /// The new model's name.
    pub name: String,
    /// Grow the facility's box by this on every side before cutting (m). Default 0.05.
    pub margin_m: Option<f64>,
}

/// The reply: the model as imported, how many points it kept, the new layout.
#[derive(Debug, Serialize)]
pub struct ScannedReply {
    pub model: ModelRecord,
    pub points: usize,
    pub removed: Removed,
    #[serde(flatten)]
    pub layout: VersionedLayout,
}

/// Points of the box that did not become the model.
#[derive(Debug, Serialize)]
pub struct Removed {
    pub floor: usize,
    pub strays: usize,
    pub neighbours: usize,
}

#[utoipa::path(post, path = "/facilities/{id}/scanned-model", tag = "layout",
    params(("id" = String, Path, description = "Facility id, F-…"),
        ("If-Match" = Option<String>, Header, description = "The ETag (\"v12\") of the version the request was made on; 412 when the layout is newer")),
    request_body(content = ScannedRequest, description = "{\"name\": \"press_7\"} and optionally \"margin_m\""),
    responses((status = 201, description = "The model and the new layout version", body = super::schemas::layout::ScannedReply,
            headers(("ETag" = String, description = "\"v<version>\" of the new version"))),
        (status = 400, description = "Bad name, name taken, or nothing to cut in the box", body = super::openapi::ErrorBody),
        (status = 401, description = "Token missing or unknown", body = super::openapi::ErrorBody),
        (status = 403, description = "The token's role is below editor", body = super::openapi::ErrorBody),
        (status = 404, description = "No such facility, no layout, or no library", body = super::openapi::ErrorBody),
        (status = 412, description = "If-Match names an older version; `current` and the ETag are the newest", body = super::openapi::StaleBody,
            headers(("ETag" = String, description = "The current version's entity tag (\"v12\")")))),
    security((), ("bearer" = [])))]
pub async fn create(
    State(hub): State<Arc<Hub>>,
    site: Site,
    caller: Caller,
    headers: HeaderMap,
    PathArg(id): PathArg<String>,
    JsonBody(request): JsonBody<ScannedRequest>,
) -> ApiResult<(
    StatusCode,
    [(header::HeaderName, String); 1],
    Json<ScannedReply>,
)> {
    let wanted = IfMatch::of(&headers)?;
    let (info, current) = super::layout::resolve(&hub, &site, None).await?;
    if !wanted.accepts(info.version) {
        return Err(stale(&wanted, &info));
    }
    let placement = current
        .facility(&id)
        .cloned()
        .ok_or_else(|| ApiError::not_found(format!("no facility {id} in the current layout")))?;
    let scan_path = match info.scan.clone() {
        Some(scan) => hub.db_at(site.id(), move |s| s.scan(&scan)).await?.path,
        None => current.scan.file.clone(),
    };
    let db = hub.dirs.library.clone();
    if !db.exists() {
        return Err(ApiError::not_found(format!("no model library at {db} yet")));
    }
    let source = Source {
        scan: current.scan.id.clone().unwrap_or_else(|| scan_path.clone()),
        facility: Some(id.clone()),
    };
    let layout_now = current.clone();
    let ingest = hub.settings.ingest;
    let made = tokio::task::spawn_blocking(move || {
        // Through the ingest: bounded memory on a hall-sized scan.
        let cloud = scan2twin_geom::ingest::ingest(std::path::Path::new(&scan_path), &ingest, None)
            .map_err(|e| ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, e.to_string()))?
            .cloud;
        let mut library = db.open().map_err(|e| ApiError::internal(e.to_string()))?;
        let params = CutParams {
            margin_m: request.margin_m.unwrap_or(CutParams::default().margin_m),
            ..CutParams::default()
        };
        let made = scanned::import_from_scan(
            &mut library,
            &cloud,
            &box_of(&placement),
            &request.name,
            &source,
            &params,
        )
        .map_err(|e| match e {
            scanned::Error::Cut(_) | scanned::Error::BadName(..) | scanned::Error::NameTaken(_) => {
                ApiError::bad_request(e.to_string())
            }
            other => ApiError::internal(other.to_string()),
        })?;
        Ok::<_, ApiError>(made)
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))??;
    let asked = Asked {
        site: &site,
        caller: &caller,
        wanted: &wanted,
    };
    let versioned = adopt(&hub, &asked, (info, layout_now), &id, &made).await?;
    let c = &made.cut;
    Ok((
        StatusCode::CREATED,
        [(header::ETAG, versioned.version.etag())],
        Json(ScannedReply {
            model: made.imported.model.clone(),
            points: c.points.len(),
            removed: Removed {
                floor: c.floor,
                strays: c.strays,
                neighbours: c.neighbours,
            },
            layout: versioned,
        }),
    ))
}

/// Who asked for a scanned model, where, and on which version.
#[derive(Clone, Copy)]
struct Asked<'a> {
    site: &'a Site,
    caller: &'a Caller,
    wanted: &'a IfMatch,
}

/// The facility switched to the new model in a manual version. The model is in
/// the library already, so a version that came in between (a scan) does not
/// undo the request: without `If-Match` the switch is applied to the newest
/// layout again; with it, 412 (the model stays in the library).
async fn adopt(
    hub: &Arc<Hub>,
    asked: &Asked<'_>,
    (mut info, mut layout): (scan2twin_store::VersionInfo, scan2twin_geom::layout::Layout),
    id: &str,
    made: &scanned::ScannedModel,
) -> ApiResult<VersionedLayout> {
    let Asked {
        site,
        caller,
        wanted,
    } = *asked;
    for _ in 0..4 {
        let (next, change) =
            scanned::adopt(&layout, id, made).map_err(|e| ApiError::not_found(e.to_string()))?;
        let on = Manual {
            on: info.version,
            by: caller.by(),
            action: "scanned_model",
            note: Some("scanned model"),
        };
        match commit_manual(hub, site, next, change, on).await {
            Err(e) if e.status == StatusCode::PRECONDITION_FAILED => {
                (info, layout) = super::layout::resolve(hub, site, None).await?;
                if !wanted.is_any() {
                    return Err(stale(wanted, &info));
                }
            }
            other => return other,
        }
    }
    Err(ApiError::new(
        StatusCode::CONFLICT,
        format!("the layout kept changing while {id} switched to its scanned model; the model is in the library, switch with PUT /facilities/{id}"),
    ))
}
