//! `POST /api/v1/facilities/{id}/scanned-model`: a person turns a dummy (or any
//! facility) into a scanned model from its points in the last scan — the
//! dashboard's way to `library import-from-scan --facility` ([`scan2twin_twin::scanned`]).
//! The model joins the library, the facility switches to it in a new layout
//! version with a `manual` change, and tracking uses it from the next scan on.

use std::sync::Arc;

use axum::extract::State;
use axum::http::StatusCode;
use axum::Json;
use serde::{Deserialize, Serialize};

use super::error::{ApiError, ApiResult, JsonBody, PathArg};
use super::layout::VersionedLayout;
use crate::state::Hub;
use scan2twin_library::{Library, ModelRecord};
use scan2twin_twin::scanned::{self, box_of, CutParams, Source};

/// The request: the new model's name, and optionally the margin around the box.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScannedRequest {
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
    params(("id" = String, Path, description = "Facility id, F-…")),
    request_body(content = serde_json::Value, description = "{\"name\": \"press_7\"} and optionally \"margin_m\""),
    responses((status = 201, description = "The model and the new layout version", body = serde_json::Value),
        (status = 400, description = "Bad name, name taken, or nothing to cut in the box", body = super::openapi::ErrorBody),
        (status = 401, description = "Token missing or wrong", body = super::openapi::ErrorBody),
        (status = 404, description = "No such facility, no layout, or no library", body = super::openapi::ErrorBody)),
    security((), ("bearer" = [])))]
pub async fn create(
    State(hub): State<Arc<Hub>>,
    PathArg(id): PathArg<String>,
    JsonBody(request): JsonBody<ScannedRequest>,
) -> ApiResult<(StatusCode, Json<ScannedReply>)> {
    let (info, current) = super::layout::resolve(&hub, None).await?;
    let placement = current
        .facility(&id)
        .cloned()
        .ok_or_else(|| ApiError::not_found(format!("no facility {id} in the current layout")))?;
    let scan_path = match info.scan.clone() {
        Some(scan) => hub.db(move |s| s.scan(&scan)).await?.path,
        None => current.scan.file.clone(),
    };
    let db = hub.dirs.library_db.clone();
    if !db.is_file() {
        return Err(ApiError::not_found(format!(
            "no model library at {} yet",
            db.display()
        )));
    }
    let source = Source {
        scan: current.scan.id.clone().unwrap_or_else(|| scan_path.clone()),
        facility: Some(id.clone()),
    };
    let (facility, layout_now) = (id.clone(), current.clone());
    let ingest = hub.settings.ingest;
    let made = tokio::task::spawn_blocking(move || {
        // Through the ingest: bounded memory on a hall-sized scan.
        let cloud = scan2twin_geom::ingest::ingest(std::path::Path::new(&scan_path), &ingest, None)
            .map_err(|e| ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, e.to_string()))?
            .cloud;
        let mut library = Library::open(&db).map_err(|e| ApiError::internal(e.to_string()))?;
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
        let (layout, change) = scanned::adopt(&layout_now, &facility, &made)
            .map_err(|e| ApiError::not_found(e.to_string()))?;
        Ok::<_, ApiError>((made, layout, change))
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))??;
    let (made, layout, change) = made;
    let versioned = super::edit::commit_manual(&hub, layout, change, Some("scanned model")).await?;
    let c = &made.cut;
    Ok((
        StatusCode::CREATED,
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
