//! Dense halls (prints figures; `cargo bench --bench dense`).
//!
//! Per seed: a 24 × 16 × 6 m hall of 14 machines from every machine-like model
//! of the sample data's models/, 0.3 m of free floor between machines, 3 of them
//! slid against a wall (5 cm left; `sim::walls`), 3 tripod stations, 5 mm range
//! noise. Three figures:
//!
//! * regions given: rough regions from the truth (5–30 cm too big on each side,
//!   `sim::eval::rough_regions`, as benches/register.rs), registration of each;
//!   a machine counts with the right model and ADD-S ≤ 2 cm;
//! * automatic: the first scan through `Twin::process_cloud` (segmentation and
//!   registration, as the daemon); a machine counts when a placement mapped to
//!   it (footprint centre within 1 m) has its model and ADD-S ≤ 2 cm;
//! * rescan: a `tls` rescan of the hall (`sim::rescan`, the same spacing rules)
//!   judged as benches/rescan.rs does: every change right and no false one.
//!
//! Arguments: `--seeds N` (default 10), `--first S` (first seed), `--overhead-from-m M`
//! (the pipework step, `[segment] overhead_from_m`; 0 turns it off).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use scan2twin::layout::{Placement, Status};
use scan2twin::register::pipeline::{register_regions, RegisterParams};
use scan2twin::sim::eval::{add_s, evaluate, rough_regions};
use scan2twin::sim::scene::{Hall, ScannerParams, Scene};
use scan2twin::sim::walls::push_to_walls;
use scan2twin::sim::{self, GroundTruth, LayoutParams, RandomSceneParams, RescanParams};
use scan2twin::twin::{Twin, TwinParams};

mod common;
use common::rescan_judge::{Input, Seed};
use common::{init_logging, samples_of, BenchLibrary};

const MACHINES: usize = 14;
const AGAINST_WALLS: usize = 3;

fn layout() -> LayoutParams {
    LayoutParams {
        clearance_m: 0.3,
        wall_margin_m: 0.3,
        ..Default::default()
    }
}

/// The dense hall of `seed` (the first scene seed from `seed · 100` that has room).
fn dense_hall(bench: &BenchLibrary, seed: u64) -> Scene {
    let params = RandomSceneParams {
        hall: Hall::new([24.0, 16.0, 6.0]),
        machines: MACHINES,
        stations: 3,
        scanner: ScannerParams {
            range_noise_m: 0.005,
            ..Default::default()
        },
        layout: layout(),
        ..Default::default()
    };
    for s in seed * 100..seed * 100 + 20 {
        if let Ok(mut scene) = sim::random_scene(&bench.candidates, &params, s) {
            let moved = push_to_walls(&mut scene, AGAINST_WALLS, 0.05, layout(), s);
            println!("seed {seed}: scene seed {s}, against the walls: {moved:?}");
            return scene;
        }
    }
    panic!("seed {seed}: no room for {MACHINES} machines in 20 tries");
}

/// A rescan of a dense hall: the changes drawn from rescan seed `400 + seed`,
/// or, where a packed hall has no room for one of them, from the next of
/// five seeds 1 000 apart (each said).
fn dense_rescan(
    scene: &Scene,
    bench: &BenchLibrary,
    seed: u64,
    p: &RescanParams,
) -> Option<sim::Rescan> {
    for k in 0..5 {
        let rescan_seed = 400 + seed + 1000 * k;
        match sim::rescan(scene, &bench.candidates, rescan_seed, p) {
            Ok(re) => return Some(re),
            Err(e) => println!("dense seed {seed}: rescan seed {rescan_seed}: no rescan ({e})"),
        }
    }
    None
}

