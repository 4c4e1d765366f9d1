//! `GET /api/v1/layout/export?format=…` and `GET /api/v1/layout/kpis`: the
//! planner exports and KPIs of [`scan2twin_export`] for the current layout or any
//! `?at=` version. The floor of a scan is computed once and kept.

use std::sync::Arc;

use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::error::{ApiError, ApiResult, QueryArgs};
use super::layout::resolve;
use super::site::Site;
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

/// The files of an export of several (plantsim), when no `file` is asked for.
#[derive(Debug, Serialize, ToSchema)]
pub struct ExportFiles {
    pub format: &'static str,
    pub files: Vec<ExportedFile>,
}

/// One file of an export: ask for it with `?file=NAME`.
#[derive(Debug, Serialize, ToSchema)]
pub struct ExportedFile {
    pub name: String,
    pub media_type: &'static str,
    pub bytes: usize,
}

/// Plant Simulation's JSON file (`?format=plantsim&file=….json`).
#[derive(Debug, Serialize, ToSchema)]
#[allow(dead_code)] // the document's, as `ExportJson`
pub struct PlantsimJson {
    /// `mm`.
    pub units: String,
    /// The scan file of the layout.
    pub scan: String,
    /// One row per facility (as the CSV's).
    pub facilities: Vec<serde_json::Map<String, serde_json::Value>>,
}

/// A JSON answer of an export: the list of files, or the Plant Simulation JSON file.
#[derive(Debug, Serialize, ToSchema)]
#[serde(untagged)]
#[allow(dead_code)] // the document's: the Plant Simulation file is sent as its bytes
pub enum ExportJson {
    Files(ExportFiles),
    Plantsim(PlantsimJson),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KpiArgs {
    at: Option<String>,
}

/// The site's layout `at` names, its version number and the site's version
/// before it (for the floor plan's changes).
pub(super) async fn layouts(
    hub: &Arc<Hub>,
    site: &Site,
    at: Option<String>,
) -> ApiResult<(i64, Layout, Option<Layout>)> {
    let (info, layout) = resolve(hub, site, at).await?;
    let version = info.version;
    let previous = hub
        .db_at(site.id(), move |s| s.layout_before(version))
        .await?
        .map(|(_, l)| l);
    Ok((info.version, layout, previous))
}

/// Runs `make` on a blocking thread with the export input of `layout` against
/// `previous`: the library, the scan's floor (cached) and the `[diff]` settings.
pub(super) async fn with_input<T: Send + 'static>(
    hub: &Arc<Hub>,
    layout: Layout,
    previous: Option<Layout>,
    make: impl FnOnce(&ExportInput<'_>, &Hub) -> T + Send + 'static,
) -> ApiResult<T> {
    let worker = hub.clone();
    tokio::task::spawn_blocking(move || {
        let library = open_library(&worker);
        let floor = floor_of(&worker, &layout);
        let input = ExportInput {
            previous: previous.as_ref(),
            library: library.as_ref(),
            floor: floor.as_ref(),
            diff: worker.settings.diff,
            ..ExportInput::new(&layout)
        };
        make(&input, &worker)
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))
}

/// The floor of `layout`'s scan, from the cache when it holds that scan's.
/// A miss reads the scan through the ingest (voxel-downsampled as
/// `[ingest]` says, in bounded memory), never at full resolution: the floor's
/// raster cells are far larger than the voxel.
pub(super) fn floor_of(hub: &Hub, layout: &Layout) -> Option<Floor> {
    let file = layout.scan.file.clone();
    hub.floor_cache.get_or_compute(&file, || {
        let path = std::path::Path::new(&file);
        match scan2twin_geom::ingest::ingest(path, &hub.settings.ingest, None) {
            Ok(read) => Floor::from_cloud(
                &read.cloud,
                &Pose::identity(),
                &file,
                &FloorParams::default(),
            ),
            Err(e) => {
                tracing::warn!(scan = %file, error = %e, "floor plan without the scan");
                None
            }
        }
    })
}

pub(super) fn open_library(hub: &Hub) -> Option<Library> {
    let location = &hub.dirs.library;
    location.exists().then(|| location.open().ok()).flatten()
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
    params(("format" = scan2twin_export::Format, Query, description = "vistable, plantsim, gltf, svg, png, ifc or dxf"),
        ("at" = Option<String>, Query, description = "Which version (as GET /layout); default current"),
        ("file" = Option<String>, Query, description = "For formats of several files (plantsim): which one; without it, the list")),
    responses((status = 200, description = "The export file, in its format's media type (or, for plantsim without `file`, the list of files)",
            content((ExportJson = "application/json"), (Vec<u8> = "application/vnd.openxmlformats-officedocument.spreadsheetml.sheet"),
                (Vec<u8> = "model/gltf-binary"), (String = "image/svg+xml"), (Vec<u8> = "image/png"),
                (String = "application/x-step"), (String = "image/vnd.dxf"), (String = "text/csv"), (String = "text/plain"))),
        (status = 400, description = "Unknown format or unreadable arguments", body = super::openapi::ErrorBody),
        (status = 404, description = "No layout (at that point)", body = super::openapi::ErrorBody)))]
pub async fn export(
    State(hub): State<Arc<Hub>>,
    site: Site,
    QueryArgs(args): QueryArgs<ExportArgs>,
) -> ApiResult<Response> {
    let format: Format = args.format.parse().map_err(export_error)?;
    let (_, layout, previous) = layouts(&hub, &site, args.at.clone()).await?;
    let files = with_input(&hub, layout, previous, move |input, hub| {
        scan2twin_export::render_input(format, input, &hub.settings.export)
    })
    .await?
    .map_err(export_error)?;
    let chosen = match (&args.file, files.len()) {
        (None, 1) => files.into_iter().next(),
        (None, _) => {
            let files = files
                .iter()
                .map(|f| ExportedFile {
                    name: f.name.clone(),
                    media_type: f.media_type,
                    bytes: f.bytes.len(),
                })
                .collect();
            let list = ExportFiles {
                format: format.as_str(),
                files,
            };
            return Ok(Json(ExportJson::Files(list)).into_response());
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
    responses((status = 200, description = "Floor utilisation, clearances", body = Kpis),
        (status = 404, description = "No layout (at that point)", body = super::openapi::ErrorBody)))]
pub async fn kpis(
    State(hub): State<Arc<Hub>>,
    site: Site,
    QueryArgs(args): QueryArgs<KpiArgs>,
) -> ApiResult<Json<Kpis>> {
    let (_, layout, _) = layouts(&hub, &site, args.at).await?;
    let kpis = with_input(&hub, layout, None, |input, hub| {
        scan2twin_export::kpis_input(input, &hub.settings.export)
    })
    .await?
    .map_err(export_error)?;
    Ok(Json(kpis))
}
