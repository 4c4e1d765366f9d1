//! `/api/v1/models`: the model library — list, the paper's JSON filter, upload.
//! One model's routes (attributes, file, thumbnail, removal) are in [`super::model`].

use std::path::Path;
use std::sync::Arc;

use axum::body::Body;
use axum::extract::{OriginalUri, State};
use axum::http::{HeaderMap, StatusCode};
use axum::Json;
use serde::Deserialize;

use super::auth::Caller;
use super::error::{ApiError, ApiResult, JsonBody, QueryArgs};
use super::page::{link, page, PageArgs};
use super::scans::{check_name, receive};
use super::site::Site;
use crate::state::Hub;
use scan2twin_library::{Filter, FilterMatch, ImportSettings, Imported, Library, ModelRecord};

/// Runs `f` on the library on a blocking thread; a missing library is a 404.
pub(super) async fn with_library<T: Send + 'static>(
    hub: &Arc<Hub>,
    create: bool,
    f: impl FnOnce(&mut Library) -> scan2twin_library::Result<T> + Send + 'static,
) -> ApiResult<T> {
    let location = hub.dirs.library.clone();
    tokio::task::spawn_blocking(move || {
        if !create && !location.exists() {
            return Err(ApiError::not_found(format!(
                "no model library at {location} yet (upload a model or run `scan2twin library import`)"
            )));
        }
        let mut lib = location.open().map_err(|e| ApiError::internal(e.to_string()))?;
        f(&mut lib).map_err(|e| match e {
            scan2twin_library::Error::Filter(_)
            | scan2twin_library::Error::BadTag(_)
            | scan2twin_library::Error::BadAttribute(_) => ApiError::bad_request(e.to_string()),
            scan2twin_library::Error::NotFound { .. } => ApiError::not_found(e.to_string()),
            scan2twin_library::Error::InUse { .. } => {
                ApiError::new(StatusCode::CONFLICT, e.to_string())
            }
            scan2twin_library::Error::Convert { .. } => {
                ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, e.to_string())
            }
            scan2twin_library::Error::Read(_) | scan2twin_library::Error::BadModel { .. } => {
                ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, e.to_string())
            }
            other => ApiError::internal(other.to_string()),
        })
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))?
}

#[utoipa::path(get, path = "/models", tag = "models",
    params(("limit" = Option<usize>, Query, minimum = 1, maximum = 1000, description = "At most this many models (a page); default every model"),
        ("after" = Option<String>, Query, description = "The `name` of the last model of the previous page")),
    responses((status = 200, description = "Every library model (or a page of them) with its metadata, by name; `Link: <…>; rel=\"next\"` when more follow", body = Vec<super::schemas::records::ModelRecord>,
            headers(("Link" = String, description = "`<…?limit=N&after=NAME>; rel=\"next\"` when more follow"))),
        (status = 404, description = "No library yet", body = super::openapi::ErrorBody)))]
pub async fn list(
    State(hub): State<Arc<Hub>>,
    uri: OriginalUri,
    QueryArgs(args): QueryArgs<PageArgs>,
) -> ApiResult<(HeaderMap, Json<Vec<ModelRecord>>)> {
    let all = with_library(&hub, false, |lib| lib.list()).await?;
    let page = page(
        all,
        args.limit,
        args.after.as_deref(),
        |m| m.name.clone(),
        "model name",
    )?;
    Ok((link(&uri, &page), Json(page.items)))
}

#[utoipa::path(post, path = "/models/filter", tag = "models",
    request_body(content = super::schemas::records::Filter, description = "The paper's filter: filters, tags, attributes, limit"),
    responses((status = 200, description = "Matching models, best first (`limit` of the filter keeps the first ones)", body = Vec<super::schemas::records::FilterMatch>),
        (status = 400, description = "Malformed filter", body = super::openapi::ErrorBody),
        (status = 401, description = "Tokens are configured and none (known) was sent: any role may filter", body = super::openapi::ErrorBody)),
    security((), ("bearer" = [])))]
