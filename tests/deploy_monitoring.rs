//! Issue 33, packaging and monitoring, on the real binary (one daemon, no scan):
//! - systemd's notify protocol: started with `NOTIFY_SOCKET` pointing at a
//!   socket this test binds and `WATCHDOG_USEC`, the daemon says `READY=1`
//!   once `/readyz`'s `startup` check passes, pings `WATCHDOG=1` at half the
//!   interval, and says `STOPPING=1` on SIGTERM before it exits 0;
//! - every metric `deploy/prometheus/alerts.yml` and the Grafana dashboard
//!   `deploy/grafana/scan2twin.json` name is one this daemon's `/metrics`
//!   exposes (a family with its HELP/TYPE, histograms with `_bucket`, `_sum`,
//!   `_count`), the dashboard is well-formed, and — when `promtool` is
//!   installed (`scripts/test` installs Debian's `prometheus` as root) —
//!   `promtool check rules` and `promtool test rules` pass.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::collections::BTreeSet;
use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::daemon::{client, Daemon};

fn deploy(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("deploy")
        .join(rel)
}

/// Every datagram on `socket`, read on a thread as it comes (an unread
/// queue would make the daemon drop its messages).
fn collect(socket: UnixDatagram) -> Arc<Mutex<Vec<String>>> {
    let got = Arc::new(Mutex::new(Vec::new()));
    let out = got.clone();
    socket
        .set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    std::thread::spawn(move || {
        let mut buf = [0u8; 4096];
        let end = Instant::now() + Duration::from_secs(300);
        while Instant::now() < end {
            if let Ok(n) = socket.recv(&mut buf) {
                let text = String::from_utf8_lossy(&buf[..n]).into_owned();
                out.lock().unwrap().push(text);
            }
        }
    });
    got
}

/// Waits (at most `secs`) until `count` messages hold the line `want`; all so far.
fn wait_for_line(got: &Mutex<Vec<String>>, want: &str, count: usize, secs: u64) -> Vec<String> {
    let deadline = Instant::now() + Duration::from_secs(secs);
    loop {
        let all = got.lock().unwrap().clone();
        if all.iter().filter(|m| m.lines().any(|l| l == want)).count() >= count {
            return all;
        }
        assert!(
            Instant::now() < deadline,
            "not {count} × {want} within {secs} s; got {all:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Every family `/metrics` declares (HELP/TYPE), with a histogram's series names.
fn exposed(text: &str) -> BTreeSet<String> {
    let mut names = BTreeSet::new();
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("# TYPE ") {
            let mut parts = rest.split_whitespace();
            let (name, kind) = (parts.next().unwrap(), parts.next().unwrap());
            names.insert(name.to_string());
            if kind == "histogram" {
                for suffix in ["_bucket", "_sum", "_count"] {
                    names.insert(format!("{name}{suffix}"));
                }
            }
        } else if !line.starts_with('#') && !line.is_empty() {
            names.insert(line.split(['{', ' ']).next().unwrap().to_string());
        }
    }
    names
}

/// The metric names a rules or dashboard file uses: every `scan2twin_…` and
/// `process_…` word outside comments.
fn used(text: &str) -> BTreeSet<String> {
    let mut names = BTreeSet::new();
    for line in text.lines().filter(|l| !l.trim_start().starts_with('#')) {
        let words = line.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == ':'));
        for w in words {
            if w.starts_with("scan2twin_") || w.starts_with("process_") {
                names.insert(w.to_string());
            }
        }
    }
    names
}

/// The dashboard parses, every panel has a unique id and a place, and every
/// panel but a row queries Prometheus through the `datasource` variable.
fn check_dashboard(text: &str) {
    let d: serde_json::Value = serde_json::from_str(text).expect("scan2twin.json is JSON");
    assert_eq!(d["uid"], "scan2twin");
    let panels = d["panels"].as_array().expect("panels");
    let mut ids = BTreeSet::new();
    for p in panels {
        assert!(
            ids.insert(p["id"].as_i64().expect("panel id")),
            "id twice: {p}"
        );
        assert!(
            p["gridPos"]["w"]
                .as_i64()
                .is_some_and(|w| (1..=24).contains(&w)),
            "{p}"
        );
        if p["type"] == "row" {
            continue;
        }
        assert_eq!(p["datasource"]["uid"], "${datasource}", "{}", p["title"]);
        let targets = p["targets"].as_array().expect("targets");
        assert!(!targets.is_empty(), "{} has no query", p["title"]);
        for t in targets {
            assert!(!used(t["expr"].as_str().unwrap()).is_empty(), "{t}");
        }
    }
    assert!(panels.len() >= 10, "{} panels", panels.len());
}

