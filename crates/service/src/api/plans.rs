//! `/api/v1/plans`: planned layouts (issue 34). A planner uploads the file
//! `scan2twin compare` reads (layout.json, the visTABLE XLSX, the Plant
//! Simulation CSV/JSON, a DXF of block inserts); it is read at once by the
//! export crate's readers — a file they refuse is a 4xx naming the problem,
//! never a stored plan — and kept in the store as read, with its name, who
//! uploaded it and when. [`super::compare`] compares the as-is layout with one.

use std::path::Path;
use std::sync::Arc;

use axum::body::Body;
use axum::extract::{OriginalUri, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::Json;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use utoipa::ToSchema;

use super::auth::Caller;
use super::error::{ApiError, ApiResult, PathArg, QueryArgs};
use super::page::{link, page, PageArgs};
use super::scans::receive;
use super::site::Site;
use crate::state::Hub;
use scan2twin_export::compare::{self, Plan, PlanError, PlanOptions, PlannedFacility};
use scan2twin_store::{NewPlan, PlanInfo};

/// A stored plan: its header and the planned facilities (site frame, metres).
#[derive(Debug, Serialize, ToSchema)]
pub struct StoredPlan {
    #[serde(flatten)]
    pub info: PlanInfo,
    /// The planned facilities, in the file's order.
    pub planned: Vec<PlannedFacility>,
}

/// The longest plan name (a label for people, not a file name).
const MAX_NAME_CHARS: usize = 200;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UploadArgs {
    /// The plan's name.
    name: String,
    /// `json` (`layout`), `xlsx` (`vistable`), `csv` (`plantsim`) or `dxf`.
    format: Option<String>,
    /// The file's name, for the record and messages (default: `name`).
    file: Option<String>,
    /// The unit of the plan's coordinates, overriding what the file states.
    unit: Option<String>,
}

/// The reader's extension for a `?format=` word.
fn format_word(word: &str) -> Option<&'static str> {
    Some(match word.to_ascii_lowercase().as_str() {
        "json" | "layout" => "json",
        "xlsx" | "vistable" => "xlsx",
        "csv" | "plantsim" => "csv",
        "dxf" => "dxf",
        _ => return None,
    })
}

/// The reader's extension for a body's media type.
fn format_of_media(media: &str) -> Option<&'static str> {
    let essence = media.split(';').next().unwrap_or("").trim();
    Some(match essence.to_ascii_lowercase().as_str() {
        "application/json" | "text/json" => "json",
        "application/vnd.openxmlformats-officedocument.spreadsheetml.sheet" => "xlsx",
        "text/csv" | "application/csv" => "csv",
        "image/vnd.dxf" | "image/x-dxf" | "application/dxf" | "application/x-dxf" => "dxf",
        _ => return None,
    })
}

/// The plan's format: `?format=`, else the `Content-Type`, else the file name's extension.
fn plan_format(args: &UploadArgs, headers: &HeaderMap, file: &str) -> ApiResult<&'static str> {
    if let Some(word) = &args.format {
        return format_word(word).ok_or_else(|| {
            ApiError::bad_request(format!(
                "format={word:?}: expected json (layout), xlsx (vistable), csv (plantsim) or dxf"
            ))
        });
    }
    let media = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    let ext = Path::new(file)
        .extension()
        .and_then(|e| e.to_str())
        .and_then(format_word);
    format_of_media(media).or(ext).ok_or_else(|| {
        ApiError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            format!(
                "plan {file:?}: say its format with ?format=json|xlsx|csv|dxf, a Content-Type \
                 (application/json, the XLSX type, text/csv, image/vnd.dxf) or the file's \
                 extension (Content-Type {media:?} names none)"
            ),
        )
    })
}

/// A plan the readers refuse is the caller's: 422 (415 for an unknown format).
pub(super) fn plan_error(e: PlanError) -> ApiError {
    match e {
        PlanError::UnknownFormat { .. } => {
            ApiError::new(StatusCode::UNSUPPORTED_MEDIA_TYPE, e.to_string())
        }
        other => ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, other.to_string()),
    }
}

/// The body, read into memory (at most `[compare] max_plan_mb`).
async fn body_bytes(hub: &Arc<Hub>, body: Body) -> ApiResult<Vec<u8>> {
    let limit_mb = hub.settings.compare.max_plan_mb;
    let part = receive(hub, body, limit_mb.saturating_mul(1 << 20))
        .await
        .map_err(|e| match e.status {
            StatusCode::PAYLOAD_TOO_LARGE => ApiError::new(
                e.status,
                format!("plan larger than the limit of {limit_mb} MiB ([compare] max_plan_mb)"),
            ),
            _ => e,
        })?;
    let bytes = tokio::fs::read(&part).await;
    let _ = tokio::fs::remove_file(&part).await;
    bytes.map_err(|e| ApiError::internal(format!("{}: {e}", part.display())))
}

