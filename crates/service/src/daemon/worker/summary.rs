//! The line the daemon prints for each processed scan (its facilities by
//! status, its changes, its time), then one line per change.

use scan2twin_geom::layout::Status;
use scan2twin_store::ScanRow;
use scan2twin_twin::ScanReport;

/// One line per processed scan, then one per change.
pub(super) fn summary(scan: &ScanRow, version: i64, report: &ScanReport) -> String {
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
