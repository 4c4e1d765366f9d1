//! The daemon as its users meet it: the real binary on port 0, a real inbox,
//! real HTTP, `kill -9`. Scans are simulated halls of real machine models
//! (tests/data/models) with ground truth.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

use common::daemon::{drop_scan, run_ok, Daemon};
use scan2twin::store::testing::TestDatabase;
use serde_json::Value;

/// The store a test's daemon keeps its twin in: SQLite in its data folder
/// (today's default), or a fresh PostgreSQL database on the test server
/// `SCAN2TWIN_TEST_PG_URL` names, passed as `SCAN2TWIN_STORE_URL`. Every test
/// below runs on both ([`on_both!`]: `NAME::sqlite`, `NAME::postgres`);
/// without the variable the PostgreSQL variant prints "skipped:
/// SCAN2TWIN_TEST_PG_URL not set" and returns (under CI it fails: CI always
/// starts a server, `scripts/postgres run -- …`).
struct StoreBackend {
    pg: Option<TestDatabase>,
}

impl StoreBackend {
    fn sqlite() -> StoreBackend {
        StoreBackend { pg: None }
    }

    fn postgres(test: &str) -> Option<StoreBackend> {
        let pg = TestDatabase::create(test).expect("a test database")?;
        Some(StoreBackend { pg: Some(pg) })
    }
}

/// `Daemon::start` on the test's store backend.
fn start(store: &StoreBackend, data: &Path, env: &[(&str, &str)]) -> Daemon {
    let mut all: Vec<(&str, &str)> = env.to_vec();
    if let Some(pg) = &store.pg {
        all.push(("SCAN2TWIN_STORE_URL", pg.url_text()));
    }
    Daemon::start(data, &all)
}

/// `NAME::sqlite` and `NAME::postgres`, each calling `NAME(&StoreBackend)`.
macro_rules! on_both {
    ($($name:ident),* $(,)?) => {$(
        mod $name {
            #[test]
            fn sqlite() {
                super::$name(&super::StoreBackend::sqlite());
            }
            #[test]
            fn postgres() {
                if let Some(store) = super::StoreBackend::postgres(concat!(stringify!($name), "::postgres")) {
                    super::$name(&store);
                }
            }
        }
    )*};
}

on_both!(
    two_scans_through_the_inbox_give_the_true_changes_and_the_history,
    kill_9_while_processing_then_restart_processes_the_scan_exactly_once,
    twenty_scans_at_once_three_broken_are_taken_in_order_and_quarantined,
    malformed_requests_get_a_4xx_with_a_message_never_a_500,
    a_manual_model_change_shows_in_the_layout_and_history_and_survives_the_rescan,
    a_facility_becomes_a_scanned_model_through_the_api,
    the_dashboard_signs_in_edits_and_follows_the_next_scan_with_tokens,
    an_edit_during_a_scan_answers_at_once_and_survives_the_scans_commit,
);

const MODELS: [&str; 6] = common::models::DAEMON_MACHINES;

/// Made once per test run: a library and simulated scans.
struct Fixture {
    _dir: tempfile::TempDir,
    library: PathBuf,
    /// A hall and its rescan (moves, a removal, an arrival), with truth files beside.
    /// The rescan's seed is one whose arrival is not a second copy of the model
    /// that moved far: a copy arriving while its twin moves is ambiguous (either
    /// may be called the moved one), which no scan can decide.
    scan1: PathBuf,
    scan2: PathBuf,
    /// A small hall (two machines, coarse), for load tests.
    small: PathBuf,
}

fn os(s: &Path) -> &OsStr {
    s.as_os_str()
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temp dir");
        let library = dir.path().join("library.sqlite");
        let mut args: Vec<std::ffi::OsString> = vec![
            "library".into(),
            "import".into(),
            "--db".into(),
            library.clone().into(),
        ];
        args.extend(
            MODELS
                .iter()
                .map(|m| common::data(&format!("models/{m}")).into_os_string()),
        );
        let refs: Vec<&OsStr> = args.iter().map(|a| a.as_os_str()).collect();
        run_ok(&refs);
        let scan1 = dir.path().join("hall.ply");
        run_ok(&[
            "simulate".as_ref(),
            "--random".as_ref(),
            "5".as_ref(),
            "--library".as_ref(),
            os(&library),
            "--seed".as_ref(),
            "21".as_ref(),
            "--hall-m".as_ref(),
            "16".as_ref(),
            "12".as_ref(),
            "5".as_ref(),
            "--stations".as_ref(),
            "4".as_ref(),
            "--step-deg".as_ref(),
            "0.3".as_ref(),
            "--out".as_ref(),
            os(&scan1),
        ]);
        let scan2 = dir.path().join("rescan.ply");
        run_ok(&[
            "simulate".as_ref(),
            os(&dir.path().join("hall.scene.json")),
            "--rescan".as_ref(),
            "--seed".as_ref(),
            "23".as_ref(),
            "--out".as_ref(),
            os(&scan2),
        ]);
        let small = dir.path().join("small.ply");
        common::halls::small_hall(&library, 2, "0.6", &small);
        Fixture {
            library,
            scan1,
            scan2,
            small,
            _dir: dir,
        }
    })
}