/// Machines of `truth` a placement of `layout` (mapped by `ids`) gets right.
fn automatic_right(bench: &BenchLibrary, case: &Seed, truth: &GroundTruth) -> (usize, Vec<String>) {
    let right = |t: &sim::truth::TruePlacement, p: &Placement| {
        let true_pose = scan2twin::layout::Pose::from_rows(&t.world_from_model).0;
        p.model == t.model
            && p.status != Status::Dummy
            && samples_of(&bench.lib, &p.model)
                .is_some_and(|s| add_s(&s, &true_pose, &p.pose().0) <= 0.02)
    };
    let mut missed = Vec::new();
    let mut n = 0;
    for t in &truth.placements {
        let hit =
            case.previous.placements.iter().any(|p| {
                case.ids.truth_of(&p.facility) == Some(t.facility.as_str()) && right(t, p)
            });
        if hit {
            n += 1;
        } else {
            missed.push(format!("{} {}", t.facility, t.model));
        }
    }
    (n, missed)
}

fn main() {
    init_logging();
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|s| s.parse::<u64>().ok())
    };
    let seeds = arg("--seeds").unwrap_or(10);
    let first = arg("--first").unwrap_or(1);
    let bench = BenchLibrary::build("dense");
    let mut twin_params = TwinParams::default();
    common::pipework_from_args(&args, &mut twin_params);
    let twin = Twin::open(&bench.db, twin_params).expect("twin");
    let (mut given, mut auto, mut total, mut rescans, mut rescans_right) = (0, 0, 0, 0, 0);
    for seed in first..first + seeds {
        let scene = dense_hall(&bench, seed);
        let scan = sim::simulate(&scene).expect("simulate");
        let gt = GroundTruth::of_scene(&scene, Some(&scan));
        let regions = rough_regions(&gt.placements, [0.05, 0.30], seed);
        let out = register_regions(
            &scan.cloud,
            &regions,
            &bench.bank(),
            &RegisterParams {
                seed,
                ..Default::default()
            },
        );
        let ev = evaluate(&out, &gt.placements, 0.02, |m| samples_of(&bench.lib, m));
        let case = Seed::from_cloud(&twin, seed, &scene, scan.cloud);
        let (a, missed) = automatic_right(&bench, &case, &gt);
        let wrong: Vec<String> = ev
            .machines
            .iter()
            .filter(|m| !m.correct)
            .map(|m| {
                format!(
                    "{} {} chose {:?} ADD-S {:?}",
                    m.facility,
                    m.true_model,
                    m.chosen_model,
                    m.add_s_m.map(|v| (v * 1000.0).round())
                )
            })
            .collect();
        println!(
            "seed {seed}: regions given {}/{MACHINES}{}; automatic {a}/{MACHINES}{}",
            ev.correct,
            if wrong.is_empty() {
                String::new()
            } else {
                format!(" (wrong: {wrong:?})")
            },
            if missed.is_empty() {
                String::new()
            } else {
                format!(" (missed: {missed:?})")
            }
        );
        given += ev.correct;
        auto += a;
        total += MACHINES;
        let p = RescanParams {
            layout: layout(),
            ..Default::default()
        };
        match dense_rescan(&scene, &bench, seed, &p) {
            Some(re) => {
                let scan = sim::simulate(&re.scene).expect("simulate");
                let v = case.judge("dense", &re.changes, &re.scene, Input::Cloud(scan.cloud));
                rescans += 1;
                rescans_right += usize::from(v.ok);
            }
            None => println!("dense seed {seed}: no rescan"),
        }
    }
    let pct = |n: usize| 100.0 * n as f64 / total.max(1) as f64;
    println!(
        "DENSE regions given: {given}/{total} = {:.1} % right model with ADD-S ≤ 2 cm",
        pct(given)
    );
    println!(
        "DENSE automatic: {auto}/{total} = {:.1} % right model with ADD-S ≤ 2 cm",
        pct(auto)
    );
    println!("DENSE rescans: {rescans_right}/{rescans} with every change right and no false one");
    let _ = std::fs::remove_dir_all(&bench.dir);
}
