//! Issue 33, metrics as Prometheus users expect: the real daemon's `/metrics`
//! (and its old path `/api/v1/metrics`) parsed strictly as the text format
//! 0.0.4 — names, labels, escapes, values, one TYPE and HELP per family before
//! its samples, families not interleaved, no duplicate series, histograms with
//! cumulative buckets ending in `+Inf` = `_count` — and holding the build
//! info, the `process_*` figures, HTTP requests by route and status with a
//! latency histogram, the free disk and the store's size.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

use common::daemon::{client, Daemon};

/// One sample: name, labels, value.
#[derive(Debug, Clone)]
struct Sample {
    name: String,
    labels: BTreeMap<String, String>,
    value: f64,
}

/// A parsed exposition: family → type, and every sample in order.
#[derive(Debug, Default)]
struct Exposition {
    types: BTreeMap<String, String>,
    samples: Vec<Sample>,
}

fn is_name(s: &str, colon: bool) -> bool {
    let mut chars = s.chars();
    let first = chars.next();
    first.is_some_and(|c| c.is_ascii_alphabetic() || c == '_' || (colon && c == ':'))
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_' || (colon && c == ':'))
}

/// `{a="x",b="y"}` (after the name) → labels and the rest of the line.
fn labels(text: &str, line: &str) -> (BTreeMap<String, String>, String) {
    let mut out = BTreeMap::new();
    let Some(mut rest) = text.strip_prefix('{') else {
        return (out, text.to_string());
    };
    loop {
        if let Some(after) = rest.strip_prefix('}') {
            return (out, after.to_string());
        }
        let (name, after) = rest
            .split_once("=\"")
            .unwrap_or_else(|| panic!("bad label in {line:?}"));
        assert!(is_name(name, false), "label name {name:?} in {line:?}");
        let mut value = String::new();
        let mut chars = after.char_indices();
        let end = loop {
            let (i, c) = chars
                .next()
                .unwrap_or_else(|| panic!("unterminated label value in {line:?}"));
            match c {
                '"' => break i,
                '\\' => match chars.next().map(|(_, c)| c) {
                    Some('\\') => value.push('\\'),
                    Some('"') => value.push('"'),
                    Some('n') => value.push('\n'),
                    other => panic!("bad escape {other:?} in {line:?}"),
                },
                '\n' => panic!("raw newline in a label value: {line:?}"),
                c => value.push(c),
            }
        };
        assert!(
            out.insert(name.to_string(), value).is_none(),
            "label {name} twice in {line:?}"
        );
        rest = &after[end + 1..];
        rest = rest.strip_prefix(',').unwrap_or(rest);
    }
}

fn value(text: &str, line: &str) -> f64 {
    match text {
        "+Inf" => f64::INFINITY,
        "-Inf" => f64::NEG_INFINITY,
        "NaN" => f64::NAN,
        t => t
            .parse()
            .unwrap_or_else(|_| panic!("bad value {t:?} in {line:?}")),
    }
}

/// The family a sample belongs to (a histogram's `_bucket`, `_sum`, `_count`).
fn family(name: &str, types: &BTreeMap<String, String>) -> String {
    for suffix in ["_bucket", "_sum", "_count"] {
        if let Some(base) = name.strip_suffix(suffix) {
            if types
                .get(base)
                .is_some_and(|t| t == "histogram" || t == "summary")
            {
                return base.to_string();
            }
        }
    }
    name.to_string()
}

