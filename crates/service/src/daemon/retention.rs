//! Retention (`[retention] keep_scans`, `keep_days`): the scan files the
//! limits no longer keep are removed — the scan's folder `scans/S-…/` and its
//! Rerun recording `rerun/S-….rrd` — while its row, the layout versions, their
//! placements, the changes, the events and the audit trail stay (they are
//! small, and the history is the product). Each removal is an audit entry
//! (`scan_files_pruned`, with the bytes freed).
//!
//! A scan's files are kept while either limit keeps them; the scan the
//! current layout was made from (an edit's re-fit and the exports' floor read
//! it) and scans not yet processed are always kept. Retention looks at
//! start-up, after every processed scan and every `check_every_secs`. A
//! daemon removes files from its own data folder; daemons on one store that
//! share a data folder take turns (a job lease on the site and the folder,
//! `retention /srv/…`, `leader`), so a removal is made and audited once.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use tokio::sync::{broadcast, watch};

use crate::config::RetentionSettings;
use crate::state::Hub;
use scan2twin_store::{ScanRow, ScanStatus, StoredEvent};

/// Seconds in a day, for `keep_days`.
const SECS_PER_DAY: f64 = 86_400.0;

/// Looks now, then after every processed scan and every `check_every_secs`,
/// until `shutdown` turns true. Without limits it does nothing.
pub async fn run(hub: Arc<Hub>, mut shutdown: watch::Receiver<bool>) {
    let limits = hub.settings.retention.clone();
    if !limits.enabled() {
        return;
    }
    tracing::info!(
        keep_scans = limits.keep_scans,
        keep_days = limits.keep_days,
        "retention: scan files beyond the limits are removed"
    );
    let mut events = hub.events.subscribe();
    let every = Duration::from_secs_f64(limits.check_every_secs.max(1.0));
    loop {
        pass(&hub, &limits).await;
        tokio::select! {
            _ = shutdown.changed() => break,
            _ = tokio::time::sleep(every) => {}
            _ = next_scan_done(&mut events) => {}
        }
    }
}

/// Returns when a scan was processed (or events were missed: look anyway).
async fn next_scan_done(events: &mut broadcast::Receiver<StoredEvent>) {
    loop {
        match events.recv().await {
            Ok(e) if e.kind == "scan_done" => return,
            Ok(_) => {}
            Err(broadcast::error::RecvError::Lagged(_)) => return,
            Err(broadcast::error::RecvError::Closed) => std::future::pending::<()>().await,
        }
    }
}

/// One look at every site: which scans' files the limits no longer keep, and
/// their removal — each site's under a job lease on the site and this data
/// folder (`leader`), so of several daemons sharing one folder one looks at a
/// time, while daemons with folders of their own each clean their own.
async fn pass(hub: &Arc<Hub>, limits: &RetentionSettings) {
    let folder = std::path::absolute(&hub.dirs.data).unwrap_or_else(|_| hub.dirs.data.clone());
    let job = format!("retention {}", folder.display());
    for site in hub.sites.iter() {
        let id = site.id();
        super::leader::run_alone(hub, &job, id, pass_site(hub, id, limits)).await;
    }
}

/// One site's look: the limits count that site's scans, and its current
/// layout's scan always stays.
async fn pass_site(hub: &Arc<Hub>, site: &str, limits: &RetentionSettings) {
    let id = site.to_string();
    let listed = hub
        .db(move |s| {
            let mut s = s.site(&id);
            let current = s.current_layout()?.and_then(|(_, l)| l.scan.id);
            Ok((s.scans()?, current))
        })
        .await;
    let (scans, current) = match listed {
        Ok(found) => found,
        Err(e) => {
            tracing::warn!(error = %e, "retention: the scans could not be listed; no file removed");
            return;
        }
    };
    let cutoff = cutoff(limits.keep_days, time::OffsetDateTime::now_utc());
    let places = Places::of(hub);
    for id in beyond_limits(&scans, current.as_deref(), limits, cutoff.as_deref()) {
        let (places, scan) = (places.clone(), id.clone());
        let removed = tokio::task::spawn_blocking(move || places.remove(&scan)).await;
        match removed {
            Ok(Ok(Some(freed))) => {
                tracing::info!(scan = %id, bytes = freed.bytes, files = freed.files, "retention: scan files removed");
                let detail = serde_json::json!({"bytes": freed.bytes, "files": freed.files});
                hub.audit(site, None, "scan_files_pruned", id, detail).await;
            }
            Ok(Ok(None)) => {}
            Ok(Err(e)) => {
                tracing::warn!(scan = %id, error = %e, "retention: scan files not removed")
            }
            Err(e) => tracing::error!(scan = %id, error = %e, "retention: the removal task failed"),
        }
    }
}

