//! Fleet throughput benchmark (issue 32; prints figures):
//! `scripts/postgres run -- cargo bench --no-default-features --bench fleet`.
//!
//! The fleet's setup on this machine: the real release binary, the store and
//! the model library on one PostgreSQL (the library's files in a shared
//! folder), three sites. Six scans — each site's first scan of a simulated
//! 30 × 20 m hall with 8 machines (4 stations at 0.2°, ~5 M points), then its
//! rescan with changes — are dropped into the three inboxes at once, and the
//! same six again for each way of running the workers:
//! - one daemon with one worker task;
//! - one daemon with two worker tasks (`[worker] count = 2`);
//! - two daemons with one worker each (two `serve` processes, one queue).
//!
//! Printed per run: the time from each scan's arrival (its rename into the
//! inbox) to its layout answering `GET /sites/{site}/layout?at=S-…`, the
//! makespan and scans per hour, the processing time per scan (the row's
//! `timings.total`), and how much the database and the scan folders grew.
//! Then the paper estimate for 30 sites scanned nightly, from those figures.
//! Without `SCAN2TWIN_TEST_PG_URL` (what `scripts/postgres run` sets) it
//! prints "skipped" and stops.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_scan2twin");
const SITES: [&str; 3] = ["hall-a", "hall-b", "hall-c"];

/// One `serve` process of the bench.
struct Daemon(common::serve::Serve);

impl Daemon {
    fn start(data: &Path, env: &[(&str, String)]) -> Daemon {
        Daemon(common::serve::Serve::start(data, env))
    }

    fn data(&self) -> &Path {
        &self.0.data
    }

    fn get(&self, path: &str) -> Option<Value> {
        let r = reqwest::blocking::get(format!("{}{path}", self.0.base)).ok()?;
        if !r.status().is_success() {
            return None;
        }
        serde_json::from_str(&r.text().ok()?).ok()
    }

