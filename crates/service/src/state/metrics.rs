//! In-process counters and stage-duration histograms for `GET /api/v1/metrics`.
//! Figures the store already holds (scans by status, facilities, deliveries)
//! are read from it when the metrics are rendered.

use std::fmt::Write as _;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// Upper bounds of the duration buckets, seconds.
const BUCKETS_SECS: [f64; 10] = [0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 120.0];

/// One histogram: counts per bucket (cumulative when rendered), sum and count.
#[derive(Debug, Default, Clone)]
struct Histogram {
    counts: [u64; BUCKETS_SECS.len()],
    sum: f64,
    count: u64,
}

impl Histogram {
    fn observe(&mut self, secs: f64) {
        if let Some(k) = BUCKETS_SECS.iter().position(|b| secs <= *b) {
            self.counts[k] += 1;
        }
        self.sum += secs;
        self.count += 1;
    }
}

/// Counters since the daemon started.
#[derive(Debug, Default)]
pub struct Metrics {
    pub scans_processed: AtomicU64,
    pub scans_failed: AtomicU64,
    pub webhook_deliveries: AtomicU64,
    pub webhook_failures: AtomicU64,
    /// Unix seconds of the last processed scan (0: none yet).
    pub last_scan_unix: AtomicU64,
    stages: Mutex<Vec<(&'static str, Histogram)>>,
}

impl Metrics {
    /// Records one scan's stage durations.
    pub fn observe_stages(&self, stages: &[(&'static str, f64)]) {
        let Ok(mut h) = self.stages.lock() else {
            return;
        };
        for (stage, secs) in stages {
            match h.iter_mut().find(|(s, _)| s == stage) {
                Some((_, hist)) => hist.observe(*secs),
                None => {
                    let mut hist = Histogram::default();
                    hist.observe(*secs);
                    h.push((stage, hist));
                }
            }
        }
    }

    /// The Prometheus text of the counters and histograms; `extra` are gauges
    /// read from the store (`name{labels} value` lines with their HELP/TYPE).
    pub fn render(&self, extra: &str) -> String {
        let mut out = String::new();
        let counter = |out: &mut String, name: &str, help: &str, v: &AtomicU64| {
            let _ = writeln!(
                out,
                "# HELP {name} {help}\n# TYPE {name} counter\n{name} {}",
                v.load(Ordering::Relaxed)
            );
        };
        counter(
            &mut out,
            "scan2twin_scans_processed_total",
            "Scans processed since start.",
            &self.scans_processed,
        );
        counter(
            &mut out,
            "scan2twin_scans_failed_total",
            "Scans failed (quarantined or given up) since start.",
            &self.scans_failed,
        );
        counter(
            &mut out,
            "scan2twin_webhook_deliveries_total",
            "Webhook deliveries that succeeded since start.",
            &self.webhook_deliveries,
        );
        counter(
            &mut out,
            "scan2twin_webhook_failures_total",
            "Webhook delivery attempts that failed since start.",
            &self.webhook_failures,
        );
        let _ = writeln!(
            out,
            "# HELP scan2twin_last_scan_timestamp_seconds When the last scan was processed.\n# TYPE scan2twin_last_scan_timestamp_seconds gauge\nscan2twin_last_scan_timestamp_seconds {}",
            self.last_scan_unix.load(Ordering::Relaxed)
        );
        let _ = writeln!(out, "# HELP scan2twin_stage_duration_seconds Time per processing stage.\n# TYPE scan2twin_stage_duration_seconds histogram");
        if let Ok(h) = self.stages.lock() {
            let mut stages: Vec<_> = h.iter().collect();
            stages.sort_by_key(|(s, _)| *s);
            for (stage, hist) in stages {
                let mut cumulative = 0;
                for (bound, count) in BUCKETS_SECS.iter().zip(hist.counts) {
                    cumulative += count;
                    let _ = writeln!(out, "scan2twin_stage_duration_seconds_bucket{{stage=\"{stage}\",le=\"{bound}\"}} {cumulative}");
                }
                let _ = writeln!(
                    out,
                    "scan2twin_stage_duration_seconds_bucket{{stage=\"{stage}\",le=\"+Inf\"}} {}",
                    hist.count
                );
                let _ = writeln!(
                    out,
                    "scan2twin_stage_duration_seconds_sum{{stage=\"{stage}\"}} {}",
                    hist.sum
                );
                let _ = writeln!(
                    out,
                    "scan2twin_stage_duration_seconds_count{{stage=\"{stage}\"}} {}",
                    hist.count
                );
            }
        }
        out.push_str(extra);
        out
    }
}