fn parse(text: &str) -> Exposition {
    assert!(text.ends_with('\n'), "the text ends without a newline");
    let mut e = Exposition::default();
    let mut helps = BTreeSet::new();
    let (mut done, mut current): (BTreeSet<String>, Option<String>) = (BTreeSet::new(), None);
    let mut series = BTreeSet::new();
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("# ") {
            let mut parts = rest.splitn(3, ' ');
            let (kind, name) = (parts.next().unwrap(), parts.next().unwrap_or(""));
            assert!(is_name(name, true), "{line:?}");
            assert!(
                !done.contains(name),
                "{name}: HELP/TYPE after its samples ended: {line:?}"
            );
            match kind {
                "HELP" => assert!(helps.insert(name.to_string()), "two HELP lines for {name}"),
                "TYPE" => {
                    let t = parts.next().unwrap_or("");
                    assert!(
                        ["counter", "gauge", "histogram", "summary", "untyped"].contains(&t),
                        "{line:?}"
                    );
                    assert!(
                        !e.samples.iter().any(|s| family(&s.name, &e.types) == name),
                        "TYPE after samples: {line:?}"
                    );
                    assert!(
                        e.types.insert(name.to_string(), t.to_string()).is_none(),
                        "two TYPE lines for {name}"
                    );
                }
                _ => {}
            }
            continue;
        }
        assert!(!line.is_empty(), "an empty line");
        let end = line
            .find(['{', ' '])
            .unwrap_or_else(|| panic!("no value: {line:?}"));
        let name = &line[..end];
        assert!(is_name(name, true), "metric name {name:?}");
        let (labels, rest) = labels(&line[end..], line);
        let mut fields = rest.split_whitespace();
        let v = value(
            fields
                .next()
                .unwrap_or_else(|| panic!("no value: {line:?}")),
            line,
        );
        if let Some(ts) = fields.next() {
            ts.parse::<i64>()
                .unwrap_or_else(|_| panic!("bad timestamp in {line:?}"));
        }
        assert!(fields.next().is_none(), "trailing text: {line:?}");
        let fam = family(name, &e.types);
        if current.as_deref() != Some(fam.as_str()) {
            assert!(
                !done.contains(&fam),
                "{fam}'s samples are interleaved with another family's"
            );
            if let Some(c) = current.take() {
                done.insert(c);
            }
            current = Some(fam);
        }
        assert!(
            series.insert(format!("{name}{labels:?}")),
            "duplicate series {line:?}"
        );
        e.samples.push(Sample {
            name: name.to_string(),
            labels,
            value: v,
        });
    }
    check_histograms(&e);
    e
}

/// Per histogram series: buckets cumulative, `+Inf` present and equal to `_count`.
fn check_histograms(e: &Exposition) {
    for (fam, _) in e.types.iter().filter(|(_, t)| *t == "histogram") {
        let mut by_series: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
        let mut counts: BTreeMap<String, f64> = BTreeMap::new();
        for s in &e.samples {
            let mut rest = s.labels.clone();
            let le = rest.remove("le");
            let key = format!("{rest:?}");
            if s.name == format!("{fam}_bucket") {
                let le = value(
                    &le.unwrap_or_else(|| panic!("{fam}_bucket without le")),
                    fam,
                );
                by_series.entry(key).or_default().push((le, s.value));
            } else if s.name == format!("{fam}_count") {
                counts.insert(key, s.value);
            }
        }
        for (key, buckets) in by_series {
            assert!(
                buckets
                    .windows(2)
                    .all(|w| w[0].0 < w[1].0 && w[0].1 <= w[1].1),
                "{fam}{key}: {buckets:?}"
            );
            let last = buckets.last().unwrap();
            assert!(last.0.is_infinite(), "{fam}{key} lacks le=\"+Inf\"");
            assert_eq!(
                Some(&last.1),
                counts.get(&key),
                "{fam}{key}: +Inf bucket vs _count"
            );
        }
    }
}

fn get(url: &str) -> (u16, String, String) {
    let r = client().get(url).send().unwrap();
    let ct = r.headers()["content-type"].to_str().unwrap().to_string();
    (r.status().as_u16(), ct, r.text().unwrap())
}

