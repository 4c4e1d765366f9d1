//! A scan the twin cannot read: its file moves to the quarantine with a
//! `NAME.reason.txt` beside it, and its row becomes `failed` (while the worker
//! still holds its lease).

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::Arc;

use crate::state::dirs::move_file;
use crate::state::Hub;
use scan2twin_store::ScanRow;

/// Moves an unreadable scan to the quarantine with `NAME.reason.txt` beside it.
pub(super) async fn quarantine(hub: &Arc<Hub>, worker: &str, scan: &ScanRow, reason: &str) {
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
    let me = worker.to_string();
    match hub
        .db(move |s| s.fail_leased(&id, &me, &reason, &kept))
        .await
    {
        Ok(true) => {}
        Ok(false) => {
            tracing::error!(scan = %scan.id, worker, "could not mark the scan failed: another worker holds it")
        }
        Err(e) => tracing::error!(scan = %scan.id, error = %e, "could not mark the scan failed"),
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
