//! Daemon latency benchmark (prints figures; `cargo bench --bench daemon`).
//!
//! A simulated 30 × 20 m hall with 8 machines from the bench library (4 stations
//! at 0.2°, ~5 M points) and a rescan of it with changes. Measured on the real
//! release binary:
//! - one-shot CLI: `register SCAN` (first scan) and `register RESCAN --initial`
//!   (tracked), whole process: start, library and model bank, read, process, write;
//! - daemon: `serve` already running (bank warm from start-up), from the rename
//!   of the scan into the inbox to the new layout version answering on
//!   `GET /layout` (includes the inbox's `stable_ms`, set to 200 ms here).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

fn run(args: &[&str]) -> f64 {
    common::run_scan2twin(args)
}

fn get(url: &str) -> Option<serde_json::Value> {
    let r = reqwest::blocking::get(url).ok()?;
    if !r.status().is_success() {
        return None;
    }
    serde_json::from_str(&r.text().ok()?).ok()
}

/// From dropping `scan` into the inbox to `/layout` answering with `version`.
fn daemon_latency(base: &str, inbox: &Path, scan: &Path, name: &str, version: i64) -> f64 {
    let part = inbox.join(format!("{name}.part"));
    std::fs::copy(scan, &part).expect("copy");
    let t = Instant::now();
    std::fs::rename(&part, inbox.join(name)).expect("rename");
    let deadline = Instant::now() + Duration::from_secs(600);
    while Instant::now() < deadline {
        if let Some(l) = get(&format!("{base}/layout")) {
            if l["version"]["version"].as_i64() == Some(version) {
                return t.elapsed().as_secs_f64();
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("version {version} never appeared");
}

fn main() {
    let dir = tempfile::tempdir().expect("scratch");
    let d = dir.path();
    let data = d.join("var");
    std::fs::create_dir_all(&data).expect("data dir");
    let lib = data.join("library.sqlite");
    let files = common::model_files();
    let mut args: Vec<String> = vec![
        "library".into(),
        "import".into(),
        "--db".into(),
        lib.display().to_string(),
    ];
    args.extend(files.iter().map(|f| f.display().to_string()));
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let import_secs = run(&refs);
    let (scan1, scan2) = (d.join("hall.ply"), d.join("rescan.ply"));
    let (lib_s, s1, s2) = (
        lib.display().to_string(),
        scan1.display().to_string(),
        scan2.display().to_string(),
    );
    run(&[
        "simulate",
        "--random",
        "8",
        "--library",
        &lib_s,
        "--seed",
        "1",
        "--out",
        &s1,
    ]);
    let scene = d.join("hall.scene.json").display().to_string();
    run(&["simulate", &scene, "--rescan", "--seed", "2", "--out", &s2]);
    let points = |p: &Path| std::fs::metadata(p).map(|m| m.len() >> 20).unwrap_or(0);
    println!(
        "library: {} models imported in {import_secs:.1} s; scans: {} MiB and {} MiB (binary PLY)",
        files.len(),
        points(&scan1),
        points(&scan2)
    );

    let l1 = d.join("l1.json").display().to_string();
    let l2 = d.join("l2.json").display().to_string();
    let cli1 = run(&["register", &s1, "--library", &lib_s, "--out", &l1]);
    let cli2 = run(&[
        "register",
        &s2,
        "--library",
        &lib_s,
        "--initial",
        &l1,
        "--out",
        &l2,
    ]);

    let serve = common::serve::Serve::start(&data, &[]);
    let base = format!("{}/api/v1", serve.base);
    let inbox = data.join("inbox");
    let d1 = daemon_latency(&base, &inbox, &scan1, "hall.ply", 1);
    let d2 = daemon_latency(&base, &inbox, &scan2, "rescan.ply", 2);
    let d3 = daemon_latency(&base, &inbox, &scan2, "rescan-again.ply", 3);
    drop(serve);

    println!("| scan | one-shot CLI (whole process) | daemon (arrival → layout on the API) |");
    println!("|---|---|---|");
    println!("| first scan, registered | {cli1:.2} s | {d1:.2} s |");
    println!("| rescan, tracked | {cli2:.2} s | {d2:.2} s |");
    println!("| the same rescan again (models prepared) | — | {d3:.2} s |");
}
