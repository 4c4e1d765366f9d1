//! In-process counters and stage-duration histograms for `GET /metrics` (and
//! its old path `/api/v1/metrics`), with `scan2twin_build_info`, the
//! `process_*` figures ([`super::process`]), HTTP requests
//! ([`super::http_metrics`]) and the sampled disk and store sizes. Figures the
//! store already holds (scans by status, facilities, deliveries) are read from
//! it when the metrics are rendered.

use std::fmt::Write as _;
use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};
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
#[derive(Debug)]
pub struct Metrics {
    pub scans_processed: AtomicU64,
    pub scans_failed: AtomicU64,
    pub webhook_deliveries: AtomicU64,
    pub webhook_failures: AtomicU64,
    /// Unix seconds of the last processed scan (0: none yet).
    pub last_scan_unix: AtomicU64,
    stages: Mutex<Vec<(&'static str, Histogram)>>,
    /// Requests by route and status, and their latencies.
    pub http: super::http_metrics::HttpMetrics,
    /// Bytes free where the data folder is, as last sampled (-1: not yet).
    pub disk_free_bytes: AtomicI64,
    /// The twin database's size, as last sampled (-1: not yet).
    pub store_bytes: AtomicI64,
    /// Unix seconds the oldest waiting scan arrived, as last sampled (0: none waits, -1: not yet).
    pub queue_oldest_unix: AtomicI64,
}

impl Default for Metrics {
    fn default() -> Self {
        Metrics {
            scans_processed: AtomicU64::new(0),
            scans_failed: AtomicU64::new(0),
            webhook_deliveries: AtomicU64::new(0),
            webhook_failures: AtomicU64::new(0),
            last_scan_unix: AtomicU64::new(0),
            stages: Mutex::default(),
            http: Default::default(),
            disk_free_bytes: AtomicI64::new(-1),
            store_bytes: AtomicI64::new(-1),
            queue_oldest_unix: AtomicI64::new(-1),
        }
    }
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
        let _ = writeln!(
            out,
            "# HELP scan2twin_build_info The running scan2twin's version.\n# TYPE scan2twin_build_info gauge\nscan2twin_build_info{{version=\"{}\"}} 1",
            env!("CARGO_PKG_VERSION")
        );
        super::process::render(&mut out);
        self.http.render(&mut out);
        self.render_sizes(&mut out);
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

    /// The sampled disk and store sizes (left out until sampled).
    fn render_sizes(&self, out: &mut String) {
        for (name, help, value) in [
            (
                "scan2twin_disk_free_bytes",
                "Bytes free where the data folder is.",
                &self.disk_free_bytes,
            ),
            (
                "scan2twin_store_bytes",
                "Size of the twin database.",
                &self.store_bytes,
            ),
        ] {
            let v = value.load(Ordering::Relaxed);
            if v >= 0 {
                let _ = writeln!(out, "# HELP {name} {help}\n# TYPE {name} gauge\n{name} {v}");
            }
        }
        let oldest = self.queue_oldest_unix.load(Ordering::Relaxed);
        if oldest >= 0 {
            let now = time::OffsetDateTime::now_utc().unix_timestamp();
            let age = if oldest == 0 {
                0
            } else {
                (now - oldest).max(0)
            };
            let name = "scan2twin_queue_oldest_age_seconds";
            let _ = writeln!(out, "# HELP {name} How long the oldest scan not yet processed has waited (0: none waits).\n# TYPE {name} gauge\n{name} {age}");
        }
    }
}