/// A fresh data folder holding a copy of the fixture's library.
fn data_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("data dir");
    std::fs::copy(&fixture().library, dir.path().join("library.sqlite")).expect("copy library");
    dir
}

fn json_file(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("read json")).expect("parse json")
}

fn translation(m: &Value) -> [f64; 2] {
    [
        m[0][3].as_f64().unwrap_or(f64::NAN),
        m[1][3].as_f64().unwrap_or(f64::NAN),
    ]
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// The daemon's facility of `model` standing nearest to `at` in `placements`,
/// within 2 m (a symmetric model's origin may sit on the other side of its
/// footprint when registration found it turned by 180°).
fn facility_at(placements: &[Value], model: &Value, at: [f64; 2]) -> Option<String> {
    placements
        .iter()
        .filter(|p| p["model"] == *model)
        .map(|p| {
            (
                dist(translation(&p["world_from_model"]), at),
                p["facility"].as_str().unwrap_or("").to_string(),
            )
        })
        .filter(|(d, _)| *d < 2.0)
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, id)| id)
}

fn two_scans_through_the_inbox_give_the_true_changes_and_the_history(store: &StoreBackend) {
    let f = fixture();
    let data = data_dir();
    let daemon = start(store, data.path(), &[]);
    let inbox = data.path().join("inbox");
    drop_scan(&f.scan1, &inbox, "hall.ply");
    drop_scan(&f.scan2, &inbox, "rescan.ply");
    let scans = daemon.wait_for_scans(2, 300);
    assert!(scans.iter().all(|s| s["status"] == "done"), "{scans:#?}");
    assert_eq!(scans[0]["file_name"], "hall.ply");
    assert!(
        !inbox.join("hall.ply").exists() && !inbox.join("rescan.ply").exists(),
        "processed scans leave the inbox"
    );

    // Version 1 holds every true machine, version 2 is current.
    let (status, v1) = daemon.get("/layout?at=S-000001");
    assert_eq!(status, 200, "{v1}");
    let v1 = v1["placements"].as_array().cloned().unwrap_or_default();
    let truth1 = json_file(&f.scan1.with_file_name("hall.gt.json"));
    let truth1 = truth1["placements"].as_array().cloned().unwrap_or_default();
    assert_eq!(v1.len(), truth1.len(), "first layout: {v1:#?}");
    let (_, current) = daemon.get("/layout");
    assert_eq!(current["version"]["version"], 2);
    assert_eq!(current["scan"]["id"], "S-000002");
    let (_, by_time) = daemon.get(&format!(
        "/layout?at={}",
        scans[0]["finished_at"].as_str().unwrap_or("")
    ));
    assert_eq!(by_time["version"]["version"], 1);

    // Exactly the true changes, each on the daemon's facility standing where the truth's stood.
    let truth = json_file(&f.scan2.with_file_name("rescan.changes.json"));
    let truth = truth["changes"].as_array().cloned().unwrap_or_default();
    let (_, changes) = daemon.get("/changes");
    let changes = changes.as_array().cloned().unwrap_or_default();
    eprintln!("true: {truth:#?}\nfound: {changes:#?}");
    let current_placements = current["placements"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    for t in &truth {
        let kind = t["kind"].as_str().unwrap_or("");
        let id = match kind {
            "added" => facility_at(&current_placements, &t["model"], translation(&t["after"])),
            _ => facility_at(&v1, &t["model"], translation(&t["before"])),
        }
        .unwrap_or_else(|| panic!("no facility where the true {kind} change is: {t}"));
        assert!(
            changes
                .iter()
                .any(|c| reported_as(c, kind) && c["facility"] == id.as_str()),
            "true {kind} of {id} not reported: {changes:#?}"
        );
    }
    assert_eq!(changes.len(), truth.len(), "extra changes: {changes:#?}");

    // Each facility's history: a moved one has two versions, a removed one one.
    for c in &changes {
        let id = c["facility"].as_str().unwrap_or("");
        let (status, h) = daemon.get(&format!("/facilities/{id}/history"));
        assert_eq!(status, 200);
        let versions = h["history"].as_array().map_or(0, |a| a.len());
        let expected = match c["kind"].as_str() {
            Some("moved") => 2,
            _ => 1,
        };
        assert_eq!(versions, expected, "{id}: {h:#}");
    }
    let (status, _) = daemon.get("/facilities/F-9999/history");
    assert_eq!(status, 404);

    // Exports and KPIs of any version, through the same code as `scan2twin export`.
    let (status, kpis) = daemon.get("/layout/kpis?at=1");
    assert_eq!(status, 200, "{kpis}");
    assert!(kpis.to_string().contains("utilisation"), "{kpis}");
    let svg = common::daemon::client()
        .get(daemon.url("/layout/export?format=svg"))
        .send()
        .expect("svg");
    assert_eq!(svg.status().as_u16(), 200);
    assert_eq!(svg.headers()["content-type"], "image/svg+xml");
    assert!(svg.text().expect("svg body").contains("<svg"));
    let (status, list) = daemon.get("/layout/export?format=plantsim");
    assert_eq!(status, 200);
    let first = list["files"][0]["name"].as_str().unwrap_or("").to_string();
    let one = common::daemon::client()
        .get(daemon.url(&format!("/layout/export?format=plantsim&file={first}")))
        .send()
        .expect("file");
    assert_eq!(one.status().as_u16(), 200);
    let (status, _) = daemon.get("/layout/export?format=dwg");
    assert_eq!(status, 400);
}

fn kill_9_while_processing_then_restart_processes_the_scan_exactly_once(store: &StoreBackend) {
    let f = fixture();
    let data = data_dir();
    let mut daemon = start(store, data.path(), &[]);
    let inbox = data.path().join("inbox");
    drop_scan(&f.scan1, &inbox, "hall.ply");
    // Wait until the scan is being processed, then kill the daemon hard.
    let deadline = std::time::Instant::now() + Duration::from_secs(60);
    loop {
        let (_, scans) = daemon.get("/scans");
        if scans[0]["status"] == "processing" {
            break;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "never processing: {scans}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    daemon.kill();
    let daemon = start(store, data.path(), &[]);
    let scans = daemon.wait_for_scans(1, 300);
    assert_eq!(scans.len(), 1, "{scans:#?}");
    assert_eq!(scans[0]["status"], "done");
    assert_eq!(
        scans[0]["attempts"], 2,
        "processed again after the kill, once"
    );
    assert_health(
        &daemon,
        [("scans", 1), ("layout_versions", 1), ("changes", 0)],
    );
    // A third start finds nothing left to do.
    drop(daemon);
    let daemon = start(store, data.path(), &[]);
    std::thread::sleep(Duration::from_secs(2));
    assert_health(
        &daemon,
        [("scans", 1), ("layout_versions", 1), ("queue", 0)],
    );
}

/// Asserts `/health`'s counts: each named field holds its number.
fn assert_health(daemon: &Daemon, counts: [(&str, i64); 3]) {
    let (_, health) = daemon.get("/health");
    let got = counts.map(|(key, _)| (key, health[key].as_i64()));
    assert_eq!(got, counts.map(|(key, n)| (key, Some(n))), "{health}");
}

fn twenty_scans_at_once_three_broken_are_taken_in_order_and_quarantined(store: &StoreBackend) {
    let f = fixture();
    let data = data_dir();
    let daemon = start(store, data.path(), &[]);
    let inbox = data.path().join("inbox");
    let staging = data.path().join("staging");
    std::fs::create_dir_all(&staging).expect("staging");
    let broken: [(usize, &str, Vec<u8>); 3] = [
        (
            4,
            "truncated.ply",
            std::fs::read(&f.small).expect("small")[..2000].to_vec(),
        ),
        (9, "empty.ply", Vec::new()),
        (
            15,
            "garbage.las",
            b"this is not a LAS file at all, just words".repeat(10),
        ),
    ];
    let mut names = Vec::new();
    for k in 0..20 {
        let (name, path) = match broken.iter().find(|b| b.0 == k) {
            Some((_, name, bytes)) => {
                let p = staging.join(name);
                std::fs::write(&p, bytes).expect("write broken");
                (name.to_string(), p)
            }
            None => (format!("scan{k:02}.ply"), f.small.clone()),
        };
        drop_scan(&path, &inbox, &name);
        names.push(name);
        std::thread::sleep(Duration::from_millis(20));
    }
    let scans = daemon.wait_for_scans(20, 600);
    let order: Vec<&str> = scans
        .iter()
        .map(|s| s["file_name"].as_str().unwrap_or(""))
        .collect();
    assert_eq!(
        order,
        names.iter().map(String::as_str).collect::<Vec<_>>(),
        "arrival order"
    );
    for s in &scans {
        let name = s["file_name"].as_str().unwrap_or("");
        let bad = broken.iter().any(|b| b.1 == name);
        assert_eq!(s["status"], if bad { "failed" } else { "done" }, "{s:#}");
        if bad {
            let q = data
                .path()
                .join("quarantine")
                .join(format!("{}-{name}", s["id"].as_str().unwrap_or("")));
            let reason = std::fs::read_to_string(q.with_file_name(format!(
                "{}.reason.txt",
                q.file_name().unwrap_or_default().to_string_lossy()
            )))
            .expect("reason file");
            assert!(reason.contains(name), "{reason}");
            assert!(s["error"].as_str().is_some_and(|e| !e.is_empty()));
        }
    }
    let done: Vec<i64> = scans
        .iter()
        .filter(|s| s["status"] == "done")
        .filter_map(|s| s["version"].as_i64())
        .collect();
    assert_eq!(
        done,
        (1..=17).collect::<Vec<_>>(),
        "each good scan one version, in order"
    );
    let peak = daemon.peak_rss_kib();
    let largest = std::fs::metadata(&f.small).map(|m| m.len()).unwrap_or(0);
    eprintln!(
        "peak RSS {} MiB over 20 scans; largest scan {} MiB",
        peak / 1024,
        largest >> 20
    );
    assert!(peak < 2 * 1024 * 1024, "peak RSS {peak} KiB");
}

fn malformed_requests_get_a_4xx_with_a_message_never_a_500(store: &StoreBackend) {
    let data = data_dir();
    let daemon = start(store, data.path(), &[]);
    let json = "application/json";
    let cases: Vec<(&str, &str, &str, &str)> = vec![
        ("POST", "/models/filter", "{", json),
        ("POST", "/models/filter", "[]", json),
        ("POST", "/models/filter", "{\"filters\": 3}", json),
        (
            "POST",
            "/models/filter",
            "{\"filters\": [{\"criterion\": \"colour\", \"value\": 1}]}",
            json,
        ),
        (
            "POST",
            "/models/filter",
            "{\"filters\": [{\"criterion\": \"length\", \"value\": \"long\"}]}",
            json,
        ),
        (
            "POST",
            "/models/filter",
            "{\"filters\": [{\"criterion\": \"length\", \"value\": -1, \"tolerance\": 0.1}]}",
            json,
        ),
        ("POST", "/models/filter", "{\"limit\": -5}", json),
        ("POST", "/models/filter", "{}", "text/plain"),
        ("POST", "/models/filter", "null", json),
        ("PUT", "/facilities/F-0001", "{}", json),
        ("PUT", "/facilities/F-0001", "{\"confirm\": \"yes\"}", json),
        ("PUT", "/facilities/F-0001", "not json", json),
        ("PUT", "/facilities/F-0001", "{\"model\": 7}", json),
        ("PUT", "/facilities/F-0001", "{\"colour\": \"red\"}", json),
        (
            "PUT",
            "/facilities/F-0001",
            "{\"world_from_model\": [[1,0,0]]}",
            json,
        ),
        (
            "PUT",
            "/facilities/F-0001",
            "{\"confirm\": true}",
            "text/plain",
        ),
        ("GET", "/scans/S-999999", "", json),
        ("GET", "/scans/nonsense", "", json),
        ("GET", "/layout", "", json),
        ("GET", "/layout?at=yesterday", "", json),
        ("GET", "/layout?at=S-000042", "", json),
        ("GET", "/layout?colour=red", "", json),
        ("GET", "/changes?since=last-week", "", json),
        ("GET", "/facilities/F-0001/history", "", json),
        ("GET", "/nowhere", "", json),
        ("DELETE", "/layout", "", json),
        ("POST", "/health", "{}", json),
        ("POST", "/scans", "some bytes", "application/octet-stream"),
        (
            "POST",
            "/scans?name=../../etc/passwd.ply",
            "some bytes",
            "application/octet-stream",
        ),
        (
            "POST",
            "/scans?name=hall.docx",
            "some bytes",
            "application/octet-stream",
        ),
        (
            "POST",
            "/scans?name=hall.ply",
            "",
            "application/octet-stream",
        ),
        (
            "POST",
            "/models?name=press.exe",
            "bytes",
            "application/octet-stream",
        ),
        (
            "POST",
            "/models?name=press.stl&unit=furlong",
            "bytes",
            "application/octet-stream",
        ),
        (
            "POST",
            "/models?name=press.stl",
            "solid nothing here",
            "application/octet-stream",
        ),
    ];
    for (method, path, body, ct) in &cases {
        let (status, v) = daemon.send(method, path, body, ct);
        assert!(
            (400..500).contains(&status),
            "{method} {path} {body:?}: {status} {v}"
        );
        assert!(
            v["error"].as_str().is_some_and(|m| m.len() > 5),
            "{method} {path}: no message: {v}"
        );
    }
    // An oversized JSON body and an oversized upload.
    let big = format!("{{\"tags\": [\"{}\"]}}", "x".repeat(2 << 20));
    let (status, v) = daemon.send("POST", "/models/filter", &big, json);
    assert_eq!(status, 413, "{v}");
    drop(daemon);
    let daemon = start(
        store,
        data.path(),
        &[("SCAN2TWIN_SERVER_MAX_UPLOAD_MB", "1")],
    );
    let (status, v) = daemon.send(
        "POST",
        "/scans?name=big.ply",
        &"x".repeat(3 << 20),
        "application/octet-stream",
    );
    assert_eq!(status, 413, "{v}");
    let (status, _) = daemon.get("/health");
    assert_eq!(
        status,
        200,
        "still up after {} bad requests",
        cases.len() + 2
    );
    assert!(
        std::fs::read_dir(data.path().join("uploads")).map_or(0, |d| d.count()) == 0,
        "no upload left behind"
    );
}

fn a_manual_model_change_shows_in_the_layout_and_history_and_survives_the_rescan(
    store: &StoreBackend,
) {
    let f = fixture();
    let data = data_dir();
    let daemon = start(store, data.path(), &[]);
    let inbox = data.path().join("inbox");
    drop_scan(&f.scan1, &inbox, "hall.ply");
    daemon.wait_for_scans(1, 300);
    let (_, layout) = daemon.get("/layout");
    let first = layout["placements"][0].clone();
    let id = first["facility"].as_str().unwrap_or("").to_string();
    let other = MODELS
        .iter()
        .map(|m| {
            Path::new(m)
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("")
        })
        .find(|m| *m != first["model"].as_str().unwrap_or(""))
        .unwrap_or("dumpster");
    let (status, edited) = daemon.send(
        "PUT",
        &format!("/facilities/{id}"),
        &format!("{{\"model\": \"{other}\"}}"),
        "application/json",
    );
    assert_eq!(status, 200, "{edited}");
    assert_eq!(edited["version"]["kind"], "manual");
    let (_, now) = daemon.get("/layout");
    let p = now["placements"]
        .as_array()
        .and_then(|a| a.iter().find(|p| p["facility"] == id.as_str()).cloned())
        .unwrap_or_default();
    assert_eq!(
        (p["model"].as_str(), p["confirmed"].as_bool()),
        (Some(other), Some(true)),
        "{p:#}"
    );
    let (_, h) = daemon.get(&format!("/facilities/{id}/history"));
    assert_eq!(h["history"].as_array().map(|a| a.len()), Some(2));
    let (_, changes) = daemon.get("/changes");
    assert!(
        changes.as_array().is_some_and(|c| c
            .iter()
            .any(|c| c["kind"] == "manual" && c["facility"] == id.as_str())),
        "{changes}"
    );
    // The rescan keeps the person's choice.
    drop_scan(&f.scan2, &inbox, "rescan.ply");
    daemon.wait_for_scans(2, 300);
    let (_, after) = daemon.get("/layout");
    assert_eq!(after["version"]["version"], 3);
    let p = after["placements"]
        .as_array()
        .and_then(|a| a.iter().find(|p| p["facility"] == id.as_str()).cloned());
    if let Some(p) = p {
        assert_eq!(p["model"].as_str(), Some(other), "{p:#}");
    }
}

/// A facility becomes a scanned model through the API (issue 17): the model
/// joins the library tagged `scanned`, the facility switches to it in a manual
/// version; a taken name and an unknown facility are refused.
fn a_facility_becomes_a_scanned_model_through_the_api(store: &StoreBackend) {
    let f = fixture();
    let data = data_dir();
    let daemon = start(store, data.path(), &[]);
    drop_scan(&f.scan1, &data.path().join("inbox"), "hall.ply");
    daemon.wait_for_scans(1, 300);
    let (_, layout) = daemon.get("/layout");
    let id = layout["placements"][0]["facility"]
        .as_str()
        .unwrap_or("")
        .to_string();
    let body = r#"{"name": "first_scanned"}"#;
    let path = format!("/facilities/{id}/scanned-model");
    let (status, made) = daemon.send("POST", &path, body, "application/json");
    assert_eq!(status, 201, "{made}");
    assert_eq!(made["model"]["name"], "first_scanned");
    assert!(made["points"].as_u64().unwrap_or(0) > 200, "{made}");
    assert_eq!(made["version"]["kind"], "manual");
    let (_, now) = daemon.get("/layout");
    let p = now["placements"]
        .as_array()
        .and_then(|a| a.iter().find(|p| p["facility"] == id.as_str()).cloned())
        .unwrap_or_default();
    assert_eq!(
        (p["model"].as_str(), p["confirmed"].as_bool()),
        (Some("first_scanned"), Some(true)),
        "{p:#}"
    );
    let (_, models) = daemon.get("/models");
    let m = models
        .as_array()
        .and_then(|a| a.iter().find(|m| m["name"] == "first_scanned").cloned())
        .unwrap_or_default();
    assert_eq!(m["tags"], serde_json::json!(["scanned"]), "{models}");
    let (status, again) = daemon.send("POST", &path, body, "application/json");
    assert_eq!(status, 400, "{again}");
    assert!(
        again["error"]
            .as_str()
            .unwrap_or("")
            .contains("already in the library"),
        "{again}"
    );
    let (status, none) = daemon.send(
        "POST",
        "/facilities/F-9999/scanned-model",
        r#"{"name": "x"}"#,
        "application/json",
    );
    assert_eq!(status, 404, "{none}");
}

/// The dashboard in a real headless browser (Chromium driven by playwright-core,
/// `tests/browser/dashboard.js`) against a daemon with tokens and protected
/// reads (issue 31): signed in as an editor it shows the facilities of a
/// processed scan, confirms one, moves to the next version by itself when
/// another scan is processed (live events over a fetch stream with the token),
/// and says "the layout changed while you were editing" on a 412; signed in as
/// a viewer it shows no edit control. A screenshot of each is taken
/// (`SCAN2TWIN_TEST_SHOTS=DIR` keeps them).
fn the_dashboard_signs_in_edits_and_follows_the_next_scan_with_tokens(store: &StoreBackend) {
    let Some(scripts) = common::browser::scripts("the dashboard test") else {
        return;
    };
    let f = fixture();
    let data = data_dir();
    let tokens = token_env();
    let env = [
        ("SCAN2TWIN_SERVER_TOKENS", tokens.as_str()),
        ("SCAN2TWIN_SERVER_PUBLIC_READS", "false"),
    ];
    let daemon = start(store, data.path(), &env);
    let (status, _) = daemon.get("/layout");
    assert_eq!(status, 401, "reads are protected");
    let inbox = data.path().join("inbox");
    drop_scan(&f.small, &inbox, "first.ply");
    let deadline = std::time::Instant::now() + Duration::from_secs(300);
    let viewer = |path: &str| -> Value {
        let r = common::daemon::client()
            .get(daemon.url(path))
            .header("Authorization", format!("Bearer {VIEWER_TOKEN}"))
            .send()
            .expect("GET");
        serde_json::from_str(&r.text().unwrap_or_default()).unwrap_or(Value::Null)
    };
    while viewer("/scans")
        .as_array()
        .is_none_or(|s| s.first().is_none_or(|s| s["status"] != "done"))
    {
        assert!(std::time::Instant::now() < deadline, "scan 1 never done");
        std::thread::sleep(Duration::from_millis(250));
    }
    let facilities = viewer("/layout")["placements"]
        .as_array()
        .map_or(0, |p| p.len());
    let shots = [
        data.path().join("dashboard-editor.png"),
        data.path().join("dashboard-viewer.png"),
    ];
    let page = daemon.base.trim_end_matches("/api/v1").to_string() + "/";
    let done = common::browser::run(
        &scripts,
        "dashboard.js",
        &[page.as_ref(), shots[0].as_ref(), shots[1].as_ref()],
        &[
            ("EDITOR_TOKEN", EDITOR_TOKEN),
            ("VIEWER_TOKEN", VIEWER_TOKEN),
        ],
        |line| {
            if line.starts_with("READY") {
                drop_scan(&f.small, &inbox, "second.ply");
            }
        },
    );
    // SCAN2TWIN_TEST_SHOTS=DIR keeps the screenshots there, to be looked at.
    common::browser::keep_shots(&shots);
    assert_eq!(done["first"].as_u64(), Some(facilities as u64), "{done}");
    assert_eq!(
        done["editor"], "signed in as planner-anna (editor)",
        "{done}"
    );
    assert_eq!(done["confirmed"], true, "the confirm button took: {done}");
    assert!(
        done["version"]
            .as_str()
            .is_some_and(|v| v.starts_with("v3 ")),
        "{done}"
    );
    assert_eq!(done["plan"], true, "the floor plan image loaded: {done}");
    assert!(
        done["stale"]
            .as_str()
            .is_some_and(|m| m.contains("the layout changed while you were editing")),
        "{done}"
    );
    assert_eq!(
        done["viewer"], "signed in as viewer-otto (viewer)",
        "{done}"
    );
    assert_eq!(
        done["viewer_controls"], 0,
        "a viewer sees no edit control: {done}"
    );
    assert_eq!(
        done["viewer_rows"].as_u64(),
        done["rows"].as_u64(),
        "{done}"
    );
    assert_eq!(
        done["errors"].as_array().map(|e| e.len()),
        Some(0),
        "{done}"
    );
    let (_, audit) = (0, viewer("/audit"));
    assert!(
        audit.as_array().is_some_and(|a| a
            .iter()
            .any(|r| r["action"] == "facility_edit" && r["by"] == "planner-anna")),
        "the browser's confirmation is recorded with its token's name: {audit}"
    );
    for shot in &shots {
        let png = std::fs::read(shot).expect("screenshot");
        assert!(
            png.len() > 10_000 && png.starts_with(b"\x89PNG"),
            "a real screenshot"
        );
        if let Some(dir) = std::env::var_os("SCAN2TWIN_SCREENSHOTS") {
            let name = shot.file_name().unwrap_or_default();
            let _ = std::fs::copy(shot, Path::new(&dir).join(name));
        }
    }
}

/// The editor's token of the tests that run the daemon with tokens.
const EDITOR_TOKEN: &str = "anna-editor-secret-77";
/// The viewer's.
const VIEWER_TOKEN: &str = "otto-viewer-secret-55";

/// `[[server.tokens]]` through the environment: an editor and a viewer, by digest.
fn token_env() -> String {
    let hex = common::tokens::sha256_hex;
    serde_json::json!([
        {"name": "planner-anna", "role": "editor", "token_sha256": hex(EDITOR_TOKEN)},
        {"name": "viewer-otto", "role": "viewer", "token_sha256": hex(VIEWER_TOKEN)},
    ])
    .to_string()
}

/// `PUT path` as the editor, with `If-Match` if given: status, ETag, body, seconds taken.
fn put_as_editor(
    daemon: &Daemon,
    path: &str,
    body: &str,
    if_match: Option<&str>,
) -> (u16, String, Value, f64) {
    let mut r = common::daemon::client()
        .put(daemon.url(path))
        .header("Authorization", format!("Bearer {EDITOR_TOKEN}"))
        .header("content-type", "application/json")
        .body(body.to_string());
    if let Some(tag) = if_match {
        r = r.header("If-Match", tag);
    }
    let t = std::time::Instant::now();
    let r = r.send().expect("PUT");
    let secs = t.elapsed().as_secs_f64();
    let status = r.status().as_u16();
    let etag = r
        .headers()
        .get("etag")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    let body = serde_json::from_str(&r.text().unwrap_or_default()).unwrap_or(Value::Null);
    (status, etag, body, secs)
}

fn placement_of(layout: &Value, id: &str) -> Option<Value> {
    layout["placements"]
        .as_array()
        .and_then(|a| a.iter().find(|p| p["facility"] == id).cloned())
}

/// Issue 31: an edit sent while a scan is processed answers at once and
/// survives the scan's commit (rebased onto its result); an edit of a facility
/// the scan removed becomes an `edit_dropped` event; a stale `If-Match` is 412;
/// an edit without one made on an old view applies to the newest layout.
fn an_edit_during_a_scan_answers_at_once_and_survives_the_scans_commit(store: &StoreBackend) {
    let f = fixture();
    let data = data_dir();
    let tokens = token_env();
    let daemon = start(store, data.path(), &[("SCAN2TWIN_SERVER_TOKENS", &tokens)]);
    let inbox = data.path().join("inbox");
    drop_scan(&f.scan1, &inbox, "hall.ply");
    daemon.wait_for_scans(1, 300);
    let (_, v1) = daemon.get("/layout");
    let v1_placements = v1["placements"].as_array().cloned().unwrap_or_default();
    // The facility the rescan removes (truth), and one it keeps.
    let truth = json_file(&f.scan2.with_file_name("rescan.changes.json"));
    let removed_truth = truth["changes"]
        .as_array()
        .and_then(|c| c.iter().find(|c| c["kind"] == "removed").cloned())
        .expect("the rescan removes a machine");
    let removed = facility_at(
        &v1_placements,
        &removed_truth["model"],
        translation(&removed_truth["before"]),
    )
    .expect("the removed machine's facility");
    let kept = truth["changes"].as_array().map_or(Vec::new(), |c| {
        c.iter()
            .filter_map(|c| facility_at(&v1_placements, &c["model"], translation(&c["before"])))
            .collect::<Vec<_>>()
    });
    let id = v1_placements
        .iter()
        .filter_map(|p| p["facility"].as_str())
        .find(|id| !kept.iter().any(|k| k == id))
        .expect("a facility the rescan leaves alone")
        .to_string();

    drop_scan(&f.scan2, &inbox, "rescan.ply");
    let deadline = std::time::Instant::now() + Duration::from_secs(120);
    while daemon.get("/scans/S-000002").1["status"] != "processing" {
        assert!(
            std::time::Instant::now() < deadline,
            "scan 2 never processing"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let body = r#"{"name": "press-A", "confirm": true}"#;
    let (status, etag, edited, secs) =
        put_as_editor(&daemon, &format!("/facilities/{id}"), body, None);
    eprintln!("PUT during scan 2: {status} in {secs:.3} s");
    assert_eq!(status, 200, "{edited}");
    assert!(secs < 2.0, "the edit waited {secs:.2} s behind the scan");
    assert_eq!(
        (etag.as_str(), edited["version"]["by"].as_str()),
        ("\"v2\"", Some("planner-anna"))
    );
    let (_, scan2) = daemon.get("/scans/S-000002");
    assert_eq!(
        scan2["status"], "processing",
        "the edit was committed while scan 2 ran"
    );
    let (status, _, gone, _) = put_as_editor(
        &daemon,
        &format!("/facilities/{removed}"),
        r#"{"name": "gone-B"}"#,
        None,
    );
    assert_eq!(status, 200, "{gone}");

    let scans = daemon.wait_for_scans(2, 300);
    assert!(scans.iter().all(|s| s["status"] == "done"), "{scans:#?}");
    let (_, now) = daemon.get("/layout");
    assert_eq!(
        (
            now["version"]["version"].as_i64(),
            now["version"]["kind"].as_str(),
            now["scan"]["id"].as_str()
        ),
        (Some(4), Some("scan"), Some("S-000002")),
        "{}",
        now["version"]
    );
    let p = placement_of(&now, &id).expect("the edited facility is in scan 2's layout");
    assert_eq!(
        (p["name"].as_str(), p["confirmed"].as_bool()),
        (Some("press-A"), Some(true)),
        "{p:#}"
    );
    assert!(
        placement_of(&now, &removed).is_none(),
        "the rescan removed {removed}"
    );
    // "v2, v3" when scan 2 read its previous layout before the first edit;
    // "v3" when it read it just after (it was already `processing`): either
    // way the first edit is in the layout, as the name above shows.
    let note = now["version"]["note"].as_str().unwrap_or("");
    let rebased = note.contains("rebased onto manual edits v2, v3")
        || note.contains("rebased onto manual edits v3");
    assert!(rebased && note.contains(&removed), "{note}");
    let (_, h) = daemon.get(&format!("/facilities/{id}/history"));
    // Every version holds it: scan 1, the two edits (v3 renamed the removed
    // one), scan 2; the name shows from the first edit on.
    let kinds: Vec<(i64, &str, Option<&str>, Option<&str>)> =
        h["history"].as_array().map_or(Vec::new(), |a| {
            a.iter()
                .map(|e| {
                    let v = &e["version"];
                    (
                        v["version"].as_i64().unwrap_or(0),
                        v["kind"].as_str().unwrap_or(""),
                        v["by"].as_str(),
                        e["placement"]["name"].as_str(),
                    )
                })
                .collect()
        });
    let anna = Some("planner-anna");
    let named = Some("press-A");
    assert_eq!(
        kinds,
        vec![
            (1, "scan", None, None),
            (2, "manual", anna, named),
            (3, "manual", anna, named),
            (4, "scan", None, named)
        ],
        "{h:#}"
    );
    let (_, audit) = daemon.get("/audit");
    let dropped = audit
        .as_array()
        .and_then(|a| a.iter().find(|r| r["action"] == "edit_dropped").cloned());
    let dropped = dropped.expect("the dropped edit is in the audit trail");
    assert_eq!(
        (dropped["target"].as_str(), dropped["by"].as_str()),
        (Some(removed.as_str()), Some("planner-anna"))
    );

    // A stale If-Match: 412 with the current version; without one, the newest.
    let (status, etag, stale, _) = put_as_editor(
        &daemon,
        &format!("/facilities/{id}"),
        r#"{"name": "press-B"}"#,
        Some("\"v1\""),
    );
    assert_eq!((status, etag.as_str()), (412, "\"v4\""), "{stale}");
    assert_eq!(stale["current"]["version"], 4);
    assert!(
        stale["error"]
            .as_str()
            .unwrap_or("")
            .contains("the layout changed while you were editing"),
        "{stale}"
    );
    let (status, _, fresh, _) = put_as_editor(
        &daemon,
        &format!("/facilities/{id}"),
        r#"{"name": "press-B"}"#,
        Some("\"v4\""),
    );
    assert_eq!(status, 200, "{fresh}");
    let p = placement_of(&fresh, &id).unwrap_or_default();
    assert_eq!(
        (p["name"].as_str(), p["confirmed"].as_bool()),
        (Some("press-B"), Some(true))
    );
    assert_eq!(fresh["scan"]["id"], "S-000002", "built on scan 2's result");
}

/// Whether change `c` reports a true change of `kind`: an arrival is first
/// `appeared` (pending until a second scan sees it), later `added`.
fn reported_as(c: &serde_json::Value, kind: &str) -> bool {
    c["kind"] == kind || (kind == "added" && c["kind"] == "appeared")
}
