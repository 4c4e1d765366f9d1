//! Rerun logging benchmark (prints figures; `cargo bench --bench viz`, or
//! `cargo bench --profile dev --bench viz` to skip the long release build).
//!
//! 1. Cost: a 60 × 40 m hall with 50 machines scanned to ~5 M points, processed
//!    as a tracked rescan by `Twin::process`; then the same report logged to a
//!    `.rrd` file (in line, as the CLI does): the logging time against the
//!    processing time (goal: under 10 %), first scan (meshes read and logged)
//!    and second (meshes cached, only instance poses).
//! 2. The daemon's path with a gRPC sink and no viewer listening against viz
//!    off: `--scans N` rescans processed back to back, each report handed to a
//!    `VizWorker` as the daemon's worker does; per-scan processing time of both.
//!
//! Arguments: `--stations N` (default 4, ~5 M points), `--scans N` (default 3).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::{Duration, Instant};

use scan2twin::layout::Layout;
use scan2twin::sim::scene::Hall;
use scan2twin::sim::{self, GroundTruth, RandomSceneParams};
use scan2twin::twin::{ScanInput, ScanReport, Twin, TwinParams};
use scan2twin::viz::{Target, Viz, VizOptions, VizWorker};

mod common;
use common::{init_logging, BenchLibrary};

fn arg(args: &[String], name: &str, default: usize) -> usize {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn truth_layout(gt: &GroundTruth) -> Layout {
    gt.layout()
}

fn options(target: Target, db: &std::path::Path) -> VizOptions {
    VizOptions {
        target,
        max_points: 1_000_000,
        library: scan2twin::library::LibraryLocation::Sqlite(db.to_path_buf()),
        recording_id: "bench".into(),
    }
}

/// Processing times of `n` rescans with `viz` taking every report.
fn process_many(
    twin: &Twin,
    input: &ScanInput,
    previous: &Layout,
    viz: &VizWorker,
    n: usize,
) -> Vec<f64> {
    (0..n)
        .map(|_| {
            let t = Instant::now();
            let report = twin.process(input, Some(previous)).expect("process");
            let secs = t.elapsed().as_secs_f64();
            viz.submit(report, Some(previous.clone()));
            secs
        })
        .collect()
}

fn main() {
    init_logging();
    let args: Vec<String> = std::env::args().collect();
    let stations = arg(&args, "--stations", 4);
    let scans = arg(&args, "--scans", 3);
    let library = BenchLibrary::build("viz");
    let dir = library.dir.clone();

    let params = RandomSceneParams {
        hall: Hall::new([60.0, 40.0, 8.0]),
        machines: 50,
        stations,
        ..Default::default()
    };
    let t = Instant::now();
    let scene = sim::random_scene(&library.candidates, &params, 5).expect("scene");
    let simulated = sim::simulate(&scene).expect("simulate");
    let gt = GroundTruth::of_scene(&scene, Some(&simulated));
    let path = dir.join("hall.ply");
    sim::write_outputs(&path, &simulated, &gt, None).expect("write");
    let points = simulated.cloud.len();
    drop(simulated);
    println!(
        "scene: {} machines, {points} points, {stations} stations, made in {:.1} s",
        gt.placements.len(),
        t.elapsed().as_secs_f64()
    );

    let previous = truth_layout(&gt);
    let twin = Twin::open(&library.db, TwinParams::default()).expect("twin");
    let input = ScanInput {
        path: path.clone(),
        ..Default::default()
    };
    let _warm_up = twin.process(&input, Some(&previous)).expect("process");
    let t = Instant::now();
    let report: ScanReport = twin.process(&input, Some(&previous)).expect("process");
    let process_secs = t.elapsed().as_secs_f64();

    // 1. Logging cost, in line, to a file.
    let rrd = dir.join("bench.rrd");
    let mut viz = Viz::open(&options(Target::File(rrd.clone()), &library.db)).expect("viz");
    for pass in [
        "first scan (meshes read and logged)",
        "second scan (meshes cached)",
    ] {
        let t = Instant::now();
        viz.log_scan(&report, Some(&previous));
        let log_secs = t.elapsed().as_secs_f64();
        let t = Instant::now();
        viz.flush(Duration::from_secs(120));
        let flush_secs = t.elapsed().as_secs_f64();
        println!(
            "COST {pass}: logging {log_secs:.3} s in line + {flush_secs:.3} s until the file has it, against processing {process_secs:.2} s: {:.1} % (in line), {:.1} % (with flush)",
            100.0 * log_secs / process_secs,
            100.0 * (log_secs + flush_secs) / process_secs
        );
    }
    drop(viz);
    let size = std::fs::metadata(&rrd).map_or(0, |m| m.len());
    println!(
        "file: {} MB for two scans ({} facilities, 1 M points each)",
        size / 1_000_000,
        report.layout.placements.len()
    );

    // 2. gRPC without a viewer vs off, as the daemon's worker runs it.
    let off = VizWorker::off();
    let off_secs = process_many(&twin, &input, &previous, &off, scans);
    off.stop();
    // Port 1 on loopback: nothing listens, the client keeps retrying.
    let grpc = VizWorker::start(
        Viz::open(&options(
            Target::Grpc("rerun+http://127.0.0.1:1/proxy".into()),
            &library.db,
        ))
        .expect("viz"),
    );
    let grpc_secs = process_many(&twin, &input, &previous, &grpc, scans);
    let t = Instant::now();
    grpc.stop();
    let stop_secs = t.elapsed().as_secs_f64();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    println!(
        "DAEMON viz off: per scan {:?} s, mean {:.2} s",
        off_secs
            .iter()
            .map(|s| (s * 100.0).round() / 100.0)
            .collect::<Vec<_>>(),
        mean(&off_secs)
    );
    println!(
        "DAEMON gRPC, no viewer: per scan {:?} s, mean {:.2} s ({:+.1} %); stopping the worker took {stop_secs:.1} s",
        grpc_secs.iter().map(|s| (s * 100.0).round() / 100.0).collect::<Vec<_>>(),
        mean(&grpc_secs),
        100.0 * (mean(&grpc_secs) / mean(&off_secs) - 1.0)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
