//! Several daemons on one queue (issue 32 items 3 and 4), the real binary on
//! port 0, as a fleet runs them: two `serve` processes, each with its own data
//! folder, on one PostgreSQL store and one PostgreSQL model library (its files
//! in a shared folder). Six scans — each of three sites' first scan and its
//! rescan — are dropped at once into the sites' inboxes, which the first
//! daemon watches (the fleet's intake); both daemons take scans from the one
//! queue through leases. Every layout is right against the simulator's truth,
//! each site's versions follow arrival order, and no scan is processed twice.
//! Then the daemon holding a seventh scan (uploaded to the second daemon) is
//! killed (`kill -9`) mid-scan and the other takes the scan over when its lease
//! expires. The second daemon runs two worker tasks (`[worker] count = 2`).
//! Both daemons carry the same webhook: the receiver gets each `scan_done`
//! once, never one event twice at the same time (the outbox is drained under
//! a lease on the receiver, `crates/store/src/deliveries.rs`).
//!
//! PostgreSQL only (one SQLite file is not shared between hosts): without
//! `SCAN2TWIN_TEST_PG_URL` the test prints "skipped: …" and returns
//! (`scripts/postgres run -- cargo test --no-default-features --test workers`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::daemon::{client, Daemon};
use common::webhooks::Receiver;
use scan2twin::library::{testing::TestDatabase as LibraryDatabase, ImportSettings};
use scan2twin::store::testing::TestDatabase;
use serde_json::Value;

const SITES: [&str; 3] = ["hall-a", "hall-b", "hall-c"];

/// Uploads `file` as `name` to `site` through `daemon`; the new scan's id.
fn upload(daemon: &Daemon, site: &str, file: &Path, name: &str) -> String {
    let r = client()
        .post(daemon.url(&format!("/sites/{site}/scans?name={name}")))
        .header("content-type", "application/octet-stream")
        .body(std::fs::read(file).unwrap())
        .send()
        .unwrap();
    let status = r.status();
    let body: Value = serde_json::from_str(&r.text().unwrap()).unwrap();
    assert!(status.is_success(), "upload {name}: {status} {body}");
    body["id"].as_str().unwrap().to_string()
}

/// `site`'s scans as `daemon` answers them, without the read's `progress`
/// (which only the daemon that read the file knows).
fn scans(daemon: &Daemon, site: &str) -> Vec<Value> {
    let (status, rows) = daemon.get(&format!("/sites/{site}/scans"));
    assert_eq!(status, 200, "{rows}");
    let mut rows = rows.as_array().cloned().unwrap_or_default();
    for r in &mut rows {
        r.as_object_mut().map(|o| o.remove("progress"));
    }
    rows
}

/// Drops each `(site, file, name)` into `intake`'s inbox of that site at
/// once: all copied in as `NAME.part` first, then renamed in the order given.
fn drop_at_once(intake: &Path, scans: &[(&str, &Path, &str)]) {
    let parts: Vec<(std::path::PathBuf, std::path::PathBuf)> = scans
        .iter()
        .map(|(site, file, name)| {
            let inbox = intake.join("inbox").join(site);
            std::fs::create_dir_all(&inbox).unwrap();
            let part = inbox.join(format!("{name}.part"));
            std::fs::copy(file, &part).unwrap();
            (part, inbox.join(name))
        })
        .collect();
    for (part, name) in parts {
        std::fs::rename(part, name).unwrap();
    }
}

/// The PostgreSQL model library of the halls fixture's three models, its
/// files in `files` (the folder every worker mounts); `None` when skipped.
fn fleet_library(test: &str, files: &Path) -> Option<LibraryDatabase> {
    let lib = LibraryDatabase::create(test, files.to_path_buf()).expect("a library database")?;
    let models = [
        "ariac/assembly_table.stl",
        "gazebo/dumpster.stl",
        "gazebo/control_console.stl",
    ]
    .map(|m| common::data(&format!("models/{m}")));
    let mut library = lib.location().open().unwrap();
    for o in library.import(&models, &ImportSettings::default(), |_| {}) {
        o.result.unwrap();
    }
    Some(lib)
}

/// Asserts that `site`'s layout after scan `id` holds the machines of `gt`
/// (a `…gt.json`), each right.
fn assert_layout_right(daemon: &Daemon, site: &str, id: &str, gt: &Path) {
    let (status, layout) = daemon.get(&format!("/sites/{site}/layout?at={id}"));
    assert_eq!(status, 200, "{layout}");
    let placements = layout["placements"].as_array().cloned().unwrap_or_default();
    let (missed, extra) = common::truth::wrong_in(&placements, gt);
    assert!(
        missed.is_empty() && extra.is_empty(),
        "{site} after {id}: wrong {missed:?}, not true {extra:?}"
    );
}

