//! The worker: one scan at a time, in arrival order, each building on the
//! layout the previous scan of its site left (every site's scans share the
//! worker; a site's twin never sees another site's layout or facilities). Geometry runs on a blocking thread, so the API
//! stays responsive; the result is committed in one store transaction.
//!
//! The scan is processed against the version current when it started; people
//! may edit the layout meanwhile (the worker holds the twin only for reading
//! while it processes, and the store not at all), and the commit carries their
//! edits onto the scan's result ([`scan2twin_store::rebase`]).
//!
//! A scan the twin cannot read (bad format, no points) is quarantined with a
//! reason and marked `failed`; a passing problem (no library yet, a disk error)
//! puts it back in the queue and the worker waits before trying again.

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use tokio::sync::watch;

use crate::state::dirs::move_file;
use crate::state::progress::progress_of;
use crate::state::Hub;
use scan2twin_geom::layout::{FacilityId, Layout, Status};
use scan2twin_store::{NewVersion, ScanRow};
use scan2twin_twin::{ScanInput, ScanReport, Twin};
use scan2twin_viz::{Viz, VizOptions, VizWorker};

/// How long the worker waits after a passing failure before the next try.
const RETRY_AFTER: Duration = Duration::from_secs(5);
/// A scan whose processing failed for passing reasons this often is given up.
const MAX_ATTEMPTS: i64 = 5;

/// Processes queued scans until `shutdown` turns true; the scan in progress is finished first.
pub async fn run(hub: Arc<Hub>, mut shutdown: watch::Receiver<bool>) {
    let viz = start_viz(&hub);
    loop {
        if *shutdown.borrow() {
            break;
        }
        match hub.db(|s| s.claim_any()).await {
            Ok(Some(scan)) => {
                let processed = process(&hub, &viz, scan).await;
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
                tracing::error!(error = %e, "the worker cannot read the queue");
                tokio::time::sleep(RETRY_AFTER).await;
            }
        }
    }
    let _ = tokio::task::spawn_blocking(move || viz.stop()).await;
    tracing::info!("worker stopped");
}

