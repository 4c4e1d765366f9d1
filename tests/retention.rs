//! Issue 33, retention: the real daemon with `[retention] keep_scans = 2`
//! removes the oldest scan's folder once a third is processed, then, started
//! again with only `keep_days` (under a second), every scan's but the current
//! layout's; the layout versions, the changes, `?at=` of a pruned scan and the
//! scan rows all stay, and each removal is in the audit trail.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::daemon::{drop_scan, Daemon};
use common::halls::fixture;
use serde_json::Value;

fn wait_for(what: &str, secs: u64, mut done: impl FnMut() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(secs);
    while !done() {
        assert!(Instant::now() < deadline, "{what}: not within {secs} s");
        std::thread::sleep(Duration::from_millis(200));
    }
}

fn folder(data: &Path, scan: &str) -> PathBuf {
    data.join("scans").join(scan)
}

/// What must survive every pruning: versions, changes, rows, old layouts.
fn history(daemon: &Daemon) -> (Value, Value, Vec<String>) {
    let (_, versions) = daemon.get("/layout/versions");
    let (_, changes) = daemon.get("/changes");
    let (_, scans) = daemon.get("/scans");
    let statuses = scans
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            format!(
                "{} {}",
                s["id"].as_str().unwrap(),
                s["status"].as_str().unwrap()
            )
        })
        .collect();
    (versions, changes, statuses)
}

fn pruned(daemon: &Daemon) -> Vec<String> {
    let (_, audit) = daemon.get("/audit");
    audit
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["action"] == "scan_files_pruned")
        .inspect(|e| assert!(e["detail"]["bytes"].as_u64().unwrap() > 0, "{e}"))
        .map(|e| e["target"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn old_scan_files_go_while_the_history_stays() {
    let f = fixture();
    let data = tempfile::tempdir().unwrap();
    std::fs::copy(&f.library, data.path().join("library.sqlite")).unwrap();
    let inbox = data.path().join("inbox");
    let mut daemon = Daemon::start(data.path(), &[("SCAN2TWIN_RETENTION_KEEP_SCANS", "2")]);
    for (k, scan) in f.scans.iter().enumerate() {
        drop_scan(scan, &inbox, &format!("hall-{k}.ply"));
        daemon.wait_for_scans(k + 1, 600);
    }
    let (_, first) = daemon.get("/layout?at=S-000001");
    wait_for("S-000001's folder removed", 30, || {
        !folder(data.path(), "S-000001").exists()
    });
    assert!(folder(data.path(), "S-000002").join("hall-1.ply").is_file());
    assert!(folder(data.path(), "S-000003").join("hall-2.ply").is_file());
    let before = history(&daemon);
    assert_eq!(before.0.as_array().unwrap().len(), 3, "{:?}", before.0);
    assert_eq!(
        before.2,
        ["S-000001 done", "S-000002 done", "S-000003 done"]
    );
    assert_eq!(pruned(&daemon), ["S-000001"]);
    // A pruned scan's layout still answers, unchanged.
    assert_eq!(daemon.get("/layout?at=S-000001"), (200, first.clone()));
    let current = daemon.get("/layout");
    assert_eq!(daemon.terminate(), Some(0));

    // Only an age limit (0.864 s): at start-up every scan's files go but the
    // current layout's.
    let daemon = Daemon::start(
        data.path(),
        &[
            ("SCAN2TWIN_RETENTION_KEEP_SCANS", "0"),
            ("SCAN2TWIN_RETENTION_KEEP_DAYS", "0.00001"),
        ],
    );
    wait_for("S-000002's folder removed", 60, || {
        !folder(data.path(), "S-000002").exists()
    });
    assert!(folder(data.path(), "S-000003").join("hall-2.ply").is_file());
    assert_eq!(
        history(&daemon),
        before,
        "versions, changes or scan rows changed"
    );
    assert_eq!(daemon.get("/layout"), current);
    assert_eq!(daemon.get("/layout?at=S-000001"), (200, first));
    assert_eq!(pruned(&daemon), ["S-000001", "S-000002"]);
}
