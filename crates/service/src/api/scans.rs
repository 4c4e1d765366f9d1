//! `/api/v1/scans`: list, one scan's status and timings, upload into the queue.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use axum::body::Body;
use axum::extract::{OriginalUri, State};
use axum::http::{HeaderMap, StatusCode};
use axum::Json;
use futures_util::StreamExt;
use serde::Deserialize;
use tokio::io::AsyncWriteExt;

use super::auth::Caller;
use super::error::{ApiError, ApiResult, PathArg, QueryArgs};
use super::page::{link, page, PageArgs};
use super::site::Site;
use crate::state::progress::read_progress;
use crate::state::queue;
use crate::state::Hub;
use scan2twin_geom::io::CloudFormat;
use scan2twin_store::ScanRow;

#[utoipa::path(get, path = "/scans", tag = "scans",
    params(("limit" = Option<usize>, Query, minimum = 1, maximum = 1000, description = "At most this many scans (a page); default every scan"),
        ("after" = Option<i64>, Query, description = "The `seq` of the last scan of the previous page")),
    responses((status = 200, description = "Every scan (or a page of them), oldest first; `Link: <…>; rel=\"next\"` when more follow", body = Vec<super::schemas::records::ScanRow>,
            headers(("Link" = String, description = "`<…?limit=N&after=SEQ>; rel=\"next\"` when more scans follow")))))]
pub async fn list(
    State(hub): State<Arc<Hub>>,
    site: Site,
    uri: OriginalUri,
    QueryArgs(args): QueryArgs<PageArgs>,
) -> ApiResult<(HeaderMap, Json<Vec<ScanRow>>)> {
    let rows = hub.db_at(site.id(), |s| s.scans()).await?;
    let mut page = page(
        rows,
        args.limit,
        args.after.as_deref(),
        |r| r.seq,
        "scan seq",
    )?;
    for row in &mut page.items {
        row.progress = read_progress(&row.id);
    }
    Ok((link(&uri, &page), Json(page.items)))
}

#[utoipa::path(get, path = "/scans/{id}", tag = "scans",
    params(("id" = String, Path, example = "S-000001", description = "Scan id, S-…")),
    responses((status = 200, description = "Status, timings and error of one scan, and `progress` of its read (`points_read`, `points_expected`, `voxels`, `fraction` 0–1, `done`) once the daemon has started reading it", body = super::schemas::records::ScanRow),
        (status = 404, description = "No such scan", body = super::openapi::ErrorBody)))]
pub async fn one(
    State(hub): State<Arc<Hub>>,
    site: Site,
    PathArg(id): PathArg<String>,
) -> ApiResult<Json<ScanRow>> {
    let mut row = hub.db_at(site.id(), move |s| s.scan(&id)).await?;
    row.progress = read_progress(&row.id);
    Ok(Json(row))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UploadArgs {
    /// The scan's file name; its extension names the format.
    name: String,
}

/// A safe file name with a scan extension, or why not.
pub fn check_name(
    name: &str,
    known: impl Fn(&std::path::Path) -> bool,
    what: &str,
) -> ApiResult<()> {
    let path = std::path::Path::new(name);
    let plain = path.file_name().and_then(|n| n.to_str()) == Some(name) && !name.starts_with('.');
    if !plain {
        return Err(ApiError::bad_request(format!(
            "name {name:?} must be a plain file name"
        )));
    }
    if !known(path) {
        return Err(ApiError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            format!("name {name:?}: unknown {what} extension"),
        ));
    }
    Ok(())
}

static UPLOADS: AtomicU64 = AtomicU64::new(0);

