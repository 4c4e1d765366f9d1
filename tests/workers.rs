//! Several daemons on one queue (issue 32 item 4), the real binary on port 0:
//! two `serve` processes, each with its own data folder, on one PostgreSQL
//! store share the queue through leases — four scans of two sites, uploaded
//! to either daemon, are each processed exactly once, each site's in arrival
//! order; then the daemon holding a fifth scan (of a third site) is killed
//! (`kill -9`) mid-scan and the other takes the scan over when its lease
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

/// Polls until every scan of both sites is done or failed (at most `secs`).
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

#[test]
fn two_daemons_on_one_postgres_share_the_queue_and_take_over_a_killed_ones_scan() {
    let test = "two_daemons_on_one_postgres_share_the_queue";
    let Some(pg) = TestDatabase::create(test).expect("a test database") else {
        return;
    };
    let started = Instant::now();
    let f = common::halls::fixture();
    let sites =
        serde_json::json!([{"id": SITES[0]}, {"id": SITES[1]}, {"id": SITES[2]}]).to_string();
    // Each POST held 200 ms, so two senders of one event would overlap.
    let receiver = Receiver::start(Duration::from_millis(200));
    let hooks = serde_json::json!([{"url": receiver.url, "events": ["scan_done"]}]).to_string();
    let env = [
        ("SCAN2TWIN_STORE_URL", pg.url_text()),
        ("SCAN2TWIN_SITES", sites.as_str()),
        ("SCAN2TWIN_WORKER_LEASE_SECS", "3"),
        ("SCAN2TWIN_WORKER_RENEW_EVERY_SECS", "0.5"),
        ("SCAN2TWIN_WEBHOOKS", hooks.as_str()),
        ("SCAN2TWIN_DELIVERY_TIMEOUT_SECS", "1"),
    ];
    let dirs: Vec<tempfile::TempDir> = (0..2).map(|_| tempfile::tempdir().unwrap()).collect();
    // The second daemon runs two worker tasks (`[worker] count`).
    let mut daemons: Vec<Daemon> = dirs
        .iter()
        .enumerate()
        .map(|(k, d)| {
            std::fs::copy(&f.library, d.path().join("library.sqlite")).unwrap();
            let count = (k + 1).to_string();
            let mut env = env.to_vec();
            env.push(("SCAN2TWIN_WORKER_COUNT", count.as_str()));
            Daemon::start(d.path(), &env)
        })
        .collect();

    // Four scans, two per site (the hall, then the same hall again: a rescan
    // without changes is the quickest), two uploaded to each daemon.
    let hall = &f.scans[0];
    let a1 = upload(&daemons[0], SITES[0], hall, "a1.ply");
    let b1 = upload(&daemons[1], SITES[1], hall, "b1.ply");
    let a2 = upload(&daemons[1], SITES[0], hall, "a2.ply");
    let b2 = upload(&daemons[0], SITES[1], hall, "b2.ply");
    let all = wait_all_finished(&daemons[1], 4, 120);
    let pids: Vec<u32> = daemons.iter().map(|d| d.child.id()).collect();
    for (site, first, second) in [(SITES[0], &a1, &a2), (SITES[1], &b1, &b2)] {
        let rows = scans(&daemons[0], site);
        assert_eq!(
            rows,
            scans(&daemons[1], site),
            "both daemons read one store"
        );
        let ids: Vec<&str> = rows.iter().map(|r| r["id"].as_str().unwrap()).collect();
        assert_eq!(ids, [first.as_str(), second.as_str()], "{rows:#?}");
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
        let (status, history) = daemons[0].get(&format!("/sites/{site}/layout/versions"));
        assert_eq!(status, 200, "{history}");
        assert_eq!(
            history.as_array().map(Vec::len),
            Some(2),
            "one version per scan: {history:#}"
        );
    }
    let workers: std::collections::BTreeSet<&str> =
        all.iter().filter_map(|r| r["worker"].as_str()).collect();
    eprintln!("workers that processed the four scans: {workers:?}");
    // Both daemons send the outbox: each scan_done reaches the receiver once.
    let ids = wait_delivered(&receiver, 4, 60);
    assert_eq!(
        ids.len(),
        4,
        "each scan_done once, not once per daemon: {ids:?}"
    );
    assert!(
        receiver.overlapping().is_empty(),
        "{:?}",
        receiver.overlapping()
    );

    // A fifth scan, of a third site; the daemon that holds it is killed mid-scan.
    let c1 = upload(&daemons[0], SITES[2], hall, "c1.ply");
    let deadline = Instant::now() + Duration::from_secs(30);
    let holder = loop {
        let row = scans(&daemons[0], SITES[2]).pop().unwrap();
        assert_eq!(row["id"].as_str(), Some(c1.as_str()));
        if row["status"] == "processing" {
            break pid_of(row["worker"].as_str().unwrap());
        }
        assert_eq!(
            row["status"], "queued",
            "finished before it could be killed: {row:#}"
        );
        assert!(Instant::now() < deadline, "never processing: {row:#}");
        std::thread::sleep(Duration::from_millis(20));
    };
    let killed = pids.iter().position(|p| *p == holder).unwrap();
    daemons[killed].kill();
    let survivor = &daemons[1 - killed];
    let all = wait_all_finished(survivor, 5, 60);
    let taken = all.iter().find(|r| r["id"] == c1.as_str()).unwrap();
    assert_eq!(taken["status"], "done", "{taken:#}");
    assert_eq!(taken["attempts"], 2, "taken over once: {taken:#}");
    assert_eq!(pid_of(taken["worker"].as_str().unwrap()), pids[1 - killed]);
    let (_, versions) = survivor.get(&format!("/sites/{}/layout/versions", SITES[2]));
    assert_eq!(versions.as_array().map(Vec::len), Some(1), "{versions:#}");
    // The survivor sends the fifth scan's scan_done (the killed one had
    // nothing left to send): five events, each once.
    let ids = wait_delivered(&receiver, 5, 60);
    assert_eq!(ids.len(), 5, "{ids:?}");
    assert!(
        receiver.overlapping().is_empty(),
        "{:?}",
        receiver.overlapping()
    );
    eprintln!("workers test took {:.1} s", started.elapsed().as_secs_f64());
}
