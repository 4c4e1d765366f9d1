//! `PUT /api/v1/facilities/{id}`: a person's edit becomes a new layout version
//! with a `manual` change (see [`scan2twin_twin::edit`]).

use std::sync::Arc;

use axum::extract::State;
use axum::Json;

use super::error::{ApiError, ApiResult, JsonBody, PathArg};
use super::layout::VersionedLayout;
use crate::state::Hub;
use scan2twin_geom::layout::{Change, Layout};
use scan2twin_store::NewVersion;
use scan2twin_twin::edit::{apply_edit, EditError, FacilityEdit};

#[utoipa::path(put, path = "/facilities/{id}", tag = "layout",
    params(("id" = String, Path, description = "Facility id, F-…")),
    request_body(content = serde_json::Value, description = "confirm, model, world_from_model, name, … (a person's edit)"),
    responses((status = 200, description = "The new layout version", body = serde_json::Value),
        (status = 400, description = "Malformed edit", body = super::openapi::ErrorBody),
        (status = 401, description = "Token missing or wrong", body = super::openapi::ErrorBody),
        (status = 404, description = "No such facility or no layout", body = super::openapi::ErrorBody)),
    security((), ("bearer" = [])))]
pub async fn put(
    State(hub): State<Arc<Hub>>,
    PathArg(id): PathArg<String>,
    JsonBody(edit): JsonBody<FacilityEdit>,
) -> ApiResult<Json<VersionedLayout>> {
    let (info, current) = super::layout::resolve(&hub, None).await?;
    let scan_path = match info.scan.clone() {
        Some(scan) => match hub.db(move |s| s.scan(&scan)).await {
            Ok(row) => Some(row.path),
            Err(e) => {
                tracing::warn!(facility = %id, error = %e, "the layout's scan row is unreadable; the edit is not re-fitted to the scan");
                None
            }
        },
        None => current.scan.file.clone().into(),
    };
    let worker = hub.clone();
    let edited = tokio::task::spawn_blocking(move || {
        let cloud = scan_path
            .filter(|_| edit.model.is_some())
            .and_then(|p| read_scan_for_refit(&id, &p));
        let guard = worker.twin.lock().ok();
        let twin = guard.as_ref().and_then(|g| g.as_ref());
        apply_edit(&current, &id, &edit, twin, cloud.as_ref())
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))?;
    let (layout, change) = edited.map_err(|e| match e {
        EditError::UnknownFacility(_) => ApiError::not_found(e.to_string()),
        _ => ApiError::bad_request(e.to_string()),
    })?;
    Ok(Json(commit_manual(&hub, layout, change, None).await?))
}

/// The scan a model change is re-fitted to; a file that is gone or unreadable
/// is logged and the edit keeps the pose it was given (the response has no
/// place for a warning).
fn read_scan_for_refit(facility: &str, path: &str) -> Option<scan2twin_geom::cloud::PointCloud> {
    match scan2twin_geom::io::read_cloud(std::path::Path::new(path)) {
        Ok(file) => Some(file.cloud),
        Err(e) => {
            tracing::warn!(facility, scan = path, error = %e, "the scan is unreadable; the edit is not re-fitted to it");
            None
        }
    }
}

/// Stores a person's `layout` with its one `manual` change as a new version,
/// publishes the events (SSE, webhooks) and answers it with its version.
pub(super) async fn commit_manual(
    hub: &Arc<Hub>,
    layout: Layout,
    change: Change,
    note: Option<&'static str>,
) -> ApiResult<VersionedLayout> {
    let (stored, hook_hub) = (layout.clone(), hub.clone());
    let (version, events) = hub
        .db(move |s| {
            s.commit_manual(
                NewVersion {
                    layout: &stored,
                    changes: &[change],
                    kind: "manual",
                    note,
                },
                &|kind, change| hook_hub.webhooks_for(kind, change),
            )
        })
        .await?;
    hub.publish(events);
    let info = hub
        .db(move |s| s.layout_version(version))
        .await?
        .map(|(info, _)| info)
        .ok_or_else(|| ApiError::internal("the new version vanished"))?;
    Ok(VersionedLayout {
        layout,
        version: info,
    })
}