fn one<'a>(e: &'a Exposition, name: &str, want: &[(&str, &str)]) -> &'a Sample {
    e.samples
        .iter()
        .find(|s| {
            s.name == name
                && want
                    .iter()
                    .all(|(k, v)| s.labels.get(*k).map(String::as_str) == Some(*v))
        })
        .unwrap_or_else(|| panic!("no {name} {want:?}"))
}

#[test]
fn metrics_parse_strictly_and_hold_what_operators_expect() {
    let data = tempfile::tempdir().unwrap();
    let daemon = Daemon::start(data.path(), &[]);
    let root = daemon.base.trim_end_matches("/api/v1").to_string();
    assert_eq!(daemon.get("/scans").0, 200);
    assert_eq!(daemon.get("/scans/S-999999").0, 404);
    // The sampler's first look at the disk and the store comes right after start-up.
    let deadline = Instant::now() + Duration::from_secs(60);
    let e = loop {
        let (status, ct, text) = get(&format!("{root}/metrics"));
        assert_eq!(status, 200);
        assert_eq!(ct, "text/plain; version=0.0.4");
        let e = parse(&text);
        if e.samples.iter().any(|s| s.name == "scan2twin_store_bytes") {
            break e;
        }
        assert!(Instant::now() < deadline, "no store size sampled: {text}");
        std::thread::sleep(Duration::from_millis(200));
    };
    let build = one(&e, "scan2twin_build_info", &[]);
    assert_eq!(
        (build.value, build.labels["version"].as_str()),
        (1.0, env!("CARGO_PKG_VERSION"))
    );
    assert!(one(&e, "process_resident_memory_bytes", &[]).value > 1e6);
    let cpu = one(&e, "process_cpu_seconds_total", &[]).value;
    assert!(cpu.is_finite() && cpu >= 0.0, "{cpu}");
    assert!(one(&e, "process_open_fds", &[]).value >= 3.0);
    assert!(one(&e, "scan2twin_disk_free_bytes", &[]).value > 0.0);
    assert!(one(&e, "scan2twin_store_bytes", &[]).value > 0.0);
    assert_eq!(
        one(&e, "scan2twin_queue_oldest_age_seconds", &[]).value,
        0.0,
        "nothing waits"
    );
    let found = [("/api/v1/scans", "200"), ("/api/v1/scans/{id}", "404")];
    for (route, status) in found {
        let n = one(
            &e,
            "scan2twin_http_requests_total",
            &[("route", route), ("method", "GET"), ("status", status)],
        );
        assert!(n.value >= 1.0, "{n:?}");
        one(
            &e,
            "scan2twin_http_request_duration_seconds_bucket",
            &[("route", route), ("le", "+Inf")],
        );
    }
    assert_eq!(
        e.types["scan2twin_http_request_duration_seconds"],
        "histogram"
    );
    assert_eq!(e.types["process_cpu_seconds_total"], "counter");
    // The old path: the same families.
    let (status, _, old) = get(&daemon.url("/metrics"));
    assert_eq!(status, 200);
    let old = parse(&old);
    assert_eq!(old.types, e.types);
    assert!(
        one(&old, "process_cpu_seconds_total", &[]).value >= cpu,
        "CPU time went back"
    );
}

#[test]
fn the_parser_refuses_what_prometheus_would() {
    for bad in [
        "a{b=\"c\"} 1\na{b=\"c\"} 2\n",
        "# TYPE a gauge\n# TYPE a gauge\na 1\n",
        "a 1\nb 1\na 2\n",
        "a{b=\"c} 1\n",
        "a one\n",
        "# TYPE h histogram\nh_bucket{le=\"1\"} 2\nh_bucket{le=\"+Inf\"} 1\nh_count 1\n",
        "a 1",
    ] {
        let parsed = std::panic::catch_unwind(|| parse(bad));
        assert!(parsed.is_err(), "accepted {bad:?}");
    }
    parse("# HELP a x\n# TYPE a counter\na{b=\"q\\\"\\n\\\\\"} 1 123\n");
}
