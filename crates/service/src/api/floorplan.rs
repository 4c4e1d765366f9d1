//! `GET /api/v1/layout/plan`: the floor plan as geometry (metres, site
//! frame) for the dashboard's interactive plan — the same facts the SVG
//! export draws ([`scan2twin_export::Prepared`]: footprints, the change that
//! outlines each facility, ghosts of what moved or went since the version
//! before, the hall outline, the floor raster and the standing structure),
//! but as numbers the page draws itself, so it can pan, zoom, hover, select
//! and drag without a picture in between.

use std::sync::Arc;

use axum::extract::State;
use axum::Json;
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};

use super::error::{ApiError, ApiResult, QueryArgs};
use super::export::{layouts, with_input};
use super::site::Site;
use crate::state::Hub;
use scan2twin_export::Prepared;
use scan2twin_geom::layout::ChangeKind;

#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
pub struct PlanArgs {
    /// Which version (as `GET /layout`); default the current one.
    pub at: Option<String>,
}

/// One facility on the plan.
#[derive(Debug, Serialize, ToSchema)]
pub struct PlanFacility {
    pub facility: String,
    pub model: String,
    /// `placed`, `uncertain`, `dummy`, `not_observed`, `pending`.
    pub status: String,
    /// The footprint's four corners (m).
    pub footprint: [[f64; 2]; 4],
    /// The change since the version before that outlines it (`moved`, `added`, …).
    pub change: Option<String>,
}

/// Where a facility stood in the version before.
#[derive(Debug, Serialize, ToSchema)]
pub struct PlanGhost {
    pub facility: String,
    pub model: String,
    /// `moved` or `removed`.
    pub kind: String,
    pub footprint: [[f64; 2]; 4],
}

/// Runs of raster cells: `[row, first column, count]`.
#[derive(Debug, Serialize, ToSchema)]
pub struct PlanRaster {
    /// World x, y of cell (0, 0)'s lower left corner (m).
    pub origin: [f64; 2],
    pub cell_m: f64,
    /// Cells that saw the floor.
    pub floor: Vec<[usize; 3]>,
    /// Cells of standing structure no facility explains (walls, columns).
    pub structure: Vec<[usize; 3]>,
}

/// The plan of one layout version.
#[derive(Debug, Serialize, ToSchema)]
pub struct PlanView {
    pub version: i64,
    /// The hall outline (m), counter-clockwise.
    pub outline: Vec<[f64; 2]>,
    pub raster: PlanRaster,
    pub facilities: Vec<PlanFacility>,
    pub ghosts: Vec<PlanGhost>,
}

#[utoipa::path(get, path = "/layout/plan", tag = "workbench",
    params(PlanArgs),
    responses((status = 200, description = "The floor plan's geometry (m): footprints, changes, ghosts, hall, floor raster", body = PlanView),
        (status = 404, description = "No layout (at that point)", body = super::openapi::ErrorBody)))]
pub async fn plan(
    State(hub): State<Arc<Hub>>,
    site: Site,
    QueryArgs(args): QueryArgs<PlanArgs>,
) -> ApiResult<Json<PlanView>> {
    let (version, layout, previous) = layouts(&hub, &site, args.at).await?;
    let view = with_input(&hub, layout, previous, move |input, hub| {
        let prepared = Prepared::new(input, &hub.settings.export)
            .map_err(|e| ApiError::bad_request(e.to_string()))?;
        Ok::<_, ApiError>(view_of(&prepared, version))
    })
    .await??;
    Ok(Json(view))
}

fn kind(k: ChangeKind) -> String {
    serde_json::to_value(k)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

fn view_of(p: &Prepared<'_>, version: i64) -> PlanView {
    let change_of = |id: &str| {
        p.changes.as_ref().and_then(|(diff, _)| {
            diff.changes
                .iter()
                .rev()
                .find(|c| c.facility == id && c.kind != ChangeKind::Removed)
                .map(|c| kind(c.kind))
        })
    };
    let facilities = p
        .resolved
        .facilities
        .iter()
        .map(|f| PlanFacility {
            facility: f.placement.facility.clone(),
            model: f.placement.model.clone(),
            status: serde_json::to_value(f.placement.status)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default(),
            footprint: f.footprint.corners(),
            change: change_of(&f.placement.facility),
        })
        .collect();
    PlanView {
        version,
        outline: p.floor.outline.clone(),
        raster: raster_of(p),
        facilities,
        ghosts: ghosts_of(p),
    }
}

/// The previous version's footprints of what moved or was removed.
fn ghosts_of(p: &Prepared<'_>) -> Vec<PlanGhost> {
    let Some((diff, before)) = &p.changes else {
        return Vec::new();
    };
    diff.changes
        .iter()
        .filter(|c| matches!(c.kind, ChangeKind::Moved | ChangeKind::Removed))
        .filter_map(|c| {
            let was = before
                .facilities
                .iter()
                .find(|f| c.before.as_ref() == Some(&f.placement.world_from_model))
                .or_else(|| {
                    before
                        .facilities
                        .iter()
                        .find(|f| f.placement.facility == c.facility)
                })?;
            Some(PlanGhost {
                facility: c.facility.clone(),
                model: was.placement.model.clone(),
                kind: kind(c.kind),
                footprint: was.footprint.corners(),
            })
        })
        .collect()
}

fn raster_of(p: &Prepared<'_>) -> PlanRaster {
    let r = &p.floor.raster;
    let runs = |on: &dyn Fn(usize, usize) -> bool| {
        let mut out = Vec::new();
        for j in 0..r.rows {
            let mut i = 0;
            while i < r.cols {
                if !on(i, j) {
                    i += 1;
                    continue;
                }
                let start = i;
                while i < r.cols && on(i, j) {
                    i += 1;
                }
                out.push([j, start, i - start]);
            }
        }
        out
    };
    PlanRaster {
        origin: r.origin,
        cell_m: r.cell_m,
        floor: runs(&|i, j| r.floor.get(j * r.cols + i).copied().unwrap_or(false)),
        structure: runs(&|i, j| p.unexplained_structure(i, j)),
    }
}
