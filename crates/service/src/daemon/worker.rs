//! The workers: `[worker] count` tasks (one by default), each taking the
//! oldest queued scan as a lease ([`scan2twin_store::Store::claim_lease`])
//! that it renews while it works ([`lease`]). A site's scans go one at a time,
//! in arrival order, each building on the layout the previous scan of its site
//! left (a site's twin never sees another site's layout or facilities);
//! different sites' scans run in parallel. Daemons on one PostgreSQL store
//! share the queue the same way, and a worker killed mid-scan loses its lease
//! to another. Geometry runs on a blocking thread, so the API stays
//! responsive; the result is committed in one store transaction, only while
//! the worker still holds the lease.
//!
//! The scan is processed against the version current when it started; people
//! may edit the layout meanwhile (the worker holds the twin only for reading
//! while it processes, and the store not at all), and the commit carries their
//! edits onto the scan's result ([`scan2twin_store::rebase`]).
//!
//! A scan the twin cannot read (bad format, no points) is quarantined with a
//! reason and marked `failed`; a passing problem (no library yet, a disk error)
//! puts it back in the queue and the worker waits before trying again.

pub(super) mod lease;
mod quarantine;
mod summary;

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use tokio::sync::watch;

use crate::state::progress::progress_of;
use crate::state::{DbError, Hub};
use scan2twin_geom::layout::{FacilityId, Layout};
use scan2twin_store::{NewVersion, ScanRow};
use scan2twin_twin::{ScanInput, ScanReport, Twin};
use scan2twin_viz::{Viz, VizOptions, VizWorker};

/// How long the worker waits after a passing failure before the next try.
const RETRY_AFTER: Duration = Duration::from_secs(5);
/// A scan whose processing failed for passing reasons this often is given up.
const MAX_ATTEMPTS: i64 = 5;

/// Runs `[worker] count` workers until `shutdown` turns true; each finishes
/// the scan in progress first.
pub async fn run(hub: Arc<Hub>, shutdown: watch::Receiver<bool>) {
    let viz = Arc::new(start_viz(&hub));
    lease::take_back_leases(&hub).await;
    let name = lease::daemon_name(&hub.settings.worker);
    let workers: Vec<_> = (0..hub.settings.worker.count)
        .map(|index| {
            let worker = format!("{name}:{index}");
            tracing::info!(%worker, lease_secs = hub.settings.worker.lease_secs, "worker started");
            tokio::spawn(work(hub.clone(), viz.clone(), worker, shutdown.clone()))
        })
        .collect();
    for w in workers {
        if let Err(e) = w.await {
            tracing::error!(error = %e, "a worker panicked");
        }
    }
    if let Ok(viz) = Arc::try_unwrap(viz) {
        let _ = tokio::task::spawn_blocking(move || viz.stop()).await;
    }
    tracing::info!("workers stopped");
}

/// One worker: claims, processes and commits scans until `shutdown`.
async fn work(
    hub: Arc<Hub>,
    viz: Arc<VizWorker>,
    worker: String,
    mut shutdown: watch::Receiver<bool>,
) {
    let lease_secs = hub.settings.worker.lease_secs;
    loop {
        if *shutdown.borrow() {
            break;
        }
        let me = worker.clone();
        match hub.db(move |s| s.claim_lease(&me, lease_secs)).await {
            Ok(Some(scan)) => {
                let processed = process_leased(&hub, &viz, &worker, scan).await;
                // The scan's memory is free: give it back (glibc keeps it otherwise).
                let _ = tokio::task::spawn_blocking(super::memory::release_freed).await;
                if !processed {
                    tokio::select! {
                        _ = tokio::time::sleep(RETRY_AFTER) => {}
                        _ = shutdown.changed() => {}
                    }
                }
            }
            Ok(None) => {
                tokio::select! {
                    _ = hub.queued.notified() => {}
                    _ = tokio::time::sleep(Duration::from_secs(2)) => {}
                    _ = shutdown.changed() => {}
                }
            }
            Err(e) => {
                tracing::error!(%worker, error = %e, "the worker cannot read the queue");
                tokio::time::sleep(RETRY_AFTER).await;
            }
        }
    }
    tracing::info!(%worker, "worker stopped");
}

