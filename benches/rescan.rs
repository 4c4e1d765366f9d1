//! Rescans as a service receives them (prints figures; `cargo bench --bench rescan`).
//!
//! Per seed: a random hall (8 machines from every machine-like model of
//! ../shared/data/models, columns every 10 m) is scanned and registered
//! automatically — the *registered* layout, not the ground truth, is the
//! previous one, as in the daemon. Its facility ids are mapped to the
//! simulator's by footprint centre. Then, through `Twin::process_cloud`:
//!
//! * `identical`: the unchanged hall from other stations — every change is false;
//! * `tls`: `sim::rescan` (a large move, a turn, a creep, a removal, an arrival) from tripods;
//! * `merged`: the same scan with its station origins dropped (a merged PLY/LAS export);
//! * `agv`: the changes seen from 12 AGV stops 0.5–0.9 m high, 0.5° step, 1.5 cm noise;
//! * `own_frame`: the `tls` scan moved by a random upright transform (yaw ≤ 40°,
//!   shift ≤ 4 m, height ± 0.5 m): the layout must come out in the site frame.
//!
//! A seed is right when every true change is reported with the right kind and
//! facility id (an arrival: an `added` facility within 0.5 m of it) and nothing
//! else is. `own_frame` also prints the alignment error at the hall's corners.
//!
//! Arguments: `--seeds N` (default 10), `--only KIND` (one scenario), `--first S` (first seed).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;

use scan2twin::align::into_site;
use scan2twin::cloud::PointCloud;
use scan2twin::layout::{Layout, Pose, ScanRef};
use scan2twin::rng::Rng;
use scan2twin::sim::layout::{pick_stations, FloorPlan, LayoutParams};
use scan2twin::sim::scene::Scene;
use scan2twin::sim::score::{score_rescan, IdMap};
use scan2twin::sim::truth::TrueChange;
use scan2twin::sim::{self, GroundTruth, RescanParams};
use scan2twin::twin::{ScanInput, Twin, TwinParams};

mod common;
use common::{init_logging, BenchLibrary};

const KINDS: [&str; 5] = ["identical", "tls", "merged", "agv", "own_frame"];

fn restationed(scene: &Scene, n: usize, seed: u64) -> Scene {
    let mut again = scene.clone();
    let plan = FloorPlan::of_scene(scene, LayoutParams::default());
    again.stations = pick_stations(&plan, n, &mut Rng::new(seed)).expect("stations");
    again.seed = seed;
    again
}

/// One seed's registered first layout and its ids mapped to the truth.
struct Seed<'a> {
    twin: &'a Twin,
    seed: u64,
    previous: Layout,
    ids: IdMap,
}

/// Checks one rescan's report against the true changes (`sim::score`); prints
/// what is wrong and returns whether all is right, with the site transform.
fn judge(
    s: &Seed,
    kind: &str,
    truth: &[TrueChange],
    changed: &Scene,
    cloud: PointCloud,
) -> (bool, Option<Pose>) {
    let (twin, seed) = (s.twin, s.seed);
    let report = match twin.process_cloud(
        cloud,
        ScanRef::default(),
        &ScanInput::default(),
        Some(&s.previous),
    ) {
        Ok(r) => r,
        Err(e) => {
            println!("{kind} seed {seed}: failed: {e}");
            return (false, None);
        }
    };
    let d = report.diff.clone().unwrap_or_default();
    let centre = |p: &scan2twin::layout::Placement| twin.footprint_centre(p);
    let after = GroundTruth::of_scene(changed, None);
    let score = score_rescan(&d, &report.layout, &s.ids, truth, &after, &centre, 0.5);
    let a = report.layout.alignment;
    println!(
        "{kind} seed {seed}: {} true, {} reported, {} points, align {:?} ({:.2} s), total {:.1} s{}",
        truth.len(),
        d.changes.len(),
        report.points.cloud.len(),
        a.map(|a| (a.status, (a.explained * 100.0).round())),
        report.timings.align_secs,
        report.timings.total_secs,
        if score.all_right() { "" } else { "  ← not all right" }
    );
    for c in &score.missed {
        let how = s
            .ids
            .0
            .iter()
            .find(|(_, t)| **t == c.facility)
            .and_then(|(f, _)| report.facilities.iter().find(|r| &r.facility == f))
            .map(|r| (&r.facility, &r.resolution));
        println!(
            "   missed {:?} {} {} ({how:?})",
            c.kind, c.facility, c.model
        );
    }
    let rmse_mm = |l: &Layout, facility: &str| {
        l.placements
            .iter()
            .find(|p| p.facility == facility)
            .map(|p| (p.rmse_m * 1000.0).round())
    };
    // The small moves reported (creeps, true or false) with the fits' residuals:
    // how far a move threshold stands from the pose noise.
    for g in d
        .changes
        .iter()
        .filter(|g| g.translation_m.is_some_and(|t| t < 0.2))
    {
        println!(
            "   small {:?} {} {}: {:.3} m, {:.1}°, rmse {:?} → {:?} mm",
            g.kind,
            g.facility,
            g.model,
            g.translation_m.unwrap_or(0.0),
            g.rotation_deg.unwrap_or(0.0),
            rmse_mm(&s.previous, &g.facility),
            rmse_mm(&report.layout, &g.facility),
        );
    }
    for g in &score.false_changes {
        let rmse_mm = |l: &Layout| rmse_mm(l, &g.facility);
        println!(
            "   false {:?} {} {} ({:?} m, {:?}°; rmse {:?} → {:?} mm; truth {:?})",
            g.kind,
            g.facility,
            g.model,
            g.translation_m.map(|v| (v * 1000.0).round() / 1000.0),
            g.rotation_deg.map(|v| (v * 10.0).round() / 10.0),
            rmse_mm(&s.previous),
            rmse_mm(&report.layout),
            s.ids.truth_of(&g.facility)
        );
        if let Some(r) = report.facilities.iter().find(|r| r.facility == g.facility) {
            println!(
                "     {:?}; step 1 fitness {:.2}, coverage {:.2}, moved {:?} m",
                r.resolution, r.step1_fitness, r.step1_coverage, r.step1_translation_m
            );
        }
    }
    let site = report.layout.site_from_scan.map(|r| Pose::from_rows(&r));
    (score.all_right(), site)
}