/// The store's time text (`received_at`'s form) `keep_days` before `now`; `None` without an age limit.
fn cutoff(keep_days: f64, now: time::OffsetDateTime) -> Option<String> {
    (keep_days > 0.0).then(|| {
        let age = time::Duration::seconds_f64(keep_days * SECS_PER_DAY);
        scan2twin_store::format_time(now - age)
    })
}

/// The scans (ids, oldest first) whose files neither limit keeps. `cutoff`:
/// scans received at or after it are young enough to keep.
fn beyond_limits(
    scans: &[ScanRow],
    current: Option<&str>,
    limits: &RetentionSettings,
    cutoff: Option<&str>,
) -> Vec<String> {
    if !limits.enabled() {
        return Vec::new();
    }
    let mut finished: Vec<&ScanRow> = scans
        .iter()
        .filter(|s| matches!(s.status, ScanStatus::Done | ScanStatus::Failed))
        .collect();
    finished.sort_by_key(|s| std::cmp::Reverse(s.seq));
    let mut newest_kept = 0u64;
    let mut out = Vec::new();
    for scan in finished {
        let by_count = scan.status == ScanStatus::Done && newest_kept < limits.keep_scans;
        if by_count {
            newest_kept += 1;
        }
        let by_age = cutoff.is_some_and(|c| scan.received_at.as_str() >= c);
        if !(by_count || by_age || current == Some(scan.id.as_str())) {
            out.push(scan.id.clone());
        }
    }
    out.reverse();
    out
}

/// What one removal freed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Freed {
    files: u64,
    bytes: u64,
}

/// Where a scan's files are: its folder under `scans/`, its recordings under
/// each Rerun folder (the default `rerun/` and `[rerun] path` of a `file` sink).
#[derive(Debug, Clone)]
struct Places {
    scans: PathBuf,
    rerun: Vec<PathBuf>,
}

impl Places {
    fn of(hub: &Hub) -> Places {
        let mut rerun = vec![hub.dirs.data.join("rerun")];
        if hub.settings.rerun.sink == crate::config::RerunSink::File {
            if let Some(dir) = &hub.settings.rerun.path {
                rerun.push(dir.clone());
            }
        }
        Places {
            scans: hub.dirs.scans.clone(),
            rerun,
        }
    }

    /// Removes the scan's folder and recordings; `None` when none was left.
    fn remove(&self, scan: &str) -> std::io::Result<Option<Freed>> {
        let mut freed = Freed { files: 0, bytes: 0 };
        let mut found = false;
        let folder = self.scans.join(scan);
        if folder.is_dir() {
            found = true;
            count(&folder, &mut freed)?;
            std::fs::remove_dir_all(&folder).map_err(|e| named(&folder, e))?;
        }
        for dir in &self.rerun {
            let file = dir.join(format!("{scan}.rrd"));
            if let Ok(meta) = std::fs::metadata(&file) {
                found = true;
                std::fs::remove_file(&file).map_err(|e| named(&file, e))?;
                freed.files += 1;
                freed.bytes += meta.len();
            }
        }
        Ok(found.then_some(freed))
    }
}

/// Adds up the files under `dir` (recursively).
fn count(dir: &Path, freed: &mut Freed) -> std::io::Result<()> {
    for entry in std::fs::read_dir(dir).map_err(|e| named(dir, e))? {
        let entry = entry.map_err(|e| named(dir, e))?;
        let meta = entry.metadata().map_err(|e| named(&entry.path(), e))?;
        if meta.is_dir() {
            count(&entry.path(), freed)?;
        } else {
            freed.files += 1;
            freed.bytes += meta.len();
        }
    }
    Ok(())
}