/// Reads an uploaded plan as `compare` reads a file; a plan of no facility is refused.
fn read_upload(file: &str, ext: &str, bytes: &[u8], unit: Option<&str>) -> ApiResult<Plan> {
    let unit = unit
        .map(str::parse)
        .transpose()
        .map_err(|e| ApiError::bad_request(format!("unit: {e}")))?;
    let options = PlanOptions {
        unit,
        ..PlanOptions::default()
    };
    let plan =
        compare::read_plan_bytes(Path::new(file), ext, bytes, &options).map_err(plan_error)?;
    if plan.facilities.is_empty() {
        return Err(ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            format!("{file}: the plan holds no facility"),
        ));
    }
    Ok(plan)
}

/// The format word a plan is stored under (`layout`, `vistable`, …).
fn format_name(plan: &Plan) -> String {
    serde_json::to_value(plan.format)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// `POST /plans?name=…[&format=…][&file=…][&unit=…]`: the planned file as the body.
#[utoipa::path(post, path = "/plans", tag = "plans",
    params(("name" = String, Query, description = "The plan's name"),
        ("format" = Option<String>, Query, description = "json (layout), xlsx (vistable), csv (plantsim) or dxf; default: by Content-Type, then by the file name's extension"),
        ("file" = Option<String>, Query, description = "The file's name, for the record and messages (default: name)"),
        ("unit" = Option<String>, Query, description = "mm, cm, m, in or ft: the unit of the plan's coordinates, overriding what the file states")),
    request_body(content = Vec<u8>, content_type = "application/octet-stream", description = "The planned layout: layout.json, visTABLE XLSX, Plant Simulation CSV/JSON or DXF"),
    responses((status = 201, description = "Read and stored", body = StoredPlan),
        (status = 400, description = "Bad name or arguments", body = super::openapi::ErrorBody),
        (status = 401, description = "Token missing or unknown", body = super::openapi::ErrorBody),
        (status = 403, description = "The token's role is below editor", body = super::openapi::ErrorBody),
        (status = 413, description = "Larger than `[compare] max_plan_mb`", body = super::openapi::ErrorBody),
        (status = 415, description = "No format given or recognised", body = super::openapi::ErrorBody),
        (status = 422, description = "The file is not a plan the readers can read (the message names the problem), or holds no facility", body = super::openapi::ErrorBody)),
    security((), ("bearer" = [])))]
