//! HTTP request metrics: requests by route (the route's template, so the
//! label set stays small), method and status, and a latency histogram per
//! route — what `api::metrics_http`'s middleware records and `/metrics` shows.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::Mutex;

/// Upper bounds of the latency buckets, seconds.
const LATENCY_BUCKETS_SECS: [f64; 12] = [
    0.001, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0,
];

/// One route's latencies: counts per bucket, sum, count.
#[derive(Debug, Default, Clone)]
struct Latency {
    counts: [u64; LATENCY_BUCKETS_SECS.len()],
    sum_secs: f64,
    count: u64,
}

/// Requests since the daemon started.
#[derive(Debug, Default)]
pub struct HttpMetrics {
    /// (route, method, status) → requests.
    requests: Mutex<BTreeMap<(String, String, u16), u64>>,
    /// route → latencies.
    latency: Mutex<BTreeMap<String, Latency>>,
}

impl HttpMetrics {
    /// Records one answered request.
    pub fn observe(&self, route: &str, method: &str, status: u16, secs: f64) {
        if let Ok(mut r) = self.requests.lock() {
            *r.entry((route.to_string(), method.to_string(), status))
                .or_default() += 1;
        }
        if let Ok(mut l) = self.latency.lock() {
            let h = l.entry(route.to_string()).or_default();
            if let Some(k) = LATENCY_BUCKETS_SECS.iter().position(|b| secs <= *b) {
                h.counts[k] += 1;
            }
            h.sum_secs += secs;
            h.count += 1;
        }
    }

    /// `scan2twin_http_requests_total` and `scan2twin_http_request_duration_seconds`.
    pub fn render(&self, out: &mut String) {
        let _ = writeln!(out, "# HELP scan2twin_http_requests_total HTTP requests answered, by route, method and status.\n# TYPE scan2twin_http_requests_total counter");
        if let Ok(r) = self.requests.lock() {
            for ((route, method, status), n) in r.iter() {
                let _ = writeln!(
                    out,
                    "scan2twin_http_requests_total{{route=\"{}\",method=\"{method}\",status=\"{status}\"}} {n}",
                    escape(route)
                );
            }
        }
        let name = "scan2twin_http_request_duration_seconds";
        let _ = writeln!(
            out,
            "# HELP {name} Time to answer an HTTP request, by route.\n# TYPE {name} histogram"
        );
        let Ok(l) = self.latency.lock() else {
            return;
        };
        for (route, h) in l.iter() {
            let route = escape(route);
            let mut cumulative = 0;
            for (bound, count) in LATENCY_BUCKETS_SECS.iter().zip(h.counts) {
                cumulative += count;
                let _ = writeln!(
                    out,
                    "{name}_bucket{{route=\"{route}\",le=\"{bound}\"}} {cumulative}"
                );
            }
            let _ = writeln!(
                out,
                "{name}_bucket{{route=\"{route}\",le=\"+Inf\"}} {}",
                h.count
            );
            let _ = writeln!(out, "{name}_sum{{route=\"{route}\"}} {}", h.sum_secs);
            let _ = writeln!(out, "{name}_count{{route=\"{route}\"}} {}", h.count);
        }
    }
}

/// A label value as the text format wants it (backslash, quote, newline escaped).
fn escape(value: &str) -> String {
    value
        .replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_are_counted_by_route_and_status_with_cumulative_buckets() {
        let m = HttpMetrics::default();
        m.observe("/api/v1/scans/{id}", "GET", 200, 0.002);
        m.observe("/api/v1/scans/{id}", "GET", 404, 0.3);
        m.observe("/api/v1/scans/{id}", "GET", 200, 20.0);
        let mut out = String::new();
        m.render(&mut out);
        assert!(out.contains("scan2twin_http_requests_total{route=\"/api/v1/scans/{id}\",method=\"GET\",status=\"200\"} 2\n"), "{out}");
        assert!(out.contains("le=\"0.005\"} 1\n"), "{out}");
        assert!(out.contains("le=\"0.5\"} 2\n"), "{out}");
        assert!(out.contains("le=\"10\"} 2\n"), "{out}");
        assert!(out.contains("le=\"+Inf\"} 3\n"), "{out}");
        assert_eq!(escape("a\"b\\"), "a\\\"b\\\\");
    }
}
