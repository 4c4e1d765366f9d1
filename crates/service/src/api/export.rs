//! `GET /api/v1/layout/export?format=…` and `GET /api/v1/layout/kpis`: the
//! planner exports and KPIs of [`scan2twin_export`] for the current layout or any
//! `?at=` version. The floor of a scan is computed once and kept.

use std::sync::Arc;

use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Deserialize;

use super::error::{ApiError, ApiResult, QueryArgs};
use super::layout::resolve;
use crate::state::Hub;
use scan2twin_export::{ExportInput, Floor, FloorParams, Format, Kpis};
use scan2twin_geom::layout::{Layout, Pose};
use scan2twin_library::Library;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExportArgs {
    /// `vistable`, `plantsim`, `gltf`, `svg`, `png`, `ifc` or `dxf`.
    format: String,
    /// Which version (as `GET /layout`); default the current one.
    at: Option<String>,
    /// For formats of several files (plantsim): which one; without it, the list.
    file: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KpiArgs {
    at: Option<String>,
}

/// The layout `at` names and the version before it (for the floor plan's changes).
async fn layouts(hub: &Arc<Hub>, at: Option<String>) -> ApiResult<(Layout, Option<Layout>)> {
    let (info, layout) = resolve(hub, at).await?;
    let before = info.version - 1;
    let previous = hub
        .db(move |s| s.layout_version(before))
        .await?
        .map(|(_, l)| l);
    Ok((layout, previous))
}

/// The floor of `layout`'s scan, from the cache when it is that scan's.
fn floor_of(hub: &Hub, layout: &Layout) -> Option<Floor> {
    let file = layout.scan.file.clone();
    if let Ok(cache) = hub.floor_cache.lock() {
        if let Some((f, floor)) = cache.as_ref() {
            if *f == file {
                return Some(floor.clone());
            }
        }
    }
    let floor = Floor::from_scan_file(
        std::path::Path::new(&file),
        &Pose::identity(),
        &FloorParams::default(),
    )?;
    if let Ok(mut cache) = hub.floor_cache.lock() {
        *cache = Some((file, floor.clone()));
    }
    Some(floor)
}

fn open_library(hub: &Hub) -> Option<Library> {
    let path = &hub.dirs.library_db;
    path.is_file().then(|| Library::open(path).ok()).flatten()
}

fn export_error(e: scan2twin_export::Error) -> ApiError {
    match e {
        scan2twin_export::Error::UnknownFormat(_) | scan2twin_export::Error::BadLayout(_) => {
            ApiError::bad_request(e.to_string())
        }
        other => ApiError::internal(other.to_string()),
    }
}

#[utoipa::path(get, path = "/layout/export", tag = "layout",
    params(("format" = String, Query, description = "vistable, plantsim, gltf, svg, png, ifc or dxf"),
        ("at" = Option<String>, Query, description = "Which version (as GET /layout); default current"),
        ("file" = Option<String>, Query, description = "For formats of several files (plantsim): which one; without it, the list")),
    responses((status = 200, description = "The export file (or, for plantsim without `file`, the list of files)", body = Vec<u8>),
        (status = 400, description = "Unknown format or unreadable arguments", body = super::openapi::ErrorBody),
        (status = 404, description = "No layout (at that point)", body = super::openapi::ErrorBody)))]
pub async fn export(
    State(hub): State<Arc<Hub>>,
    QueryArgs(args): QueryArgs<ExportArgs>,
) -> ApiResult<Response> {
    let format: Format = args.format.parse().map_err(export_error)?;
    let (layout, previous) = layouts(&hub, args.at.clone()).await?;
    let worker = hub.clone();
    let files = tokio::task::spawn_blocking(move || {
        let library = open_library(&worker);
        let floor = floor_of(&worker, &layout);
        let input = ExportInput {
            previous: previous.as_ref(),
            library: library.as_ref(),
            floor: floor.as_ref(),
            diff: worker.settings.diff,
            ..ExportInput::new(&layout)
        };
        scan2twin_export::render_input(format, &input, &worker.settings.export)
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))?
    .map_err(export_error)?;
    let chosen = match (&args.file, files.len()) {
        (None, 1) => files.into_iter().next(),
        (None, _) => {
            let list: Vec<_> = files
                .iter()
                .map(|f| serde_json::json!({"name": f.name, "media_type": f.media_type, "bytes": f.bytes.len()}))
                .collect();
            return Ok(
                Json(serde_json::json!({"format": format.as_str(), "files": list})).into_response(),
            );
        }
        (Some(name), _) => Some(files.into_iter().find(|f| f.name == *name).ok_or_else(|| {
            ApiError::not_found(format!("{} export has no file {name:?}", format.as_str()))
        })?),
    };
    let file = chosen.ok_or_else(|| ApiError::internal("the export wrote no file"))?;
    Ok((
        [
            (header::CONTENT_TYPE, file.media_type.to_string()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"{}\"", file.name),
            ),
        ],
        file.bytes,
    )
        .into_response())
}

#[utoipa::path(get, path = "/layout/kpis", tag = "layout",
    params(("at" = Option<String>, Query, description = "Which version (as GET /layout); default current")),
    responses((status = 200, description = "Floor utilisation, clearances", body = serde_json::Value),
        (status = 404, description = "No layout (at that point)", body = super::openapi::ErrorBody)))]
pub async fn kpis(
    State(hub): State<Arc<Hub>>,
    QueryArgs(args): QueryArgs<KpiArgs>,
) -> ApiResult<Json<Kpis>> {
    let (layout, _) = layouts(&hub, args.at).await?;
    let worker = hub.clone();
    let kpis = tokio::task::spawn_blocking(move || {
        let library = open_library(&worker);
        let floor = floor_of(&worker, &layout);
        let input = ExportInput {
            library: library.as_ref(),
            floor: floor.as_ref(),
            ..ExportInput::new(&layout)
        };
        scan2twin_export::kpis_input(&input, &worker.settings.export)
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))?
    .map_err(export_error)?;
    Ok(Json(kpis))
}