/// `promtool check rules` and `promtool test rules`, or why they did not run.
fn promtool() {
    let Ok(version) = std::process::Command::new("promtool")
        .arg("--version")
        .output()
    else {
        eprintln!("SKIPPED promtool: not installed (Debian: apt-get install prometheus; scripts/test installs it as root)");
        return;
    };
    eprintln!(
        "{}",
        String::from_utf8_lossy(&version.stdout)
            .lines()
            .next()
            .unwrap_or("")
    );
    for (cmd, file) in [("check", "alerts.yml"), ("test", "alerts.test.yml")] {
        let out = std::process::Command::new("promtool")
            .args([cmd, "rules"])
            .arg(deploy("prometheus").join(file))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "promtool {cmd} rules {file}: {}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn systemd_hears_ready_watchdog_and_stopping_and_the_monitoring_names_real_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notify.sock");
    let got = collect(UnixDatagram::bind(&path).unwrap());
    let data = dir.path().join("var");
    let notify = path.to_str().unwrap();
    let mut daemon = Daemon::start(
        &data,
        &[
            ("NOTIFY_SOCKET", notify),
            ("WATCHDOG_USEC", "400000"),
            ("SCAN2TWIN_LOG", "warn"),
        ],
    );

    // READY=1 only once the start-up is done; then the watchdog at half of 0.4 s.
    let before = wait_for_line(&got, "READY=1", 1, 60);
    let root = daemon.base.trim_end_matches("/api/v1").to_string();
    let ready: serde_json::Value = serde_json::from_str(
        &client()
            .get(format!("{root}/readyz"))
            .send()
            .unwrap()
            .text()
            .unwrap(),
    )
    .unwrap();
    let startup = ready["checks"]
        .as_array()
        .and_then(|c| c.iter().find(|c| c["name"] == "startup"))
        .cloned()
        .unwrap_or_default();
    assert_eq!(
        startup["ok"], true,
        "READY=1 before the start-up ended: {ready}"
    );
    // Pinged every 0.2 s: five more within 2 s of READY=1.
    let pings = |all: &[String]| all.iter().filter(|m| *m == "WATCHDOG=1").count();
    let t = Instant::now();
    wait_for_line(&got, "WATCHDOG=1", pings(&before) + 5, 10);
    assert!(t.elapsed() < Duration::from_secs(2), "{:?}", t.elapsed());
    assert!(
        before.iter().any(|m| m.starts_with("STATUS=starting")),
        "{before:?}"
    );

    // The monitoring files name only metrics this daemon exposes.
    for path in ["/layout", "/scans"] {
        client().get(daemon.url(path)).send().unwrap();
    }
    let deadline = Instant::now() + Duration::from_secs(20);
    let names = loop {
        let text = client()
            .get(format!("{root}/metrics"))
            .send()
            .unwrap()
            .text()
            .unwrap();
        let names = exposed(&text);
        // The disk and store gauges appear once the sampler ran.
        if names.contains("scan2twin_disk_free_bytes") || Instant::now() > deadline {
            break names;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let alerts = std::fs::read_to_string(deploy("prometheus/alerts.yml")).unwrap();
    let dashboard = std::fs::read_to_string(deploy("grafana/scan2twin.json")).unwrap();
    for (file, text) in [("alerts.yml", &alerts), ("scan2twin.json", &dashboard)] {
        let wanted = used(text);
        assert!(wanted.len() >= 8, "{file}: {wanted:?}");
        let missing: Vec<&String> = wanted.difference(&names).collect();
        assert!(
            missing.is_empty(),
            "{file} names metrics /metrics lacks: {missing:?}"
        );
    }
    for alert in ["ScanOverdue", "ScansFailing", "WebhookBacklog", "DiskLow"] {
        assert!(
            alerts.contains(&format!("alert: Scan2twin{alert}")),
            "{alert}"
        );
    }
    check_dashboard(&dashboard);
    promtool();

    // SIGTERM: a clean exit, and STOPPING=1 said on the way.
    assert_eq!(daemon.terminate(), Some(0));
    wait_for_line(&got, "STOPPING=1", 1, 5);
}
