//! Tracking benchmark (prints figures; run with `cargo bench --bench track`).
//!
//! 1. Identical rescans: random halls (8 machines from every machine-like model
//!    in the sample data's models/, 4 stations at 0.2°) whose ground truth is the
//!    previous layout, rescanned unchanged from other stations; every reported
//!    change is a false one. 10 seeds.
//! 2. Changed rescans (`sim::rescan`: one large move, one turn, one 5–10 cm creep,
//!    one removal, one arrival, other stations): per kind, is the change reported
//!    with the right kind and facility id; are unchanged machines left alone; do
//!    the machines that stayed or moved keep their ids. 10 seeds.
//! 3. Speed: a 60 × 40 m hall with 50 machines and 8 stations at 0.2° (~10 M
//!    points), unchanged from other stations: step 1 (re-registering the 50 known
//!    facilities from their last poses) timed apart from reading the scan and
//!    from segmentation; cold (models prepared on first use) and warm bank. Then
//!    the daemon's path: the file read through the 2 cm ingest and tracked with
//!    the bank warm (best of 3), with the whole of `track` and its split.
//!
//! Arguments: `--seeds N` (default 10), `--speed-only`, `--no-speed`,
//! `--step1-runs N` (step 1 on the ingested scan N more times, to profile it),
//! `--track-runs N` (the whole warm `track` on the ingested scan N more times,
//! with the median of each step).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;

use scan2twin::ingest::{ingest, IngestParams};
use scan2twin::layout::{diff, ChangeKind, DiffParams, Layout};
use scan2twin::library::Library;
use scan2twin::rng::Rng;
use scan2twin::sim::layout::{pick_stations, FloorPlan, LayoutParams};
use scan2twin::sim::scene::{Hall, Scene};
use scan2twin::sim::truth::{ChangeKind as TrueKind, Motion};
use scan2twin::sim::{self, GroundTruth, RandomSceneParams, RescanParams};
use scan2twin::track::{count_tracked, track, TrackOutcome, TrackParams};

mod common;
use common::{init_logging, BenchLibrary};

fn layout_of(scene: &Scene) -> Layout {
    GroundTruth::of_scene(scene, None).layout()
}

fn restationed(scene: &Scene, n: usize, seed: u64) -> Scene {
    let mut again = scene.clone();
    let plan = FloorPlan::of_scene(scene, LayoutParams::default());
    again.stations = pick_stations(&plan, n, &mut Rng::new(seed)).expect("stations");
    again.seed = seed;
    again
}

/// How many facilities tracking kept in its first step (refined in place).
fn tracked_in_step1(out: &TrackOutcome) -> usize {
    out.facilities
        .iter()
        .filter(|f| f.resolution == scan2twin::track::Resolution::Tracked)
        .count()
}