/// Streams a request body to a new file under the uploads folder, refusing more than `limit_bytes`.
pub async fn receive(hub: &Hub, body: Body, limit_bytes: u64) -> ApiResult<std::path::PathBuf> {
    let n = UPLOADS.fetch_add(1, Ordering::Relaxed);
    let part = hub
        .dirs
        .uploads
        .join(format!("upload-{}-{n}.part", std::process::id()));
    let mut file = tokio::fs::File::create(&part)
        .await
        .map_err(|e| ApiError::internal(format!("{}: {e}", part.display())))?;
    let mut stream = body.into_data_stream();
    let mut written = 0u64;
    let idle = super::limits::secs(hub.settings.server.upload_idle_secs);
    loop {
        let Ok(next) = tokio::time::timeout(idle, stream.next()).await else {
            let _ = tokio::fs::remove_file(&part).await;
            return Err(ApiError::new(
                StatusCode::REQUEST_TIMEOUT,
                format!(
                    "upload sent nothing for {:.0} s ([server] upload_idle_secs)",
                    idle.as_secs_f64()
                ),
            ));
        };
        let Some(chunk) = next else { break };
        let chunk = match chunk {
            Ok(c) => c,
            Err(e) => {
                let _ = tokio::fs::remove_file(&part).await;
                return Err(ApiError::bad_request(format!("upload interrupted: {e}")));
            }
        };
        written += chunk.len() as u64;
        if written > limit_bytes {
            let _ = tokio::fs::remove_file(&part).await;
            return Err(ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                format!(
                    "upload larger than the limit of {} MiB ([server] max_upload_mb)",
                    limit_bytes >> 20
                ),
            ));
        }
        if let Err(e) = file.write_all(&chunk).await {
            let _ = tokio::fs::remove_file(&part).await;
            return Err(ApiError::internal(format!("{}: {e}", part.display())));
        }
    }
    if let Err(e) = file.sync_all().await {
        let _ = tokio::fs::remove_file(&part).await;
        return Err(ApiError::internal(format!("{}: {e}", part.display())));
    }
    if written == 0 {
        let _ = tokio::fs::remove_file(&part).await;
        return Err(ApiError::bad_request("upload is empty"));
    }
    Ok(part)
}

/// `POST /scans?name=hall.ply` with the file as the body: queued like an inbox arrival.
#[utoipa::path(post, path = "/scans", tag = "scans",
    params(("name" = String, Query, description = "The scan's plain file name; its extension names the format")),
    request_body(content = Vec<u8>, content_type = "application/octet-stream", description = "The scan file"),
    responses((status = 202, description = "Queued", body = super::schemas::records::ScanRow),
        (status = 400, description = "Bad name or empty body", body = super::openapi::ErrorBody),
        (status = 401, description = "Token missing or unknown", body = super::openapi::ErrorBody),
        (status = 403, description = "The token's role is below editor", body = super::openapi::ErrorBody),
        (status = 408, description = "The body stalled", body = super::openapi::ErrorBody),
        (status = 413, description = "Larger than [server] max_upload_mb", body = super::openapi::ErrorBody),
        (status = 415, description = "Unknown scan extension", body = super::openapi::ErrorBody)),
    security((), ("bearer" = [])))]
pub async fn upload(
    State(hub): State<Arc<Hub>>,
    site: Site,
    caller: Caller,
    QueryArgs(args): QueryArgs<UploadArgs>,
    body: Body,
) -> ApiResult<(StatusCode, Json<ScanRow>)> {
    check_name(
        &args.name,
        |p| CloudFormat::from_extension(p).is_some(),
        "scan",
    )?;
    let limit = hub.settings.server.max_upload_mb.saturating_mul(1 << 20);
    let part = receive(&hub, body, limit).await?;
    let id = queue::accept(&hub, site.id(), &part, Some(&args.name), "upload")
        .await
        .map_err(|e| ApiError::internal(e.to_string()))?;
    let row = hub.db_at(site.id(), move |s| s.scan(&id)).await?;
    let detail = serde_json::json!({"file_name": row.file_name, "bytes": row.bytes});
    hub.audit(
        site.id(),
        caller.by(),
        "scan_upload",
        row.id.clone(),
        detail,
    )
    .await;
    Ok((StatusCode::ACCEPTED, Json(row)))
}
