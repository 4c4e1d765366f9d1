//! Issue 33, health: the real daemon binds its listener before it warms the
//! model bank; `/livez` answers 200 throughout, `/readyz` answers 503 with
//! `warming` (each check named) until the bank is warm, then 200; without a
//! library `/readyz` names the library; `/api/v1/health` keeps its figures.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use common::daemon::Daemon;
use common::probes::{check, root_get};
use serde_json::Value;

/// A library of six real models (about a second of warm-up: their
/// registration preparations are built then), made once.
fn library() -> &'static PathBuf {
    static LIB: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &LIB.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("library.sqlite");
        common::models::library_of(&db, &common::models::DAEMON_MACHINES);
        (dir, db)
    })
    .1
}

fn names(body: &Value) -> Vec<String> {
    body["checks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn readyz_says_warming_until_the_bank_is_warm_and_livez_answers_throughout() {
    let data = tempfile::tempdir().unwrap();
    std::fs::copy(library(), data.path().join("library.sqlite")).unwrap();
    let daemon = Daemon::start(data.path(), &[]);

    // The listener answers at once, while the bank (≈1 s) is still being built.
    let (status, live) = root_get(&daemon, "/livez");
    assert_eq!(status, 200, "{live}");
    assert_eq!(live["status"], "alive");
    let (status, first) = root_get(&daemon, "/readyz");
    assert_eq!(status, 503, "ready before the bank was warm: {first}");
    assert_eq!(first["status"], "warming", "{first}");
    assert_eq!(names(&first), ["startup", "store", "library", "disk"]);
    assert_eq!(check(&first, "startup")["ok"], false, "{first}");
    assert!(
        check(&first, "startup")["detail"]
            .as_str()
            .unwrap()
            .starts_with("warming")
            || check(&first, "startup")["detail"]
                .as_str()
                .unwrap()
                .starts_with("recovering"),
        "{first}"
    );
    assert_eq!(
        check(&first, "store")["ok"],
        true,
        "the store is open: {first}"
    );

    // Then ready; livez 200 on every look on the way.
    let deadline = Instant::now() + Duration::from_secs(120);
    let ready = loop {
        let (live, _) = root_get(&daemon, "/livez");
        assert_eq!(live, 200);
        let (status, body) = root_get(&daemon, "/readyz");
        if status == 200 {
            break body;
        }
        assert_eq!(status, 503, "{body}");
        assert!(Instant::now() < deadline, "never ready: {body}");
        std::thread::sleep(Duration::from_millis(100));
    };
    assert_eq!(ready["status"], "ready", "{ready}");
    for name in ["startup", "store", "library", "disk"] {
        assert_eq!(check(&ready, name)["ok"], true, "{ready}");
    }
    assert!(ready["disk_free_bytes"].as_u64().unwrap() > 0, "{ready}");
    assert_eq!(
        ready["disk_min_free_bytes"], 1_000_000_000u64,
        "the default guard: {ready}"
    );
    let (_, live) = root_get(&daemon, "/livez");
    assert_eq!(live["phase"], "running", "{live}");

    // /health keeps its figures.
    let (status, health) = daemon.get("/health");
    assert_eq!(status, 200);
    assert_eq!(health["status"], "ok");
    assert_eq!(health["library"], "present");
    assert_eq!(health["queue"], 0, "{health}");
}

#[test]
fn without_a_library_readyz_names_the_library_and_answers_503() {
    let data = tempfile::tempdir().unwrap();
    let daemon = Daemon::start(data.path(), &[]);
    let deadline = Instant::now() + Duration::from_secs(60);
    while root_get(&daemon, "/livez").1["phase"] != "running" {
        assert!(
            Instant::now() < deadline,
            "the daemon never finished starting"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let (status, body) = root_get(&daemon, "/readyz");
    assert_eq!(status, 503, "{body}");
    assert_eq!(body["status"], "not_ready", "{body}");
    let library = check(&body, "library");
    assert_eq!(library["ok"], false, "{body}");
    assert!(
        library["detail"]
            .as_str()
            .unwrap()
            .contains("no model library at"),
        "{body}"
    );
    for name in ["startup", "store", "disk"] {
        assert_eq!(check(&body, name)["ok"], true, "{body}");
    }
    // /health still says ok with its figures: it reports, readiness decides.
    let (status, health) = daemon.get("/health");
    assert_eq!((status, health["library"].as_str()), (200, Some("missing")));
}