/// Polls until every scan of all sites is done or failed (at most `secs`).
fn wait_all_finished(daemon: &Daemon, n: usize, secs: u64) -> Vec<Value> {
    let deadline = Instant::now() + Duration::from_secs(secs);
    loop {
        let all: Vec<Value> = SITES.iter().flat_map(|s| scans(daemon, s)).collect();
        let finished = all
            .iter()
            .filter(|s| matches!(s["status"].as_str(), Some("done" | "failed")))
            .count();
        if finished >= n {
            return all;
        }
        assert!(
            Instant::now() < deadline,
            "not finished in {secs} s: {all:#?}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Waits (at most `secs`) until the receiver got `n` distinct events, then a
/// moment more for any second copy; every request's event id.
fn wait_delivered(receiver: &Receiver, n: usize, secs: u64) -> Vec<String> {
    let deadline = Instant::now() + Duration::from_secs(secs);
    loop {
        let ids = receiver.ids();
        let distinct: std::collections::BTreeSet<&String> = ids.iter().collect();
        if distinct.len() >= n {
            std::thread::sleep(Duration::from_millis(1500));
            return receiver.ids();
        }
        assert!(
            Instant::now() < deadline,
            "{n} events not delivered in {secs} s: {ids:?}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The pid in a worker's name (`host:pid:index`).
fn pid_of(worker: &str) -> u32 {
    let mut parts = worker.rsplit(':');
    let _index = parts.next();
    parts.next().and_then(|p| p.parse().ok()).expect(worker)
}

/// Two daemons, one PostgreSQL store and library, the fleet's environment.
struct Fleet {
    daemons: Vec<Daemon>,
    receiver: Receiver,
    _dirs: Vec<tempfile::TempDir>,
    _store: TestDatabase,
    _library: LibraryDatabase,
    _files: tempfile::TempDir,
}

/// Starts the fleet for `test`; `None` without PostgreSQL.
fn start_fleet(test: &str) -> Option<Fleet> {
    let store = TestDatabase::create(test).expect("a test database")?;
    let files = tempfile::tempdir().unwrap();
    let library = fleet_library(test, files.path())?;
    let sites = serde_json::json!(SITES.map(|s| serde_json::json!({ "id": s }))).to_string();
    // Each POST held 200 ms, so two senders of one event would overlap.
    let receiver = Receiver::start(Duration::from_millis(200));
    let hooks = serde_json::json!([{"url": receiver.url, "events": ["scan_done"]}]).to_string();
    let files_text = files.path().display().to_string();
    let env = [
        ("SCAN2TWIN_STORE_URL", store.url_text()),
        ("SCAN2TWIN_LIBRARY_URL", library.url_text()),
        ("SCAN2TWIN_LIBRARY_FILES", files_text.as_str()),
        ("SCAN2TWIN_SITES", sites.as_str()),
        ("SCAN2TWIN_INBOX_STABLE_MS", "300"),
        ("SCAN2TWIN_WORKER_LEASE_SECS", "3"),
        ("SCAN2TWIN_WORKER_RENEW_EVERY_SECS", "0.5"),
        ("SCAN2TWIN_WEBHOOKS", hooks.as_str()),
        ("SCAN2TWIN_DELIVERY_TIMEOUT_SECS", "1"),
    ];
    let dirs: Vec<tempfile::TempDir> = (0..2).map(|_| tempfile::tempdir().unwrap()).collect();
    // The second daemon runs two worker tasks (`[worker] count`).
    let daemons = dirs
        .iter()
        .enumerate()
        .map(|(k, d)| {
            let count = (k + 1).to_string();
            let mut env = env.to_vec();
            env.push(("SCAN2TWIN_WORKER_COUNT", count.as_str()));
            Daemon::start(d.path(), &env)
        })
        .collect();
    Some(Fleet {
        daemons,
        receiver,
        _dirs: dirs,
        _store: store,
        _library: library,
        _files: files,
    })
}

#[test]
fn two_daemons_on_one_postgres_share_the_queue_and_take_over_a_killed_ones_scan() {
    let started = Instant::now();
    let Some(mut fleet) = start_fleet("two_daemons_on_one_postgres_share_the_queue") else {
        return;
    };
    let f = common::halls::fixture();
    let (hall, rescans) = (&f.scans[0], [&f.scans[1], &f.scans[2], &f.scans[1]]);
    // Six scans at once: every site's first scan, then every site's rescan.
    let mut dropped: Vec<(&str, &Path, &str)> =
        SITES.map(|s| (s, hall.as_path(), "first.ply")).to_vec();
    dropped.extend((0..3).map(|k| (SITES[k], rescans[k].as_path(), "rescan.ply")));
    drop_at_once(&fleet.daemons[0].data, &dropped);
    let all = wait_all_finished(&fleet.daemons[1], 6, 240);
    let pids: Vec<u32> = fleet.daemons.iter().map(|d| d.child.id()).collect();
    for (k, site) in SITES.iter().enumerate() {
        let rows = scans(&fleet.daemons[0], site);
        assert_eq!(
            rows,
            scans(&fleet.daemons[1], site),
            "both daemons read one store"
        );
        let names: Vec<&str> = rows
            .iter()
            .map(|r| r["file_name"].as_str().unwrap())
            .collect();
        assert_eq!(names, ["first.ply", "rescan.ply"], "{rows:#?}");
        for r in &rows {
            assert_eq!(r["status"], "done", "{r:#}");
            assert_eq!(r["attempts"], 1, "processed exactly once: {r:#}");
            let worker = r["worker"].as_str().expect("the worker is in the row");
            assert!(pids.contains(&pid_of(worker)), "{worker} is neither daemon");
        }
        let versions: Vec<i64> = rows
            .iter()
            .map(|r| r["version"].as_i64().unwrap())
            .collect();
        assert!(
            versions[0] < versions[1],
            "{site}: versions out of arrival order: {versions:?}"
        );
        let (status, history) = fleet.daemons[0].get(&format!("/sites/{site}/layout/versions"));
        assert_eq!(status, 200, "{history}");
        assert_eq!(
            history.as_array().map(Vec::len),
            Some(2),
            "one version per scan: {history:#}"
        );
        let id = |r: &Value| r["id"].as_str().unwrap().to_string();
        let truth = |scan: &Path| scan.with_extension("gt.json");
        assert_layout_right(&fleet.daemons[1], site, &id(&rows[0]), &truth(hall));
        assert_layout_right(&fleet.daemons[0], site, &id(&rows[1]), &truth(rescans[k]));
    }
    let workers: std::collections::BTreeSet<&str> =
        all.iter().filter_map(|r| r["worker"].as_str()).collect();
    eprintln!("workers that processed the six scans: {workers:?}");
    // Both daemons send the outbox: each scan_done reaches the receiver once.
    let ids = wait_delivered(&fleet.receiver, 6, 60);
    assert_eq!(
        ids.len(),
        6,
        "each scan_done once, not once per daemon: {ids:?}"
    );
    assert!(
        fleet.receiver.overlapping().is_empty(),
        "{:?}",
        fleet.receiver.overlapping()
    );

    // A seventh scan, uploaded to the second daemon; the one holding it is killed mid-scan.
    let again = upload(&fleet.daemons[1], SITES[2], rescans[1], "again.ply");
    let holder = wait_processing(&fleet.daemons[0], SITES[2], &again);
    let killed = pids.iter().position(|p| *p == holder).unwrap();
    fleet.daemons[killed].kill();
    let survivor = &fleet.daemons[1 - killed];
    let all = wait_all_finished(survivor, 7, 60);
    let taken = all.iter().find(|r| r["id"] == again.as_str()).unwrap();
    assert_eq!(taken["status"], "done", "{taken:#}");
    assert_eq!(taken["attempts"], 2, "taken over once: {taken:#}");
    assert_eq!(pid_of(taken["worker"].as_str().unwrap()), pids[1 - killed]);
    let (_, versions) = survivor.get(&format!("/sites/{}/layout/versions", SITES[2]));
    assert_eq!(versions.as_array().map(Vec::len), Some(3), "{versions:#}");
    assert_layout_right(
        survivor,
        SITES[2],
        &again,
        &rescans[1].with_extension("gt.json"),
    );
    // The survivor sends the seventh scan's scan_done (the killed one had
    // nothing left to send): seven events, each once.
    let ids = wait_delivered(&fleet.receiver, 7, 60);
    assert_eq!(ids.len(), 7, "{ids:?}");
    assert!(
        fleet.receiver.overlapping().is_empty(),
        "{:?}",
        fleet.receiver.overlapping()
    );
    eprintln!("workers test took {:.1} s", started.elapsed().as_secs_f64());
}

/// Waits (at most 30 s) until scan `id` of `site` is being processed; the
/// pid of the daemon holding it.
fn wait_processing(daemon: &Daemon, site: &str, id: &str) -> u32 {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let row = scans(daemon, site).pop().unwrap();
        assert_eq!(row["id"].as_str(), Some(id));
        if row["status"] == "processing" {
            return pid_of(row["worker"].as_str().unwrap());
        }
        assert_eq!(
            row["status"], "queued",
            "finished before it could be killed: {row:#}"
        );
        assert!(Instant::now() < deadline, "never processing: {row:#}");
        std::thread::sleep(Duration::from_millis(20));
    }
}
