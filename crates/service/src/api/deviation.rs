//! `GET /api/v1/facilities/{id}/deviation`: where a facility's placed model
//! and its scan disagree — the distances of the scan points in its box to the
//! model's surface as a top-down grid ([`scan2twin_twin::workbench::deviation`]),
//! which the dashboard draws as a heat map in its facility view. Of the
//! current layout or any `?at=` version, on the scan that version was made from.

use std::sync::Arc;

use axum::extract::State;
use axum::Json;
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};

use super::error::{ApiError, ApiResult, PathArg, QueryArgs};
use super::site::Site;
use super::workbench::{layout_and_scan, with_twin};
use scan2twin_twin::workbench::{deviation_map, DeviationError, DeviationParams};

use crate::state::Hub;

#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
pub struct DeviationArgs {
    /// Which version (as `GET /layout`); default the current one.
    pub at: Option<String>,
    /// Grid cell (m), default 0.1.
    pub cell_m: Option<f64>,
}

/// A facility's deviation map.
#[derive(Debug, Serialize, ToSchema)]
pub struct DeviationMap {
    pub facility: String,
    pub model: String,
    /// The layout version and its scan.
    pub version: i64,
    pub scan: Option<String>,
    /// Grid cell (m).
    pub cell_m: f64,
    /// World x, y of the grid's lower left corner (m).
    pub origin_m: [f64; 2],
    pub cols: usize,
    pub rows: usize,
    /// Row-major from `origin_m`, row 0 southmost (+y north): the mean
    /// distance of the cell's scan points to the model (m); null: no points.
    pub cells: Vec<Option<f64>>,
    /// Scan points measured.
    pub points: usize,
    pub mean_m: f64,
    pub p95_m: f64,
    pub max_m: f64,
    /// Distances are capped at this (m).
    pub max_distance_m: f64,
}

#[utoipa::path(get, path = "/facilities/{id}/deviation", tag = "workbench",
    params(("id" = String, Path, description = "Facility id, F-…"), DeviationArgs),
    responses((status = 200, description = "The scan points' distances to the placed model, as a top-down grid", body = DeviationMap),
        (status = 400, description = "A dummy (no model), a bad cell size", body = super::openapi::ErrorBody),
        (status = 404, description = "No such facility, no layout, or no library", body = super::openapi::ErrorBody),
        (status = 422, description = "The scan holds no points in the facility's box, or cannot be read", body = super::openapi::ErrorBody)))]
pub async fn deviation(
    State(hub): State<Arc<Hub>>,
    site: Site,
    PathArg(id): PathArg<String>,
    QueryArgs(args): QueryArgs<DeviationArgs>,
) -> ApiResult<Json<DeviationMap>> {
    let (info, layout, cloud) = layout_and_scan(&hub, &site, args.at).await?;
    let placement = layout.facility(&id).cloned().ok_or_else(|| {
        ApiError::not_found(format!("no facility {id} in layout v{}", info.version))
    })?;
    let params = DeviationParams {
        cell_m: args.cell_m.unwrap_or(DeviationParams::default().cell_m),
        ..DeviationParams::default()
    };
    let map = with_twin(&hub, format!("the deviation map of {id}"), move |twin| {
        deviation_map(twin, &cloud, &placement, &params).map_err(|e| match e {
            DeviationError::UnknownModel { .. } => ApiError::not_found(e.to_string()),
            DeviationError::NoPoints(_) | DeviationError::NoSamples { .. } => {
                ApiError::new(axum::http::StatusCode::UNPROCESSABLE_ENTITY, e.to_string())
            }
            _ => ApiError::bad_request(e.to_string()),
        })
    })
    .await?;
    Ok(Json(DeviationMap {
        facility: map.facility,
        model: map.model,
        version: info.version,
        scan: layout.scan.id.clone(),
        cell_m: map.cell_m,
        origin_m: map.origin_m,
        cols: map.cols,
        rows: map.rows,
        cells: map.cells,
        points: map.points,
        mean_m: map.mean_m,
        p95_m: map.p95_m,
        max_m: map.max_m,
        max_distance_m: params.max_distance_m,
    }))
}
