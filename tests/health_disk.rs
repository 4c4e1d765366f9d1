//! Issue 33, the disk guard: below `[server] min_free_disk_gb` (here a fake
//! threshold no disk meets) the real daemon leaves a complete scan in the
//! inbox, refuses uploads with 507, and `/readyz` names the disk; started
//! again with room, it takes the very same file — nothing was lost.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::{Duration, Instant};

use common::daemon::{client, drop_scan, Daemon};
use common::probes::{check, root_get, wait_until_running};
use serde_json::Value;

/// A real E57 scan (tests/data/MANIFEST.md).
fn scan() -> std::path::PathBuf {
    common::data("scans/e57/tinyCartesianFloatRgb.e57")
}

#[test]
fn below_the_guard_scans_wait_in_the_inbox_and_are_taken_once_there_is_room() {
    let data = tempfile::tempdir().unwrap();
    let inbox = data.path().join("inbox");
    // 10^9 GB: more than any disk has.
    let mut daemon = Daemon::start(
        data.path(),
        &[("SCAN2TWIN_SERVER_MIN_FREE_DISK_GB", "1000000000")],
    );
    wait_until_running(&daemon);
    drop_scan(&scan(), &inbox, "hall.e57");

    // Stable (200 ms) and swept (every 3 s) several times over: still there.
    std::thread::sleep(Duration::from_secs(5));
    assert!(inbox.join("hall.e57").is_file(), "the scan left the inbox");
    let (_, scans) = daemon.get("/scans");
    assert_eq!(
        scans,
        Value::Array(vec![]),
        "a scan was taken below the guard"
    );

    let (status, ready) = root_get(&daemon, "/readyz");
    assert_eq!(status, 503, "{ready}");
    let disk = check(&ready, "disk");
    assert_eq!(disk["ok"], false, "{ready}");
    let why = disk["detail"].as_str().unwrap();
    assert!(
        why.contains("min_free_disk_gb") && why.contains("new scans wait in the inbox"),
        "{why}"
    );
    assert_eq!(ready["disk_min_free_bytes"], 1_000_000_000_000_000_000u64);

    // An upload is refused before its body is stored.
    let body = std::fs::read(scan()).unwrap();
    let r = client()
        .post(daemon.url("/scans?name=up.e57"))
        .body(body)
        .send()
        .unwrap();
    assert_eq!(r.status().as_u16(), 507);
    let refused: Value = r.json_text();
    assert!(
        refused["error"]
            .as_str()
            .unwrap()
            .contains("min_free_disk_gb"),
        "{refused}"
    );
    assert_eq!(daemon.get("/scans").1, Value::Array(vec![]));
    assert_eq!(daemon.terminate(), Some(0));

    // With room (the guard off) the same file is taken, byte for byte.
    let daemon = Daemon::start(data.path(), &[("SCAN2TWIN_SERVER_MIN_FREE_DISK_GB", "0")]);
    let deadline = Instant::now() + Duration::from_secs(60);
    let scans = loop {
        let (_, scans) = daemon.get("/scans");
        if scans.as_array().is_some_and(|a| !a.is_empty()) {
            break scans;
        }
        assert!(
            Instant::now() < deadline,
            "the waiting scan was never taken"
        );
        std::thread::sleep(Duration::from_millis(200));
    };
    let scans = scans.as_array().unwrap();
    assert_eq!(scans.len(), 1, "{scans:?}");
    assert_eq!(scans[0]["file_name"], "hall.e57");
    assert!(!inbox.join("hall.e57").exists());
    let kept = data
        .path()
        .join("scans")
        .join(scans[0]["id"].as_str().unwrap())
        .join("hall.e57");
    // Queued (no library: it waits there) or already quarantined as unreadable
    // would both mean taken; this scan reads, so its file is in its folder.
    assert_eq!(std::fs::read(kept).unwrap(), std::fs::read(scan()).unwrap());
    let (status, ready) = root_get(&daemon, "/readyz");
    assert_eq!(status, 503, "no library yet: {ready}");
    assert_eq!(check(&ready, "disk")["ok"], true, "{ready}");
}

/// `text()` then JSON, with the text in the panic when it is not JSON.
trait JsonText {
    fn json_text(self) -> Value;
}

impl JsonText for reqwest::blocking::Response {
    fn json_text(self) -> Value {
        let text = self.text().unwrap();
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}"))
    }
}
