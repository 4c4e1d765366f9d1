//! `PUT /api/v1/facilities/{id}`: a person's edit becomes a new layout version
//! with a `manual` change (see [`scan2twin_twin::edit`]), recorded with the
//! caller's token name (`by`).
//!
//! Concurrency (issue 31): the edit is applied to the newest layout and
//! committed only if that is still the newest ([`super::precondition`]); with
//! `If-Match` a stale edit is answered 412, without it the edit is applied
//! again to the version that came in between. It never waits for a scan being
//! processed: a confirmation, a name or a pose needs no twin; a model change
//! re-fits with the twin held for reading, which a scan shares, and answers
//! 409 with `Retry-After` in the moment the twin's library is being rebuilt.

use std::sync::Arc;

use axum::extract::State;
use axum::http::{header, HeaderMap, StatusCode};

use super::auth::Caller;
use super::error::{ApiError, ApiResult, JsonBody, PathArg};
use super::layout::{versioned, Versioned, VersionedLayout};
use super::precondition::{busy, stale, IfMatch};
use super::site::Site;
use crate::state::Hub;
use scan2twin_geom::layout::{Change, Layout};
use scan2twin_store::{NewVersion, VersionInfo};
use scan2twin_twin::edit::{apply_edit, EditError, FacilityEdit};

/// How often an edit without `If-Match` is applied again when scans keep
/// committing under it; then 409.
const MAX_REAPPLY: usize = 4;
/// `Retry-After` of a 409, seconds.
const RETRY_AFTER_SECS: u64 = 2;

#[utoipa::path(put, path = "/facilities/{id}", tag = "layout",
    params(("id" = String, Path, description = "Facility id, F-…"),
        ("If-Match" = Option<String>, Header, description = "The ETag (\"v12\") of the version the edit was made on; 412 when the layout is newer. Without it the edit applies to the newest layout")),
    request_body(content = super::schemas::layout::FacilityEdit, description = "confirm, model, world_from_model, position_mm, yaw_deg, name (a person's edit; at least one)"),
    responses((status = 200, description = "The new layout version; its ETag in the header", body = super::schemas::layout::VersionedLayout,
            headers(("ETag" = String, description = "\"v<version>\" of the new version"))),
        (status = 400, description = "Malformed edit", body = super::openapi::ErrorBody),
        (status = 401, description = "Token missing or unknown", body = super::openapi::ErrorBody),
        (status = 403, description = "The token's role is below editor", body = super::openapi::ErrorBody),
        (status = 404, description = "No such facility or no layout", body = super::openapi::ErrorBody),
        (status = 409, description = "The model bank is being rebuilt (model changes only); Retry-After says when to try again", body = super::openapi::ErrorBody),
        (status = 412, description = "If-Match names an older version; `current` and the ETag are the newest", body = super::openapi::StaleBody,
            headers(("ETag" = String, description = "The current version's entity tag (\"v12\")")))),
    security((), ("bearer" = [])))]
pub async fn put(
    State(hub): State<Arc<Hub>>,
    site: Site,
    caller: Caller,
    headers: HeaderMap,
    PathArg(id): PathArg<String>,
    JsonBody(edit): JsonBody<FacilityEdit>,
) -> ApiResult<Versioned> {
    let wanted = IfMatch::of(&headers)?;
    for _ in 0..MAX_REAPPLY {
        let (info, current) = super::layout::resolve(&hub, &site, None).await?;
        if !wanted.accepts(info.version) {
            return Err(stale(&wanted, &info));
        }
        let (layout, change) = apply(&hub, &id, &edit, &info, current).await?;
        let made = Manual {
            on: info.version,
            by: caller.by(),
            action: "facility_edit",
            note: None,
        };
        match commit_manual(&hub, &site, layout, change, made).await {
            Err(e) if e.status == StatusCode::PRECONDITION_FAILED && wanted.is_any() => continue,
            Err(e) if e.status == StatusCode::PRECONDITION_FAILED => {
                return Err(stale(&wanted, &newest(&hub, &site).await?))
            }
            other => return other.map(versioned),
        }
    }
    Err(ApiError::new(
        StatusCode::CONFLICT,
        format!("the layout kept changing under the edit of {id} ({MAX_REAPPLY} tries); nothing was changed"),
    )
    .with_header(header::RETRY_AFTER, &RETRY_AFTER_SECS.to_string()))
}