fn main() {
    init_logging();
    let args: Vec<String> = std::env::args().collect();
    let seeds: u64 = common::arg(&args, "--seeds").unwrap_or(10);
    let speed_only = args.iter().any(|a| a == "--speed-only");
    let no_speed = args.iter().any(|a| a == "--no-speed");
    let bench = BenchLibrary::build("track");
    let (dir, db, records, candidates, failed) = (
        &bench.dir,
        &bench.db,
        &bench.records,
        &bench.candidates,
        bench.failed,
    );
    println!(
        "library: {} models imported in {:.1} s ({failed} failed)",
        records.len(),
        bench.import_secs
    );
    let bank =
        || scan2twin::twin::bank_from_library(Library::open(db).expect("library")).expect("bank");
    let params = TrackParams::default();
    let dp = DiffParams::default();
    let scene_params = RandomSceneParams {
        machines: 8,
        ..Default::default()
    };

    if !speed_only {
        // 1. Identical rescans.
        let mut clean = 0;
        let mut false_changes = 0;
        for seed in 1..=seeds {
            let scene = sim::random_scene(candidates, &scene_params, seed).expect("scene");
            let previous = layout_of(&scene);
            let again = restationed(&scene, 4, 1000 + seed);
            let scan = sim::simulate(&again).expect("simulate");
            let out = track(&scan.cloud, &previous, &bank(), &params);
            let d = diff(&previous, &out.layout, &dp);
            let worst = previous
                .placements
                .iter()
                .filter_map(|p| {
                    let n = out.layout.facility(&p.facility)?;
                    Some((
                        p.pose().translation_to(&n.pose()),
                        p.pose().rotation_to_deg(&n.pose()),
                    ))
                })
                .fold((0.0f64, 0.0f64), |a, b| (a.0.max(b.0), a.1.max(b.1)));
            let not_observed = d.not_observed.len();
            println!(
                "identical seed {seed}: {} false changes, {not_observed} not observed, worst pose change {:.1} mm / {:.2}°, {} points, tracking {:.2} s + segmentation {:.2} s + search {:.2} s",
                d.changes.len(),
                worst.0 * 1000.0,
                worst.1,
                scan.cloud.len(),
                out.timings.refine_secs,
                out.timings.segment_secs,
                out.timings.search_secs
            );
            for c in &d.changes {
                println!(
                    "   false {:?} {} {} {:?} m {:?}°",
                    c.kind, c.facility, c.model, c.translation_m, c.rotation_deg
                );
            }
            false_changes += d.changes.len();
            clean += usize::from(d.changes.is_empty());
        }
        println!("IDENTICAL: {clean}/{seeds} seeds with an empty diff; {false_changes} false changes in all");

        // 2. Changed rescans.
        let kinds = ["large_move", "turn", "creep", "removed", "added"];
        let mut right = [0usize; 5];
        let mut total = [0usize; 5];
        let (mut false_moves, mut ids_lost, mut extra, mut all_right) = (0, 0, 0, 0);
        for seed in 1..=seeds {
            let scene = sim::random_scene(candidates, &scene_params, 100 + seed).expect("scene");
            let previous = layout_of(&scene);
            let re = match sim::rescan(&scene, candidates, 200 + seed, &RescanParams::default()) {
                Ok(r) => r,
                Err(e) => {
                    println!("changed seed {seed}: no rescan ({e})");
                    continue;
                }
            };
            let scan = sim::simulate(&re.scene).expect("simulate");
            let out = track(&scan.cloud, &previous, &bank(), &params);
            let d = diff(&previous, &out.layout, &dp);
            let mut ok_all = true;
            for c in &re.changes.changes {
                let (k, kind) = match (c.kind, c.motion) {
                    (TrueKind::Moved, Some(Motion::LargeMove)) => (0, ChangeKind::Moved),
                    (TrueKind::Moved, Some(Motion::Turn)) => (1, ChangeKind::Moved),
                    (TrueKind::Moved, _) => (2, ChangeKind::Moved),
                    (TrueKind::Removed, _) => (3, ChangeKind::Removed),
                    (TrueKind::Added, _) => (4, ChangeKind::Added),
                };
                total[k] += 1;
                let found = d
                    .changes
                    .iter()
                    .any(|g| g.kind == kind && g.facility == c.facility);
                if found {
                    right[k] += 1;
                } else {
                    ok_all = false;
                    println!(
                        "   miss {} {} {} ({:?})",
                        kinds[k],
                        c.facility,
                        c.model,
                        out.facilities
                            .iter()
                            .find(|f| f.facility == c.facility)
                            .map(|f| (&f.resolution, f.step1_fitness, f.step1_coverage))
                    );
                }
            }
            for g in &d.changes {
                if !re.changes.changes.iter().any(|c| c.facility == g.facility) {
                    ok_all = false;
                    extra += 1;
                    if g.kind == ChangeKind::Moved {
                        false_moves += 1;
                    }
                    println!(
                        "   extra {:?} {} {} {:?} m {:?}°",
                        g.kind, g.facility, g.model, g.translation_m, g.rotation_deg
                    );
                    println!(
                        "      {:?}",
                        out.facilities.iter().find(|f| f.facility == g.facility)
                    );
                }
            }
            for p in &previous.placements {
                let removed = re
                    .changes
                    .changes
                    .iter()
                    .any(|c| c.facility == p.facility && c.kind == TrueKind::Removed);
                if !removed && out.layout.facility(&p.facility).is_none() {
                    ids_lost += 1;
                    ok_all = false;
                }
            }
            if !ok_all {
                for r in &out.searched {
                    println!("      searched {r:?}");
                }
            }
            all_right += usize::from(ok_all);
            println!(
                "changed seed {seed}: {} true changes, {} reported, {} points, tracking {:.2} s + segmentation {:.2} s + search {:.2} s + visibility {:.2} s{}",
                re.changes.changes.len(),
                d.changes.len(),
                scan.cloud.len(),
                out.timings.refine_secs,
                out.timings.segment_secs,
                out.timings.search_secs,
                out.timings.visibility_secs,
                if ok_all { "" } else { "  ← not all right" }
            );
        }
        let per_kind: Vec<String> = kinds
            .iter()
            .zip(right.iter().zip(&total))
            .map(|(k, (r, t))| format!("{k} {r}/{t}"))
            .collect();
        println!(
            "CHANGED: {all_right}/{seeds} seeds all right; per kind {}; unchanged reported moved {false_moves}; other extra changes {}; ids lost {ids_lost}",
            per_kind.join(", "),
            extra - false_moves
        );
    }

    if !no_speed {
        // 3. Speed.
        let speed = RandomSceneParams {
            hall: Hall::new([60.0, 40.0, 8.0]),
            machines: 50,
            stations: 8,
            ..Default::default()
        };
        let t = Instant::now();
        let scene = sim::random_scene(candidates, &speed, 5).expect("speed scene");
        let previous = layout_of(&scene);
        let again = restationed(&scene, 8, 55);
        let scan = sim::simulate(&again).expect("simulate");
        let gt = GroundTruth::of_scene(&again, Some(&scan));
        let path = dir.join("speed.ply");
        sim::write_outputs(&path, &scan, &gt, None).expect("write");
        println!(
            "speed scene: 50 machines, {} points, simulated and written in {:.1} s",
            scan.cloud.len(),
            t.elapsed().as_secs_f64()
        );
        drop(scan);
        let t = Instant::now();
        let read = scan2twin::io::read_cloud(&path).expect("read");
        let read_secs = t.elapsed().as_secs_f64();
        let bank = bank();
        let cold = track(&read.cloud, &previous, &bank, &params);
        let warm = track(&read.cloud, &previous, &bank, &params);
        let d = diff(&previous, &warm.layout, &dp);
        let tracked = tracked_in_step1(&warm);
        println!(
            "SPEED: 50 facilities in {} points: tracking (step 1) {:.2} s warm, {:.2} s cold (models prepared on first use); reading {read_secs:.2} s, segmentation {:.2} s, search {:.2} s, visibility {:.2} s; track warm in all {:.2} s; {tracked}/50 tracked in step 1, {} changes",
            read.cloud.len(),
            warm.timings.refine_secs,
            cold.timings.refine_secs,
            warm.timings.segment_secs,
            warm.timings.search_secs,
            warm.timings.visibility_secs,
            warm.timings.total_secs,
            d.changes.len()
        );
        print_false(&d, &warm);
        drop(read);

        // The daemon's path: the file read through the ingest (2 cm voxels,
        // `twin::process`), then tracked with the model bank warm.
        let t = Instant::now();
        let ingested = ingest(&path, &IngestParams::default(), None).expect("ingest");
        let ingest_secs = t.elapsed().as_secs_f64();
        let _cold = track(&ingested.cloud, &previous, &bank, &params);
        let mut runs: Vec<TrackOutcome> = (0..3)
            .map(|_| track(&ingested.cloud, &previous, &bank, &params))
            .collect();
        runs.sort_by(|a, b| a.timings.total_secs.total_cmp(&b.timings.total_secs));
        let warm = &runs[0];
        let d = diff(&previous, &warm.layout, &dp);
        let tracked = tracked_in_step1(warm);
        let t = &warm.timings;
        println!(
            "SPEED (ingested): 50 facilities, {} points read → {} voxels in {ingest_secs:.2} s; track warm (best of 3) {:.2} s = step 1 {:.2} s + segmentation {:.2} s + search {:.2} s + visibility {:.2} s + rest {:.2} s; {tracked}/50 tracked in step 1, {} changes",
            ingested.points_read,
            ingested.cloud.len(),
            t.total_secs,
            t.refine_secs,
            t.segment_secs,
            t.search_secs,
            t.visibility_secs,
            t.total_secs - t.refine_secs - t.segment_secs - t.search_secs - t.visibility_secs,
            d.changes.len()
        );
        print_false(&d, warm);

        // `--step1-runs N`: step 1 alone N more times (to profile it).
        let step1_runs: usize = common::arg(&args, "--step1-runs").unwrap_or(0);
        if step1_runs > 0 {
            let t = Instant::now();
            for _ in 0..step1_runs {
                count_tracked(&ingested.cloud, &previous, &bank, &params);
            }
            println!(
                "STEP 1 (ingested): {:.3} s per run, {step1_runs} runs",
                t.elapsed().as_secs_f64() / step1_runs as f64
            );
        }
        let track_runs: usize = common::arg(&args, "--track-runs").unwrap_or(0);
        if track_runs > 0 {
            let runs: Vec<TrackOutcome> = (0..track_runs)
                .map(|_| track(&ingested.cloud, &previous, &bank, &params))
                .collect();
            let median = |f: &dyn Fn(&TrackOutcome) -> f64| {
                let mut v: Vec<f64> = runs.iter().map(f).collect();
                v.sort_by(f64::total_cmp);
                v[v.len() / 2]
            };
            println!(
                "TRACK (ingested, median of {track_runs}): {:.3} s = step 1 {:.3} s + segmentation {:.3} s",
                median(&|o| o.timings.total_secs),
                median(&|o| o.timings.refine_secs),
                median(&|o| o.timings.segment_secs),
            );
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// The changes a rescan of an unchanged hall should not have had, with why.
fn print_false(d: &scan2twin::layout::Diff, out: &TrackOutcome) {
    for c in &d.changes {
        println!(
            "   false {:?} {} {} {:?} m {:?}°: {:?}",
            c.kind,
            c.facility,
            c.model,
            c.translation_m,
            c.rotation_deg,
            out.facilities.iter().find(|f| f.facility == c.facility)
        );
    }
}