pub async fn filter(
    State(hub): State<Arc<Hub>>,
    JsonBody(filter): JsonBody<Filter>,
) -> ApiResult<Json<Vec<FilterMatch>>> {
    filter
        .validate()
        .map_err(|e| ApiError::bad_request(e.to_string()))?;
    Ok(Json(
        with_library(&hub, false, move |lib| lib.filter(&filter)).await?,
    ))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UploadArgs {
    /// The model's file name; its extension names the format, its stem the model.
    name: String,
    /// Unit of the file's coordinates (`mm`, `cm`, `m`, `in`, `ft`).
    unit: Option<String>,
    /// Up axis (`z` or `y`).
    up: Option<String>,
    /// Comma-separated tags.
    tags: Option<String>,
}

/// `POST /models?name=press.stl[&unit=mm][&up=y][&tags=a,b]`: the file as the
/// body; kept under `<data_dir>/models/` (the library refers to it) and imported.
#[utoipa::path(post, path = "/models", tag = "models",
    params(("name" = String, Query, description = "Plain file name; extension = format, stem = model name"),
        ("unit" = Option<String>, Query, description = "mm, cm, m, in or ft"),
        ("up" = Option<String>, Query, description = "z or y"),
        ("tags" = Option<String>, Query, description = "Comma-separated tags")),
    request_body(content = Vec<u8>, content_type = "application/octet-stream", description = "The model file"),
    responses((status = 201, description = "Imported", body = super::schemas::records::Imported),
        (status = 200, description = "Already in the library", body = super::schemas::records::Imported),
        (status = 400, description = "Bad name or arguments", body = super::openapi::ErrorBody),
        (status = 401, description = "Token missing or unknown", body = super::openapi::ErrorBody),
        (status = 403, description = "The token's role is below editor", body = super::openapi::ErrorBody),
        (status = 415, description = "Unknown model extension", body = super::openapi::ErrorBody),
        (status = 422, description = "Unreadable model", body = super::openapi::ErrorBody)),
    security((), ("bearer" = [])))]
pub async fn upload(
    State(hub): State<Arc<Hub>>,
    site: Site,
    caller: Caller,
    QueryArgs(args): QueryArgs<UploadArgs>,
    body: Body,
) -> ApiResult<(StatusCode, Json<Imported>)> {
    check_name(&args.name, is_model_name, "model")?;
    let mut settings = ImportSettings::default();
    if let Some(unit) = &args.unit {
        settings.unit = Some(
            unit.parse()
                .map_err(|e| ApiError::bad_request(format!("unit: {e}")))?,
        );
    }
    if let Some(up) = &args.up {
        settings.up = Some(
            up.parse()
                .map_err(|e| ApiError::bad_request(format!("up: {e}")))?,
        );
    }
    settings.tags = args
        .tags
        .as_deref()
        .map(|t| {
            t.split(',')
                .map(str::trim)
                .filter(|t| !t.is_empty())
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default();
    let limit = hub.settings.server.max_upload_mb.saturating_mul(1 << 20);
    let part = receive(&hub, body, limit).await?;
    let dir = hub.dirs.data.join("models");
    let target = unique_path(&dir, &args.name);
    std::fs::create_dir_all(&dir)
        .and_then(|()| std::fs::rename(&part, &target))
        .map_err(|e| ApiError::internal(format!("{}: {e}", target.display())))?;
    let file = target.clone();
    let imported = with_library(&hub, true, move |lib| lib.import_file(&file, &settings)).await;
    if imported.is_err() {
        let _ = std::fs::remove_file(&target);
    }
    let imported = imported?;
    let status = match imported.status {
        scan2twin_library::ImportStatus::AlreadyPresent => StatusCode::OK,
        _ => StatusCode::CREATED,
    };
    let detail = serde_json::json!({"file_name": args.name, "id": imported.model.id,
        "status": serde_json::to_value(imported.status).unwrap_or_default()});
    let name = imported.model.name.clone();
    hub.audit(site.id(), caller.by(), "model_upload", name, detail)
        .await;
    Ok((status, Json(imported)))
}

fn is_model_name(path: &Path) -> bool {
    scan2twin_library::import::is_model(path)
}

/// `dir/name`, or `dir/stem-2.ext`, … when taken.
fn unique_path(dir: &Path, name: &str) -> std::path::PathBuf {
    let first = dir.join(name);
    if !first.exists() {
        return first;
    }
    let p = Path::new(name);
    let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("model");
    let ext = p.extension().and_then(|s| s.to_str()).unwrap_or("");
    (2..)
        .map(|k| dir.join(format!("{stem}-{k}.{ext}")))
        .find(|c| !c.exists())
        .unwrap_or(first)
}
