//! What the workbench's routes share (issue 35: [`super::regions`],
//! [`super::register`], [`super::deviation`]): the last scan of a layout
//! version, read once and kept (a person draws, re-registers and drags on the
//! same scan many times in a row), the warm twin held for reading, and the
//! typed answer of a box's registration.
//!
//! The geometry is the twin's ([`scan2twin_twin::workbench`]); this file
//! only decides which scan, and turns the twin's errors into statuses.

use std::sync::{Arc, Mutex, OnceLock};

use axum::http::StatusCode;
use serde::Serialize;
use utoipa::ToSchema;

use super::error::{ApiError, ApiResult};
use super::precondition::busy;
use super::site::Site;
use crate::state::Hub;
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::Layout;
use scan2twin_store::VersionInfo;
use scan2twin_twin::workbench::{scan_in_site, BoxRegistration, WorkbenchError};
use scan2twin_twin::Twin;

/// `Retry-After` while the twin's library is being rebuilt, seconds.
pub(super) const RETRY_AFTER_SECS: u64 = 2;

/// (scan file, its site transform as text) and the cloud read from it.
type Cached = Option<(String, String, Arc<PointCloud>)>;

/// The last scan read (one at a time: it is the one people work on).
fn cache() -> &'static Mutex<Cached> {
    static CACHE: OnceLock<Mutex<Cached>> = OnceLock::new();
    CACHE.get_or_init(|| Mutex::new(None))
}

/// The layout `at` names (or the current one), and the scan it was made from
/// in its site frame.
pub(super) async fn layout_and_scan(
    hub: &Arc<Hub>,
    site: &Site,
    at: Option<String>,
) -> ApiResult<(VersionInfo, Layout, Arc<PointCloud>)> {
    let (info, layout) = super::layout::resolve(hub, site, at).await?;
    let path = match info.scan.clone() {
        Some(scan) => hub.db_at(site.id(), move |s| s.scan(&scan)).await?.path,
        None => layout.scan.file.clone(),
    };
    let site = format!("{:?}", layout.site_from_scan);
    if let Ok(c) = cache().lock() {
        if let Some((p, s, cloud)) = c.as_ref() {
            if *p == path && *s == site {
                return Ok((info, layout, cloud.clone()));
            }
        }
    }
    let (ingest, for_read) = (hub.settings.ingest, layout.clone());
    let file = path.clone();
    let cloud = tokio::task::spawn_blocking(move || {
        scan_in_site(std::path::Path::new(&file), &for_read, &ingest)
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))?
    .map_err(|e| {
        ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            format!("the layout's scan cannot be read: {e}"),
        )
    })?;
    let cloud = Arc::new(cloud);
    if let Ok(mut c) = cache().lock() {
        *c = Some((path, site, cloud.clone()));
    }
    Ok((info, layout, cloud))
}

/// Runs `f` with the warm twin held for reading, off the runtime: 404 with no
/// library, 409 with `Retry-After` while its bank is rebuilt.
pub(super) async fn with_twin<T, F>(hub: &Arc<Hub>, what: String, f: F) -> ApiResult<T>
where
    T: Send + 'static,
    F: FnOnce(&Twin) -> ApiResult<T> + Send + 'static,
{
    let hub = hub.clone();
    tokio::task::spawn_blocking(move || {
        let guard = match hub.twin.try_read() {
            Ok(g) => g,
            Err(std::sync::TryLockError::WouldBlock) => return Err(busy(&what, RETRY_AFTER_SECS)),
            Err(std::sync::TryLockError::Poisoned(_)) => {
                return Err(ApiError::internal(
                    "the twin is unavailable (a task panicked)",
                ))
            }
        };
        match guard.as_ref() {
            Some(twin) => f(twin),
            None => Err(ApiError::not_found(format!(
                "{what}: no model library with models yet"
            ))),
        }
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))?
}

/// A workbench error as a status: every one is the request's fault.
pub(super) fn refused(e: WorkbenchError) -> ApiError {
    match e {
        WorkbenchError::UnknownModel(_) => ApiError::not_found(e.to_string()),
        _ => ApiError::bad_request(e.to_string()),
    }
}

/// One candidate model placed in the box.
#[derive(Debug, Serialize, ToSchema)]
pub struct Candidate {
    /// 1 is the best.
    pub rank: usize,
    /// Library model name.
    pub model: String,
    /// Row-major 4×4 rigid transform, metres.
    pub world_from_model: [[f64; 4]; 4],
    pub rmse_m: f64,
    /// Share of the box's points within reach of the placed model.
    pub fitness: f64,
    /// Share of the model's surface the scan should see and does.
    pub coverage: f64,
    /// What the rank is by: fitness × coverage.
    pub score: f64,
    /// The model's length, width, height (m).
    pub extent_m: [f64; 3],
}

/// Where a dummy of the box would stand when no model fits.
#[derive(Debug, Serialize, ToSchema)]
pub struct BoxDummy {
    /// Footprint centre on the floor, row-major 4×4.
    pub world_from_model: [[f64; 4]; 4],
    pub extent_m: [f64; 3],
}

/// The answer of a box's registration: ranked candidates, nothing stored.
#[derive(Debug, Serialize, ToSchema)]
pub struct Candidates {
    /// The box registered (corners sorted, metres, site frame).
    pub min: [f64; 3],
    pub max: [f64; 3],
    /// `placed`, `uncertain` or `dummy` (nothing fits), as a scan decides.
    pub verdict: String,
    /// Best first.
    pub candidates: Vec<Candidate>,
    /// Every model the size preselection (or the filter) put forward.
    pub considered: Vec<String>,
    /// Object points in the box after floor and stray removal.
    pub points: usize,
    pub dummy: BoxDummy,
    /// The layout version and the scan the box was registered on.
    pub version: i64,
    pub scan: Option<String>,
    pub seconds: f64,
}

impl Candidates {
    pub(super) fn of(r: BoxRegistration, info: &VersionInfo, layout: &Layout) -> Candidates {
        let verdict = match r.verdict {
            scan2twin_engine::register::score::Verdict::Placed => "placed",
            scan2twin_engine::register::score::Verdict::Uncertain => "uncertain",
            scan2twin_engine::register::score::Verdict::Dummy => "dummy",
        };
        Candidates {
            min: r.bounds.min,
            max: r.bounds.max,
            verdict: verdict.into(),
            candidates: r
                .candidates
                .into_iter()
                .enumerate()
                .map(|(k, c)| Candidate {
                    rank: k + 1,
                    model: c.model,
                    world_from_model: c.world_from_model,
                    rmse_m: c.rmse_m,
                    fitness: c.fitness,
                    coverage: c.coverage,
                    score: c.score,
                    extent_m: c.extent_m,
                })
                .collect(),
            considered: r.considered,
            points: r.points,
            dummy: BoxDummy {
                world_from_model: r.box_world_from_model,
                extent_m: r.box_extent_m,
            },
            version: info.version,
            scan: layout.scan.id.clone(),
            seconds: r.seconds,
        }
    }
}