    /// Waits (at most 300 s) until `/readyz` answers 200: the bank is warm.
    fn wait_ready(&self) {
        let deadline = Instant::now() + Duration::from_secs(300);
        while self.get("/readyz").is_none() {
            assert!(Instant::now() < deadline, "{} never ready", self.0.base);
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

/// A way of running the workers: daemons, worker tasks in each.
struct Setup {
    name: &'static str,
    daemons: usize,
    workers_each: usize,
}

const SETUPS: [Setup; 3] = [
    Setup {
        name: "1 daemon × 1 worker",
        daemons: 1,
        workers_each: 1,
    },
    Setup {
        name: "1 daemon × 2 workers",
        daemons: 1,
        workers_each: 2,
    },
    Setup {
        name: "2 daemons × 1 worker",
        daemons: 2,
        workers_each: 1,
    },
];

/// What one run measured.
struct Run {
    /// Arrival → layout queryable, per scan, seconds (arrival order).
    latency_s: Vec<f64>,
    makespan_s: f64,
    /// `timings.total_secs` per scan, seconds.
    processing_s: Vec<f64>,
    db_growth_bytes: i64,
    scan_bytes: u64,
    workers_used: usize,
}

/// `SELECT pg_database_size(…)` of the database `url` names, through `psql`.
fn database_bytes(url: &str) -> i64 {
    let out = Command::new("psql")
        .args([url, "-tAc", "SELECT pg_database_size(current_database())"])
        .output()
        .expect("psql (scripts/postgres puts it on PATH)");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).trim().parse().unwrap()
}

/// Bytes of every file below `dir`.
fn folder_bytes(dir: &Path) -> u64 {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    entries
        .filter_map(Result::ok)
        .map(|e| match e.file_type() {
            Ok(t) if t.is_dir() => folder_bytes(&e.path()),
            _ => e.metadata().map(|m| m.len()).unwrap_or(0),
        })
        .sum()
}

/// Drops the first scan then the rescan into each site's inbox of `intake`
/// (copied as `.part` first, then all renamed at once); the arrival instants
/// in drop order, with the site and file name.
fn drop_all(intake: &Daemon, scans: &[PathBuf; 2]) -> Vec<(&'static str, String, Instant)> {
    let mut parts = Vec::new();
    for (k, scan) in scans.iter().enumerate() {
        for site in SITES {
            let inbox = intake.data().join("inbox").join(site);
            std::fs::create_dir_all(&inbox).unwrap();
            let name = format!("scan-{}.ply", k + 1);
            let part = inbox.join(format!("{name}.part"));
            std::fs::copy(scan, &part).unwrap();
            parts.push((site, name, part));
        }
    }
    parts
        .into_iter()
        .map(|(site, name, part)| {
            std::fs::rename(&part, part.with_extension("")).unwrap();
            (site, name, Instant::now())
        })
        .collect()
}

/// Polls until each dropped scan's layout answers (at most 900 s); the
/// seconds from arrival to that, in drop order, and the scans' rows.
fn wait_queryable(d: &Daemon, dropped: &[(&str, String, Instant)]) -> (Vec<f64>, Vec<Value>) {
    let mut latency: Vec<Option<f64>> = vec![None; dropped.len()];
    let deadline = Instant::now() + Duration::from_secs(900);
    loop {
        // Each site's scans once per poll, not once per scan.
        let lists: Vec<Value> = SITES
            .iter()
            .map(|site| {
                d.get(&format!("/api/v1/sites/{site}/scans"))
                    .unwrap_or_default()
            })
            .collect();
        let mut rows = Vec::new();
        for (k, (site, name, arrived)) in dropped.iter().enumerate() {
            let Some(list) = SITES.iter().position(|s| s == site).map(|i| &lists[i]) else {
                continue;
            };
            let Some(row) = list
                .as_array()
                .and_then(|l| l.iter().find(|r| r["file_name"] == name.as_str()))
                .cloned()
            else {
                continue;
            };
            assert_ne!(row["status"], "failed", "{row:#}");
            if latency[k].is_none() && row["status"] == "done" {
                let at = format!(
                    "/api/v1/sites/{site}/layout?at={}",
                    row["id"].as_str().unwrap()
                );
                if d.get(&at).is_some() {
                    latency[k] = Some(arrived.elapsed().as_secs_f64());
                }
            }
            rows.push(row);
        }
        if latency.iter().all(Option::is_some) {
            return (latency.into_iter().flatten().collect(), rows);
        }
        assert!(
            Instant::now() < deadline,
            "not all done in 900 s: {rows:#?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// One run of `setup` on a fresh store database: start, drop, wait, measure.
fn run(setup: &Setup, scans: &[PathBuf; 2], env: &[(&str, String)], scratch: &Path) -> Run {
    let test = format!("bench_fleet_{}x{}", setup.daemons, setup.workers_each);
    let pg = scan2twin::store::testing::TestDatabase::create(&test)
        .expect("a store database")
        .expect("SCAN2TWIN_TEST_PG_URL");
    let mut env = env.to_vec();
    env.push(("SCAN2TWIN_STORE_URL", pg.url_text().to_string()));
    env.push(("SCAN2TWIN_WORKER_COUNT", setup.workers_each.to_string()));
    let daemons: Vec<Daemon> = (0..setup.daemons)
        .map(|k| {
            let data = scratch.join(format!("{test}-{k}"));
            std::fs::create_dir_all(&data).unwrap();
            Daemon::start(&data, &env)
        })
        .collect();
    daemons.iter().for_each(Daemon::wait_ready);
    let db_before = database_bytes(pg.url_text());
    let dropped = drop_all(&daemons[0], scans);
    let (latency_s, rows) = wait_queryable(&daemons[0], &dropped);
    let db_growth_bytes = database_bytes(pg.url_text()) - db_before;
    let processing_s = rows
        .iter()
        .map(|r| {
            let t = &r["timings"];
            t["total_secs"]
                .as_f64()
                .or(t["total"].as_f64())
                .unwrap_or(f64::NAN)
        })
        .collect();
    let workers: std::collections::BTreeSet<&str> =
        rows.iter().filter_map(|r| r["worker"].as_str()).collect();
    let scan_bytes = daemons
        .iter()
        .map(|d| folder_bytes(&d.data().join("scans")))
        .sum();
    Run {
        makespan_s: latency_s.iter().copied().fold(0.0, f64::max),
        latency_s,
        processing_s,
        db_growth_bytes,
        scan_bytes,
        workers_used: workers.len(),
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// The two scans every site gets: a simulated hall and its rescan.
fn simulate(lib: &Path, dir: &Path) -> [PathBuf; 2] {
    let (scan1, scan2) = (dir.join("hall.ply"), dir.join("rescan.ply"));
    let s = |p: &Path| p.display().to_string();
    common::run_scan2twin(&[
        "simulate",
        "--random",
        "8",
        "--library",
        &s(lib),
        "--seed",
        "1",
        "--out",
        &s(&scan1),
    ]);
    let scene = s(&dir.join("hall.scene.json"));
    common::run_scan2twin(&[
        "simulate",
        &scene,
        "--rescan",
        "--seed",
        "2",
        "--out",
        &s(&scan2),
    ]);
    [scan1, scan2]
}

/// Imports the bench's models into the PostgreSQL library at `url` (files in
/// `files`) with `library import`, as an operator would; seconds taken.
fn import_library(url: &str, files: &Path) -> f64 {
    common::run_command(
        Command::new(BIN)
            .args(["-q", "library", "import"])
            .args(common::model_files())
            .env("SCAN2TWIN_LIBRARY_URL", url)
            .env("SCAN2TWIN_LIBRARY_FILES", files),
    )
}

fn main() {
    if std::env::var_os("SCAN2TWIN_TEST_PG_URL").is_none() {
        println!("skipped: no SCAN2TWIN_TEST_PG_URL (run under scripts/postgres run --)");
        return;
    }
    let dir = tempfile::tempdir().expect("scratch");
    let d = dir.path();
    let sqlite_lib = d.join("sim-library.sqlite");
    let mut args = vec!["library".to_string(), "import".into(), "--db".into()];
    args.push(sqlite_lib.display().to_string());
    args.extend(
        common::model_files()
            .iter()
            .map(|f| f.display().to_string()),
    );
    common::run_scan2twin(&args);
    let scans = simulate(&sqlite_lib, d);
    let files = d.join("shared-models");
    let lib =
        scan2twin::library::testing::TestDatabase::create("bench_fleet_library", files.clone())
            .expect("a library database")
            .expect("SCAN2TWIN_TEST_PG_URL");
    let import_s = import_library(lib.url_text(), &files);
    let mib = |p: &Path| {
        std::fs::metadata(p)
            .map(|m| m.len() as f64 / 1048576.0)
            .unwrap_or(0.0)
    };
    println!(
        "library: {} models imported into PostgreSQL in {import_s:.1} s, shared folder {:.0} MiB; scans {:.0} MiB and {:.0} MiB (binary PLY)",
        common::model_files().len(),
        folder_bytes(&files) as f64 / 1048576.0,
        mib(&scans[0]),
        mib(&scans[1])
    );
    let sites = serde_json::json!(SITES.map(|s| serde_json::json!({ "id": s }))).to_string();
    let env = [
        ("SCAN2TWIN_LIBRARY_URL", lib.url_text().to_string()),
        ("SCAN2TWIN_LIBRARY_FILES", files.display().to_string()),
        ("SCAN2TWIN_SITES", sites),
    ];
    let runs: Vec<(&Setup, Run)> = SETUPS
        .iter()
        .map(|s| (s, run(s, &scans, &env, d)))
        .collect();
    print_runs(&runs);
    print_estimate(&runs[0].1);
}

fn print_runs(runs: &[(&Setup, Run)]) {
    println!("\n| workers | scans/hour | makespan | arrival → layout (each scan, drop order a1 b1 c1 a2 b2 c2) | processing per scan (mean) | workers that took scans | database growth per scan | scan files per scan |");
    println!("|---|---|---|---|---|---|---|---|");
    for (setup, r) in runs {
        let each: Vec<String> = r.latency_s.iter().map(|s| format!("{s:.1}")).collect();
        println!(
            "| {} | {:.0} | {:.1} s | {} s | {:.1} s | {} | {:.0} KiB | {:.1} MiB |",
            setup.name,
            6.0 / r.makespan_s * 3600.0,
            r.makespan_s,
            each.join(" / "),
            mean(&r.processing_s),
            r.workers_used,
            r.db_growth_bytes as f64 / 6.0 / 1024.0,
            r.scan_bytes as f64 / 6.0 / 1048576.0,
        );
    }
}

/// The paper estimate for 30 sites × one scan a night, from the one-worker run.
fn print_estimate(one: &Run) {
    let per_scan_s = mean(&one.processing_s);
    let db_per_scan = one.db_growth_bytes as f64 / 6.0;
    let file_per_scan = one.scan_bytes as f64 / 6.0;
    let nightly = 30.0;
    let window_s = 8.0 * 3600.0;
    println!("\nPaper estimate, 30 sites, one scan each a night, an 8-hour window:");
    println!(
        "- work: 30 × {per_scan_s:.1} s = {:.0} s per night for scans like these ({:.1} % of one worker's window); at issue 14's 100 M-point scans (~25 s each on this machine) 30 × 25 s = 750 s (2.6 %): one worker keeps up, a second is for failover;",
        nightly * per_scan_s,
        nightly * per_scan_s / window_s * 100.0
    );
    println!(
        "- database: {:.0} KiB per scan → {:.0} MiB a year (30 × 365 scans); layouts and history are kept forever;",
        db_per_scan / 1024.0,
        db_per_scan * nightly * 365.0 / 1048576.0
    );
    println!(
        "- scan files: {:.1} MiB per scan like these → {:.1} GiB a year, {:.1} GiB held with `[retention] keep_days = 90`; a 100 M-point E57 (1.6 GB at an assumed 16 bytes a point) → {:.1} TB a year, {:.1} TB held at 90 days.",
        file_per_scan / 1048576.0,
        file_per_scan * nightly * 365.0 / 1073741824.0,
        file_per_scan * nightly * 90.0 / 1073741824.0,
        1.6e9 * nightly * 365.0 / 1e12,
        1.6e9 * nightly * 90.0 / 1e12,
    );
}