pub async fn upload(
    State(hub): State<Arc<Hub>>,
    site: Site,
    caller: Caller,
    headers: HeaderMap,
    QueryArgs(args): QueryArgs<UploadArgs>,
    body: Body,
) -> ApiResult<(StatusCode, Json<StoredPlan>)> {
    let name = args.name.trim().to_string();
    if name.is_empty() || name.chars().count() > MAX_NAME_CHARS {
        return Err(ApiError::bad_request(format!(
            "name: a plan needs a name of 1 to {MAX_NAME_CHARS} characters"
        )));
    }
    let file = args.file.clone().unwrap_or_else(|| name.clone());
    let ext = plan_format(&args, &headers, &file)?;
    let bytes = body_bytes(&hub, body).await?;
    let (unit, read_file) = (args.unit.clone(), file.clone());
    let plan = tokio::task::spawn_blocking(move || {
        read_upload(&read_file, ext, &bytes, unit.as_deref()).map(|p| (p, bytes))
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))?;
    let (plan, bytes) = plan?;
    let by = caller.by();
    let (stored, who) = (plan.clone(), by.clone());
    let info = hub
        .db_at(site.id(), move |s| {
            let new = NewPlan {
                name: &name,
                format: &format_name(&stored),
                unit: stored.unit.as_str(),
                file_name: &file,
                bytes: bytes.len() as i64,
                sha256: &hex(&Sha256::digest(&bytes)),
                facilities: stored.facilities.len() as i64,
                by: who.as_deref(),
            };
            s.insert_plan(&new, &stored)
        })
        .await?;
    let detail = serde_json::json!({"name": info.name, "file_name": info.file_name,
        "format": info.format, "facilities": info.facilities});
    hub.audit(
        site.id(),
        by,
        "plan_upload",
        format!("plan {}", info.id),
        detail,
    )
    .await;
    let planned = plan.facilities;
    Ok((StatusCode::CREATED, Json(StoredPlan { info, planned })))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[utoipa::path(get, path = "/plans", tag = "plans",
    params(("limit" = Option<usize>, Query, minimum = 1, maximum = 1000, description = "At most this many plans (a page); default every plan"),
        ("after" = Option<i64>, Query, description = "The `id` of the last plan of the previous page")),
    responses((status = 200, description = "Every stored plan's header (or a page of them), oldest first; `Link: <…>; rel=\"next\"` when more follow", body = Vec<PlanInfo>,
        headers(("Link" = String, description = "`<…?limit=N&after=ID>; rel=\"next\"` when more follow")))))]
pub async fn list(
    State(hub): State<Arc<Hub>>,
    site: Site,
    uri: OriginalUri,
    QueryArgs(args): QueryArgs<PageArgs>,
) -> ApiResult<(HeaderMap, Json<Vec<PlanInfo>>)> {
    let all = hub.db_at(site.id(), |s| s.plans()).await?;
    let page = page(all, args.limit, args.after.as_deref(), |p| p.id, "plan id")?;
    Ok((link(&uri, &page), Json(page.items)))
}

/// The site's plan `id` names, read back as the export crate's [`Plan`]; 404 when there is none.
pub(super) async fn stored(hub: &Arc<Hub>, site: &Site, id: i64) -> ApiResult<(PlanInfo, Plan)> {
    hub.db_at(site.id(), move |s| s.plan::<Plan>(id))
        .await?
        .ok_or_else(|| ApiError::not_found(format!("no plan {id} (GET /api/v1/plans lists them)")))
}

#[utoipa::path(get, path = "/plans/{id}", tag = "plans",
    params(("id" = i64, Path, example = 1, description = "The plan's id")),
    responses((status = 200, description = "The plan's header and its planned facilities", body = StoredPlan),
        (status = 404, description = "No such plan", body = super::openapi::ErrorBody)))]
pub async fn one(
    State(hub): State<Arc<Hub>>,
    site: Site,
    PathArg(id): PathArg<i64>,
) -> ApiResult<Json<StoredPlan>> {
    let (info, plan) = stored(&hub, &site, id).await?;
    Ok(Json(StoredPlan {
        info,
        planned: plan.facilities,
    }))
}

#[utoipa::path(delete, path = "/plans/{id}", tag = "plans",
    params(("id" = i64, Path, example = 1, description = "The plan's id")),
    responses((status = 200, description = "Removed: its header", body = PlanInfo),
        (status = 401, description = "Token missing or unknown", body = super::openapi::ErrorBody),
        (status = 403, description = "The token's role is below admin", body = super::openapi::ErrorBody),
        (status = 404, description = "No such plan", body = super::openapi::ErrorBody)),
    security((), ("bearer" = [])))]
pub async fn delete(
    State(hub): State<Arc<Hub>>,
    site: Site,
    caller: Caller,
    PathArg(id): PathArg<i64>,
) -> ApiResult<Json<PlanInfo>> {
    let info = hub
        .db_at(site.id(), move |s| s.delete_plan(id))
        .await?
        .ok_or_else(|| ApiError::not_found(format!("no plan {id}")))?;
    let detail = serde_json::json!({"name": info.name, "file_name": info.file_name});
    hub.audit(
        site.id(),
        caller.by(),
        "plan_delete",
        format!("plan {id}"),
        detail,
    )
    .await;
    Ok(Json(info))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_format_comes_from_the_argument_the_media_type_or_the_extension() {
        let args = |format: Option<&str>| UploadArgs {
            name: "p".into(),
            format: format.map(str::to_string),
            file: None,
            unit: None,
        };
        let mut headers = HeaderMap::new();
        assert_eq!(
            plan_format(&args(Some("vistable")), &headers, "p").unwrap(),
            "xlsx"
        );
        assert!(plan_format(&args(Some("pdf")), &headers, "p").is_err());
        let none = plan_format(&args(None), &headers, "p").unwrap_err();
        assert_eq!(none.status, StatusCode::UNSUPPORTED_MEDIA_TYPE);
        assert_eq!(
            plan_format(&args(None), &headers, "hall.DXF").unwrap(),
            "dxf"
        );
        headers.insert(
            header::CONTENT_TYPE,
            "text/csv; charset=utf-8".parse().unwrap(),
        );
        assert_eq!(
            plan_format(&args(None), &headers, "hall.dxf").unwrap(),
            "csv"
        );
    }
}