fn named(path: &Path, e: std::io::Error) -> std::io::Error {
    std::io::Error::new(e.kind(), format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(seq: i64, status: ScanStatus, received_at: &str) -> ScanRow {
        ScanRow {
            id: format!("S-{seq:06}"),
            site: "default".into(),
            seq,
            file_name: "hall.ply".into(),
            source: "inbox".into(),
            path: format!("/var/scans/S-{seq:06}/hall.ply"),
            bytes: 10,
            sha256: None,
            points: None,
            status,
            attempts: 0,
            error: None,
            received_at: received_at.into(),
            started_at: None,
            finished_at: None,
            timings: None,
            version: None,
            worker: None,
            progress: None,
        }
    }

    fn limits(keep_scans: u64, keep_days: f64) -> RetentionSettings {
        RetentionSettings {
            keep_scans,
            keep_days,
            ..Default::default()
        }
    }

    fn scans() -> Vec<ScanRow> {
        vec![
            row(1, ScanStatus::Done, "2026-01-01T00:00:00.000Z"),
            row(2, ScanStatus::Failed, "2026-01-02T00:00:00.000Z"),
            row(3, ScanStatus::Done, "2026-01-03T00:00:00.000Z"),
            row(4, ScanStatus::Done, "2026-01-04T00:00:00.000Z"),
            row(5, ScanStatus::Queued, "2026-01-05T00:00:00.000Z"),
        ]
    }

    #[test]
    fn without_limits_nothing_goes() {
        assert!(beyond_limits(&scans(), None, &limits(0, 0.0), None).is_empty());
    }

    #[test]
    fn the_newest_processed_scans_stay_and_so_does_the_current_layouts() {
        let gone = beyond_limits(&scans(), Some("S-000001"), &limits(1, 0.0), None);
        // S-4 is the newest done one, S-1 the current layout's, S-5 is queued.
        assert_eq!(gone, ["S-000002", "S-000003"]);
        let gone = beyond_limits(&scans(), Some("S-000004"), &limits(2, 0.0), None);
        assert_eq!(
            gone,
            ["S-000001", "S-000002"],
            "a failed scan is not counted"
        );
    }

    #[test]
    fn a_scan_stays_while_either_limit_keeps_it() {
        let now = time::OffsetDateTime::parse(
            "2026-01-04T12:00:00Z",
            &time::format_description::well_known::Rfc3339,
        )
        .unwrap();
        let cut = cutoff(2.0, now).unwrap();
        assert_eq!(cut, "2026-01-02T12:00:00.000Z");
        let gone = beyond_limits(&scans(), Some("S-000004"), &limits(0, 2.0), Some(&cut));
        assert_eq!(gone, ["S-000001", "S-000002"]);
        let gone = beyond_limits(&scans(), Some("S-000004"), &limits(3, 2.0), Some(&cut));
        assert_eq!(gone, ["S-000002"], "S-1 is among the 3 newest done");
        assert_eq!(cutoff(0.0, now), None);
    }

    #[test]
    fn removal_takes_the_folder_and_the_recordings_once() {
        let dir = tempfile::tempdir().unwrap();
        let places = Places {
            scans: dir.path().join("scans"),
            rerun: vec![dir.path().join("rerun"), dir.path().join("elsewhere")],
        };
        std::fs::create_dir_all(places.scans.join("S-000001")).unwrap();
        std::fs::write(places.scans.join("S-000001/hall.ply"), [0u8; 100]).unwrap();
        std::fs::create_dir_all(&places.rerun[0]).unwrap();
        std::fs::write(places.rerun[0].join("S-000001.rrd"), [0u8; 20]).unwrap();
        std::fs::write(places.rerun[0].join("S-000002.rrd"), [0u8; 5]).unwrap();
        let freed = places.remove("S-000001").unwrap();
        assert_eq!(
            freed,
            Some(Freed {
                files: 2,
                bytes: 120
            })
        );
        assert!(!places.scans.join("S-000001").exists());
        assert!(
            places.rerun[0].join("S-000002.rrd").exists(),
            "another scan's recording stays"
        );
        assert_eq!(
            places.remove("S-000001").unwrap(),
            None,
            "nothing left the second time"
        );
    }
}
