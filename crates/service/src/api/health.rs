//! `GET /livez` and `GET /readyz`: the probes a container runtime or a load
//! balancer asks (at the root, beside `/metrics`; open without a token).
//!
//! `/livez` says the process answers: 200 whenever it can answer at all.
//! `/readyz` says whether the twin can do its work, one named check each —
//! `startup` (recovery and warm-up done), `store` (a query answers), `library`
//! (the model bank is warm), `disk` (above `[server] min_free_disk_gb`) — and
//! answers 503 when one fails. `/api/v1/health` keeps its figures (`live.rs`).

use std::sync::Arc;
use std::time::Duration;

use axum::extract::State;
use axum::http::StatusCode;
use axum::Json;
use serde::Serialize;
use utoipa::ToSchema;

use crate::state::readiness::Phase;
use crate::state::Hub;

/// How long the store check waits for its query (the worker's commit may hold the store).
const STORE_CHECK_TIMEOUT: Duration = Duration::from_secs(5);

/// `/livez`'s body.
#[derive(Debug, Serialize, ToSchema)]
pub struct Liveness {
    /// Always `alive`.
    pub status: &'static str,
    /// The start-up phase: `recovering`, `warming` or `running`.
    pub phase: &'static str,
    pub version: &'static str,
}

/// One readiness check.
#[derive(Debug, Serialize, ToSchema)]
pub struct Check {
    /// `startup`, `store`, `library` or `disk`.
    pub name: &'static str,
    pub ok: bool,
    /// What was found, for people (why it fails, when it does).
    pub detail: String,
}

/// `/readyz`'s body.
#[derive(Debug, Serialize, ToSchema)]
pub struct Readiness {
    /// `ready`; `warming` while the daemon is still starting; else `not_ready`.
    pub status: &'static str,
    /// Every check, in a fixed order; the failing ones say why.
    pub checks: Vec<Check>,
    /// Bytes free where the data folder is (absent when it cannot be read).
    pub disk_free_bytes: Option<u64>,
    /// `[server] min_free_disk_gb` in bytes (0: no guard).
    pub disk_min_free_bytes: u64,
}

#[utoipa::path(get, path = "/livez", tag = "live",
    responses((status = 200, description = "The process answers (also while it warms up)", body = Liveness)))]
pub async fn livez(State(hub): State<Arc<Hub>>) -> Json<Liveness> {
    Json(Liveness {
        status: "alive",
        phase: hub.readiness.phase().as_str(),
        version: env!("CARGO_PKG_VERSION"),
    })
}

#[utoipa::path(get, path = "/readyz", tag = "live",
    responses(
        (status = 200, description = "Every check passes", body = Readiness),
        (status = 503, description = "A check fails (`warming` while the daemon starts); each names why", body = Readiness)))]
pub async fn readyz(State(hub): State<Arc<Hub>>) -> (StatusCode, Json<Readiness>) {
    let phase = hub.readiness.phase();
    let disk = hub
        .disk
        .check(&hub.dirs.data, hub.settings.server.min_free_disk_gb);
    let checks = vec![
        Check {
            name: "startup",
            ok: phase == Phase::Running,
            detail: phase.describe().to_string(),
        },
        store_check(&hub).await,
        library_check(&hub, phase).await,
        Check {
            name: "disk",
            ok: disk.admits(),
            detail: if disk.admits() {
                disk.describe()
            } else {
                format!("{}: new scans wait in the inbox", disk.describe())
            },
        },
    ];
    let ready = checks.iter().all(|c| c.ok);
    let status = match (ready, phase) {
        (true, _) => "ready",
        (false, Phase::Running) => "not_ready",
        (false, _) => "warming",
    };
    let code = if ready {
        StatusCode::OK
    } else {
        StatusCode::SERVICE_UNAVAILABLE
    };
    let body = Readiness {
        status,
        checks,
        disk_free_bytes: disk.free_bytes,
        disk_min_free_bytes: disk.min_free_bytes,
    };
    (code, Json(body))
}

/// The store answers a query (within [`STORE_CHECK_TIMEOUT`]).
async fn store_check(hub: &Arc<Hub>) -> Check {
    let query = hub.db(|s| Ok((s.total_queue_depth()?, s.location().to_string())));
    let (ok, detail) = match tokio::time::timeout(STORE_CHECK_TIMEOUT, query).await {
        Ok(Ok((queue, location))) => (
            true,
            format!("{location} answers; {queue} scans queued or in progress"),
        ),
        Ok(Err(e)) => (false, format!("the store does not answer: {e}")),
        Err(_) => (
            false,
            format!(
                "the store did not answer within {} s",
                STORE_CHECK_TIMEOUT.as_secs()
            ),
        ),
    };
    Check {
        name: "store",
        ok,
        detail,
    }
}

/// The model bank is built (or, after a library appeared while the daemon
/// ran, is built with the next scan): the library holds models.
async fn library_check(hub: &Arc<Hub>, phase: Phase) -> Check {
    let library = hub.dirs.library.to_string();
    let warm = match hub.twin.try_read() {
        Ok(slot) => slot.is_some(),
        // Written only to open the twin or refresh its library.
        Err(std::sync::TryLockError::WouldBlock) => true,
        Err(std::sync::TryLockError::Poisoned(_)) => false,
    };
    let (ok, detail) = if phase < Phase::Running {
        (false, format!("{library}: {}", Phase::Warming.describe()))
    } else if warm {
        (true, format!("{library}: the model bank is warm"))
    } else {
        let location = hub.dirs.library.clone();
        let counted = tokio::task::spawn_blocking(move || {
            location
                .exists()
                .then(|| location.open().and_then(|l| l.list()))
                .map(|listed| listed.map(|models| models.len()))
        })
        .await;
        match counted {
            Ok(Some(Ok(n))) if n > 0 => (
                true,
                format!("{library}: {n} models; the bank is built with the next scan"),
            ),
            Ok(Some(Ok(_))) => (
                false,
                format!("{library} holds no model: scans wait in the queue until it does"),
            ),
            Ok(Some(Err(e))) => (false, format!("the model library cannot be read: {e}")),
            Ok(None) => (
                false,
                format!(
                    "no model library at {library}: scans wait in the queue until one is imported"
                ),
            ),
            Err(e) => (false, format!("{library}: the check failed: {e}")),
        }
    };
    Check {
        name: "library",
        ok,
        detail,
    }
}