/// The site's newest version's header.
pub(super) async fn newest(hub: &Arc<Hub>, site: &Site) -> ApiResult<VersionInfo> {
    Ok(super::layout::resolve(hub, site, None).await?.0)
}

/// `edit` applied to `current` (version `info`) off the runtime; a model
/// change re-fitted against the layout's scan with the twin held for reading.
async fn apply(
    hub: &Arc<Hub>,
    id: &str,
    edit: &FacilityEdit,
    info: &VersionInfo,
    current: Layout,
) -> ApiResult<(Layout, Change)> {
    let scan_path = match (edit.model.is_some(), info.scan.clone()) {
        (false, _) => None,
        (true, Some(scan)) => match hub.db(move |s| s.scan_by_id(&scan)).await {
            Ok(row) => Some(row.path),
            Err(e) => {
                tracing::warn!(facility = %id, error = %e, "the layout's scan row is unreadable; the edit is not re-fitted to the scan");
                None
            }
        },
        (true, None) => Some(current.scan.file.clone()),
    };
    let (worker, id, edit) = (hub.clone(), id.to_string(), edit.clone());
    let edited = tokio::task::spawn_blocking(move || {
        let cloud = scan_path.and_then(|p| read_scan_for_refit(&id, &p));
        if edit.model.is_none() {
            return Ok(apply_edit(&current, &id, &edit, None, None));
        }
        let guard = match worker.twin.try_read() {
            Ok(g) => g,
            Err(std::sync::TryLockError::WouldBlock) => {
                return Err(busy(
                    &format!("changing the model of {id}"),
                    RETRY_AFTER_SECS,
                ))
            }
            Err(std::sync::TryLockError::Poisoned(_)) => {
                return Err(ApiError::internal(
                    "the twin is unavailable (a task panicked)",
                ))
            }
        };
        Ok(apply_edit(
            &current,
            &id,
            &edit,
            guard.as_ref(),
            cloud.as_ref(),
        ))
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))??;
    edited.map_err(|e| match e {
        EditError::UnknownFacility(_) => ApiError::not_found(e.to_string()),
        _ => ApiError::bad_request(e.to_string()),
    })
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

/// What a manual version is made on and by whom.
pub(super) struct Manual {
    /// The version the edit was applied to; the commit is refused (412) if
    /// another came since.
    pub on: i64,
    pub by: Option<String>,
    /// The audit row's action.
    pub action: &'static str,
    pub note: Option<&'static str>,
}

/// Stores a person's `layout` with its one `manual` change as a new version
/// of `site`, publishes the events (SSE, webhooks) and answers it with its version.
pub(super) async fn commit_manual(
    hub: &Arc<Hub>,
    site: &Site,
    layout: Layout,
    change: Change,
    made: Manual,
) -> ApiResult<VersionedLayout> {
    let (stored, hook_hub) = (layout.clone(), hub.clone());
    let (version, events) = hub
        .db_at(site.id(), move |s| {
            s.commit_manual(
                NewVersion {
                    layout: &stored,
                    changes: &[change],
                    kind: "manual",
                    note: made.note,
                    by: made.by.as_deref(),
                },
                Some(made.on),
                made.action,
                &|kind, change| hook_hub.webhooks_for(kind, change),
            )
        })
        .await?;
    hub.publish(events);
    let info = hub
        .db_at(site.id(), move |s| s.layout_version(version))
        .await?
        .map(|(info, _)| info)
        .ok_or_else(|| ApiError::internal("the new version vanished"))?;
    Ok(VersionedLayout {
        layout,
        version: info,
    })
}