/// The Rerun logging of `[rerun]` (`serve --rerun F` set it to a rolling file);
/// one recording id for the daemon's life, on a thread of its own.
fn start_viz(hub: &Hub) -> VizWorker {
    let options = VizOptions::from_settings(
        &hub.settings.rerun,
        &hub.dirs.data,
        hub.dirs.library_db.clone(),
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
async fn process(hub: &Arc<Hub>, viz: &VizWorker, scan: ScanRow) -> bool {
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
        Err(e) => return retry(hub, &scan, &e.to_string()).await,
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
            let committed = commit(hub, &scan, base_version, report).await;
            if let Some(report) = for_viz.filter(|_| committed) {
                viz.submit(report, viz_previous);
            }
            committed
        }
        Err(Failure::BadInput(reason)) => {
            quarantine(hub, &scan, &reason).await;
            true
        }
        Err(Failure::Passing(reason)) => retry(hub, &scan, &reason).await,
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
    {
        let mut guard = hub.twin.write().map_err(|_| unavailable())?;
        let passing = |e: scan2twin_twin::Error| Failure::Passing(e.to_string());
        match guard.as_mut() {
            Some(twin) => {
                twin.refresh_library().map_err(passing)?;
            }
            None => {
                let twin = Twin::open(&hub.dirs.library_db, hub.settings.twin_params())
                    .map_err(passing)?;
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
    let (id, site) = (scan.id.clone(), scan.site.clone());
    let hook_hub = hub.clone();
    let committed = hub
        .db(move |s| {
            s.site(&site).commit_scan(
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
            println!("{}", summary(scan, version, &report));
            true
        }
        Err(e) => retry(hub, scan, &e.to_string()).await,
    }
}

/// One line per processed scan, then one per change.
fn summary(scan: &ScanRow, version: i64, report: &ScanReport) -> String {
    let count = |s: Status| {
        report
            .layout
            .placements
            .iter()
            .filter(|p| p.status == s)
            .count()
    };
    let changes = report.diff.as_ref().map_or(&[][..], |d| &d.changes[..]);
    let pending = match count(Status::Pending) {
        0 => String::new(),
        n => format!(" and {n} pending (seen once)"),
    };
    let mut line = format!(
        "{} {}: layout v{version}, {} facilities ({} placed, {} uncertain, {} dummy, {} not observed){pending}, {} changes, {:.1} s",
        scan.id,
        scan.file_name,
        report.layout.placements.len() - count(Status::Pending),
        count(Status::Placed),
        count(Status::Uncertain),
        count(Status::Dummy),
        count(Status::NotObserved),
        changes.len(),
        report.timings.total_secs
    );
    for c in changes {
        let kind = serde_json::to_value(c.kind)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        line.push_str(&format!("\n  {kind} {} {}", c.facility, c.model));
        if let (Some(t), Some(r)) = (c.translation_m, c.rotation_deg) {
            line.push_str(&format!(" by {t:.2} m, {r:.1}°"));
        }
    }
    line
}

/// Moves an unreadable scan to the quarantine with `NAME.reason.txt` beside it.
async fn quarantine(hub: &Arc<Hub>, scan: &ScanRow, reason: &str) {
    let from = PathBuf::from(&scan.path);
    let name = format!("{}-{}", scan.id, scan.file_name);
    let to = hub.dirs.quarantine.join(&name);
    let reason_file = hub.dirs.quarantine.join(format!("{name}.reason.txt"));
    let text = format!(
        "scan {} ({}) was not processed:\n{reason}\n",
        scan.id, scan.file_name
    );
    let kept_at = match move_quarantined(&from, &to, &reason_file, &text) {
        Ok(()) => to.display().to_string(),
        Err(e) => {
            tracing::error!(scan = %scan.id, error = %e, "could not quarantine the file; it stays where it is");
            scan.path.clone()
        }
    };
    tracing::warn!(scan = %scan.id, file = %scan.file_name, reason, quarantine = %kept_at, "scan quarantined");
    println!("{} {}: quarantined — {reason}", scan.id, scan.file_name);
    let (id, reason, kept) = (scan.id.clone(), reason.to_string(), kept_at);
    if let Err(e) = hub.db(move |s| s.fail_scan(&id, &reason, &kept)).await {
        tracing::error!(scan = %scan.id, error = %e, "could not mark the scan failed");
    }
    hub.metrics.scans_failed.fetch_add(1, Ordering::Relaxed);
    hub.emit(&scan.site, "scan_failed", Some(scan.id.clone()))
        .await;
    if let Some(dir) = from.parent() {
        let _ = std::fs::remove_dir(dir); // the scan's own folder, now empty
    }
}

fn move_quarantined(from: &Path, to: &Path, reason_file: &Path, text: &str) -> std::io::Result<()> {
    std::fs::write(reason_file, text)?;
    if from.exists() {
        move_file(from, to)?;
    }
    Ok(())
}

/// Back to the queue after a passing failure, or given up after `MAX_ATTEMPTS`.
async fn retry(hub: &Arc<Hub>, scan: &ScanRow, reason: &str) -> bool {
    let (id, why, path) = (scan.id.clone(), reason.to_string(), scan.path.clone());
    if scan.attempts >= MAX_ATTEMPTS {
        tracing::error!(scan = %scan.id, reason, attempts = scan.attempts, "scan given up; its file stays in its folder");
        if let Err(e) = hub.db(move |s| s.fail_scan(&id, &why, &path)).await {
            tracing::error!(scan = %scan.id, error = %e, "could not mark the given-up scan failed");
        }
        hub.metrics.scans_failed.fetch_add(1, Ordering::Relaxed);
        hub.emit(&scan.site, "scan_failed", Some(scan.id.clone()))
            .await;
        return true;
    }
    tracing::warn!(scan = %scan.id, reason, attempt = scan.attempts, "scan not processed this time; it stays queued");
    if let Err(e) = hub.db(move |s| s.retry_scan(&id, &why)).await {
        tracing::error!(scan = %scan.id, error = %e, "could not put the scan back in the queue");
    }
    false
}