/// One claimed scan, its lease renewed meanwhile; false when it hit a passing problem.
async fn process_leased(hub: &Arc<Hub>, viz: &VizWorker, worker: &str, scan: ScanRow) -> bool {
    tracing::info!(scan = %scan.id, site = %scan.site, worker, attempt = scan.attempts, "scan claimed");
    if scan.attempts > MAX_ATTEMPTS {
        // Taken again after its lease expired this often: it stops its workers.
        let reason = format!(
            "given up after {} attempts (its workers stopped while processing it)",
            scan.attempts - 1
        );
        give_up(hub, worker, &scan, &reason).await;
        return true;
    }
    let renewal = lease::Renewal::start(hub, &scan.id, worker);
    let processed = process(hub, viz, worker, scan).await;
    renewal.stop().await;
    processed
}

/// The Rerun logging of `[rerun]` (`serve --rerun F` set it to a rolling file);
/// one recording id for the daemon's life, on a thread of its own.
fn start_viz(hub: &Hub) -> VizWorker {
    let options = VizOptions::from_settings(
        &hub.settings.rerun,
        &hub.dirs.data,
        hub.dirs.library.clone(),
        None,
    );
    match Viz::open_best_effort(&options) {
        Ok(viz) => {
            if viz.is_enabled() {
                tracing::info!(target = ?options.target, recording = %options.recording_id, "viz: logging every scan to Rerun");
            }
            VizWorker::start(viz)
        }
        Err(e) => {
            tracing::error!(error = %e, "viz: nothing is logged to Rerun");
            VizWorker::off()
        }
    }
}

/// One scan; false when it hit a passing problem (the worker then waits).
async fn process(hub: &Arc<Hub>, viz: &VizWorker, worker: &str, scan: ScanRow) -> bool {
    hub.emit(&scan.site, "scan_started", Some(scan.id.clone()))
        .await;
    let site = scan.site.clone();
    let state = hub
        .db(move |s| {
            let mut s = s.site(&site);
            let ids: Vec<String> = s.facilities()?.into_iter().map(|f| f.id).collect();
            Ok((s.current_layout()?, ids))
        })
        .await;
    let (base_version, previous, next_facility) = match state {
        Ok((current, ids)) => (
            current.as_ref().map(|(info, _)| info.version),
            current.map(|(_, layout)| layout),
            FacilityId::next_after(ids.iter().map(String::as_str)),
        ),
        Err(e) => return retry(hub, worker, &scan, &e.to_string()).await,
    };
    let input = ScanInput {
        path: PathBuf::from(&scan.path),
        id: Some(scan.id.clone()),
        time: Some(scan.received_at.clone()),
        regions: None,
        next_facility: Some(next_facility),
        progress: Some(progress_of(&scan.id)),
    };
    let viz_previous = previous.clone().filter(|_| viz.is_enabled());
    let worker_hub = hub.clone();
    let outcome =
        tokio::task::spawn_blocking(move || run_twin(&worker_hub, &input, previous.as_ref()))
            .await
            .unwrap_or_else(|e| Err(Failure::Passing(format!("processing task failed: {e}"))));
    match outcome {
        Ok(report) => {
            let for_viz = viz.is_enabled().then(|| report.clone());
            let committed = commit(hub, worker, &scan, base_version, report).await;
            if let Some(report) = for_viz.filter(|_| committed) {
                viz.submit(report, viz_previous);
            }
            committed
        }
        Err(Failure::BadInput(reason)) => {
            quarantine::quarantine(hub, worker, &scan, &reason).await;
            true
        }
        Err(Failure::Passing(reason)) => retry(hub, worker, &scan, &reason).await,
    }
}

enum Failure {
    /// The file is at fault: quarantine it.
    BadInput(String),
    /// The library, the disk or the store: try again later.
    Passing(String),
}

/// Opens the twin on first use, rebuilds its bank when the library changed
/// (holding the twin for writing), then processes (holding it for reading).
fn run_twin(
    hub: &Hub,
    input: &ScanInput,
    previous: Option<&Layout>,
) -> Result<ScanReport, Failure> {
    let unavailable = || Failure::Passing("the twin is unavailable (a task panicked)".into());
    // Another worker processing with the twin holds it for reading: this scan
    // uses the same bank, and a library change reaches it at the next scan
    // that starts while no other is processed (waiting for the write lock
    // would make the workers take turns).
    let mut writing = match hub.twin.try_write() {
        Ok(guard) => Some(guard),
        Err(std::sync::TryLockError::WouldBlock) => None,
        Err(std::sync::TryLockError::Poisoned(_)) => return Err(unavailable()),
    };
    let opened = writing.is_some() || hub.twin.read().map_err(|_| unavailable())?.is_some();
    if !opened {
        writing = Some(hub.twin.write().map_err(|_| unavailable())?);
    }
    if let Some(mut guard) = writing {
        let passing = |e: scan2twin_twin::Error| Failure::Passing(e.to_string());
        match guard.as_mut() {
            Some(twin) => {
                twin.refresh_library().map_err(passing)?;
            }
            None => {
                let twin =
                    Twin::open(&hub.dirs.library, hub.settings.twin_params()).map_err(passing)?;
                *guard = Some(twin);
            }
        }
    }
    let guard = hub.twin.read().map_err(|_| unavailable())?;
    let Some(twin) = guard.as_ref() else {
        return Err(Failure::Passing("the twin could not be opened".into()));
    };
    twin.process(input, previous).map_err(|e| {
        if e.is_bad_input() {
            Failure::BadInput(e.to_string())
        } else {
            Failure::Passing(e.to_string())
        }
    })
}