fn main() {
    init_logging();
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let seeds: u64 = arg("--seeds").and_then(|s| s.parse().ok()).unwrap_or(10);
    let first: u64 = arg("--first").and_then(|s| s.parse().ok()).unwrap_or(1);
    let only = arg("--only");
    let wants = |k: &str| only.as_deref().is_none_or(|o| o == k);
    let bench = BenchLibrary::build("rescan");
    println!(
        "library: {} models imported in {:.1} s ({} failed)",
        bench.records.len(),
        bench.import_secs,
        bench.failed
    );
    let twin = Twin::open(&bench.db, TwinParams::default()).expect("twin");
    let scene_params = common::columned_hall();
    let size = scene_params.hall.size_m;
    let mut right: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    let mut align_errors: Vec<(f64, f64)> = Vec::new();
    for seed in first..first + seeds {
        let scene = sim::random_scene(&bench.candidates, &scene_params, 300 + seed).expect("scene");
        let scan = sim::simulate(&scene).expect("simulate");
        let first_report = twin
            .process_cloud(scan.cloud, ScanRef::default(), &ScanInput::default(), None)
            .expect("first scan");
        let centre = |p: &scan2twin::layout::Placement| twin.footprint_centre(p);
        let ids = IdMap::by_footprint(
            &first_report.layout,
            &GroundTruth::of_scene(&scene, None),
            &centre,
            1.0,
        );
        let case = Seed {
            twin: &twin,
            seed,
            previous: first_report.layout,
            ids,
        };
        let (previous, ids) = (&case.previous, &case.ids);
        let wrong_first: Vec<String> = previous
            .placements
            .iter()
            .filter(|p| {
                ids.truth_of(&p.facility).is_none_or(|t| {
                    scene
                        .objects
                        .iter()
                        .find(|o| o.facility == t)
                        .map(|o| &o.model)
                        != Some(&p.model)
                })
            })
            .map(|p| format!("{} {}", p.facility, p.model))
            .collect();
        println!(
            "seed {seed}: first scan {} placements, {} mapped to the truth{}",
            previous.placements.len(),
            ids.0.len(),
            if wrong_first.is_empty() {
                String::new()
            } else {
                format!(", not matching a true machine: {wrong_first:?}")
            }
        );
        let mut tally = |k: &'static str, ok: bool| {
            let e = right.entry(k).or_default();
            e.0 += usize::from(ok);
            e.1 += 1;
        };
        if wants("identical") {
            let again = sim::simulate(&restationed(&scene, 4, 1000 + seed)).expect("simulate");
            let (ok, _) = judge(&case, "identical", &[], &scene, again.cloud);
            tally("identical", ok);
        }
        let Ok(re) = sim::rescan(
            &scene,
            &bench.candidates,
            400 + seed,
            &RescanParams::default(),
        ) else {
            println!("seed {seed}: no rescan");
            continue;
        };
        let truth = re.changes.changes.clone();
        if wants("tls") || wants("merged") || wants("own_frame") {
            let scan = sim::simulate(&re.scene).expect("simulate");
            let counts = scan.points_per_object(re.scene.objects.len());
            let seen: Vec<String> = truth
                .iter()
                .filter_map(|c| {
                    let k = re
                        .scene
                        .objects
                        .iter()
                        .position(|o| o.facility == c.facility)?;
                    Some(format!(
                        "{:?} {} {}: {} points",
                        c.kind, c.facility, c.model, counts[k]
                    ))
                })
                .collect();
            println!("   changed machines in the tls rescan: {}", seen.join("; "));
            if wants("tls") {
                let (ok, _) = judge(&case, "tls", &truth, &re.scene, scan.cloud.clone());
                tally("tls", ok);
            }
            if wants("merged") {
                let mut merged = scan.cloud.clone();
                merged.sensor_origins.clear();
                let (ok, _) = judge(&case, "merged", &truth, &re.scene, merged);
                tally("merged", ok);
            }
            if wants("own_frame") {
                let mut rng = Rng::new(500 + seed);
                let (r, a) = (rng.range(0.0, 4.0), rng.range(0.0, std::f64::consts::TAU));
                let scan_from_site = Pose::from_xyz_yaw(
                    [r * a.cos(), r * a.sin(), rng.range(-0.5, 0.5)],
                    rng.range(-40.0, 40.0),
                );
                let mut moved = scan.cloud.clone();
                into_site(&mut moved, &scan_from_site);
                let (ok, site) = judge(&case, "own_frame", &truth, &re.scene, moved);
                tally("own_frame", ok);
                let site = site.unwrap_or_else(Pose::identity);
                let want = scan_from_site.inverse();
                let corners = [
                    [0.0, 0.0, 0.0],
                    [size[0], 0.0, 0.0],
                    [0.0, size[1], 0.0],
                    [size[0], size[1], 0.0],
                ];
                let worst_m = corners
                    .iter()
                    .map(|c| {
                        let p = scan_from_site.apply(*c);
                        let (g, w) = (site.apply(p), want.apply(p));
                        (0..3).map(|k| (g[k] - w[k]).powi(2)).sum::<f64>().sqrt()
                    })
                    .fold(0.0, f64::max);
                let deg = site.rotation_to_deg(&want);
                println!(
                    "   own_frame seed {seed}: true yaw {:.1}°, shift {:?}; alignment error {:.1} mm at the worst hall corner, {:.3}°",
                    scan_from_site.yaw_deg(),
                    scan_from_site.translation().map(|v| (v * 100.0).round() / 100.0),
                    worst_m * 1000.0,
                    deg
                );
                align_errors.push((worst_m, deg));
            }
        }
        if wants("agv") {
            let agv = RescanParams {
                agv: true,
                stations: Some(12),
                agv_height_m: [0.5, 0.9],
                ..Default::default()
            };
            match sim::rescan(&scene, &bench.candidates, 400 + seed, &agv) {
                Ok(mut re) => {
                    re.scene.scanner.range_noise_m = 0.015;
                    re.scene.scanner.step_deg = 0.5;
                    let scan = sim::simulate(&re.scene).expect("simulate");
                    let truth = re.changes.changes.clone();
                    let (ok, _) = judge(&case, "agv", &truth, &re.scene, scan.cloud);
                    tally("agv", ok);
                }
                Err(e) => println!("agv seed {seed}: no rescan ({e})"),
            }
        }
    }
    for k in KINDS {
        if let Some((ok, n)) = right.get(k) {
            println!("RESCAN {k}: {ok}/{n} seeds with every change right and no false one");
        }
    }
    if !align_errors.is_empty() {
        let worst = align_errors
            .iter()
            .fold((0.0f64, 0.0f64), |a, b| (a.0.max(b.0), a.1.max(b.1)));
        let within = align_errors
            .iter()
            .filter(|e| e.0 <= 0.01 && e.1 <= 0.1)
            .count();
        println!(
            "ALIGN own_frame: {within}/{} within 1 cm and 0.1° at every hall corner; worst {:.1} mm, {:.3}°",
            align_errors.len(),
            worst.0 * 1000.0,
            worst.1
        );
    }
    let _ = std::fs::remove_dir_all(&bench.dir);
}