async fn commit(
    hub: &Arc<Hub>,
    worker: &str,
    scan: &ScanRow,
    base_version: Option<i64>,
    report: ScanReport,
) -> bool {
    let t = report.timings;
    let timings = serde_json::to_value(t).unwrap_or_default();
    let changes = report
        .diff
        .as_ref()
        .map(|d| d.changes.clone())
        .unwrap_or_default();
    let layout = report.layout.clone();
    let (id, site, me) = (scan.id.clone(), scan.site.clone(), worker.to_string());
    let hook_hub = hub.clone();
    let committed = hub
        .db(move |s| {
            s.site(&site).commit_leased_scan(
                &me,
                &id,
                &timings,
                base_version,
                NewVersion {
                    layout: &layout,
                    changes: &changes,
                    kind: "scan",
                    note: None,
                    by: None,
                },
                &|kind, change| hook_hub.webhooks_for(kind, change),
            )
        })
        .await;
    match committed {
        Ok((version, events)) => {
            hub.publish(events);
            hub.metrics.scans_processed.fetch_add(1, Ordering::Relaxed);
            hub.metrics.observe_stages(&[
                ("read", t.read_secs),
                ("segment", t.segment_secs),
                ("register", t.register_secs),
                ("diff", t.diff_secs),
                ("total", t.total_secs),
            ]);
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs());
            hub.metrics.last_scan_unix.store(now, Ordering::Relaxed);
            tracing::info!(scan = %scan.id, worker, version, "scan committed");
            println!("{}", summary::summary(scan, version, &report));
            true
        }
        Err(DbError::Store(lost @ scan2twin_store::Error::LeaseLost { .. })) => {
            tracing::error!(scan = %scan.id, worker, error = %lost, "the result is dropped: another worker took the scan");
            true
        }
        Err(e) => retry(hub, worker, scan, &e.to_string()).await,
    }
}

/// Back to the queue after a passing failure, or given up after `MAX_ATTEMPTS`.
async fn retry(hub: &Arc<Hub>, worker: &str, scan: &ScanRow, reason: &str) -> bool {
    if scan.attempts >= MAX_ATTEMPTS {
        give_up(hub, worker, scan, reason).await;
        return true;
    }
    tracing::warn!(scan = %scan.id, worker, reason, attempt = scan.attempts, "scan not processed this time; it stays queued");
    let (id, why, me) = (scan.id.clone(), reason.to_string(), worker.to_string());
    match hub.db(move |s| s.release_lease(&id, &me, Some(&why))).await {
        Ok(true) => {}
        Ok(false) => {
            tracing::error!(scan = %scan.id, worker, "could not put the scan back in the queue: another worker holds it")
        }
        Err(e) => {
            tracing::error!(scan = %scan.id, error = %e, "could not put the scan back in the queue")
        }
    }
    false
}

/// A scan that will not be processed: `failed` with `reason`, its file left in its folder.
async fn give_up(hub: &Arc<Hub>, worker: &str, scan: &ScanRow, reason: &str) {
    tracing::error!(scan = %scan.id, worker, reason, attempts = scan.attempts, "scan given up; its file stays in its folder");
    let (id, why, path, me) = (
        scan.id.clone(),
        reason.to_string(),
        scan.path.clone(),
        worker.to_string(),
    );
    match hub.db(move |s| s.fail_leased(&id, &me, &why, &path)).await {
        Ok(true) => {}
        Ok(false) => {
            return tracing::error!(scan = %scan.id, worker, "could not mark the given-up scan failed: another worker holds it")
        }
        Err(e) => {
            tracing::error!(scan = %scan.id, error = %e, "could not mark the given-up scan failed")
        }
    }
    hub.metrics.scans_failed.fetch_add(1, Ordering::Relaxed);
    hub.emit(&scan.site, "scan_failed", Some(scan.id.clone()))
        .await;
}
