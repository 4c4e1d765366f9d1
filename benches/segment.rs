//! Segmentation benchmark (prints figures; run with `cargo bench --bench segment`).
//!
//! Random simulated halls of 8, 12 and 15 machines drawn from every machine-like
//! model in the sample data's models/ (the STL files that fit the simulator, ≤ 6 m),
//! with walls, a grid of columns, 4 stations at 0.2° and 3 mm noise; several seeds.
//! Segmentation is judged against the simulator's per-point labels:
//!
//! - a machine is *found* when one region holds ≥ 80 % of the machine's points that
//!   survived as object points (not floor, walls, ceiling) and ≥ 90 % of that
//!   region's points are the machine's;
//! - a *merge* is a region where two machines each hold ≥ 10 % of the points;
//! - a *phantom* is a region that no machine owns (no machine holds half its points):
//!   a column, a piece of wall, clutter;
//! - a *fragment* is a further region owned by a machine that already has one.
//!
//! Then automatic registration runs on the regions segmentation found. Each region
//! goes to the machine owning most of its points; a machine counts when its largest
//! region gets the right model with ADD-S ≤ 2 cm. Outputs on phantoms (placements or
//! dummies where no machine stands) and extra placements on fragments are counted.
//!
//! Arguments: `--seeds N` (default 3), `--sizes 8,12,15`, `--clearance M` (free floor
//! between machines, default 0.3 m: closer than segmentation's 0.5 m target),
//! `--no-register`, `--verbose`, `--overhead-from-m M` (the pipework step,
//! `[segment] overhead_from_m`; 0 turns it off).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;

use nalgebra::Isometry3;
use scan2twin::library::Library;
use scan2twin::register::pipeline::{RegionOutcome, RegisterParams};
use scan2twin::register::score::Verdict;
use scan2twin::segment::{segment, LABEL_CLUTTER, LABEL_STRUCTURE};
use scan2twin::sim::eval::evaluate;
use scan2twin::sim::scene::Hall;
use scan2twin::sim::{self, GroundTruth, LayoutParams, RandomSceneParams};

mod common;
use common::{arg, init_logging, samples_of, BenchLibrary};

/// The hall for `machines` machines: bigger halls for more machines, columns on a grid.
fn hall_for(machines: usize) -> Hall {
    let size_m = match machines {
        0..=8 => [30.0, 20.0, 7.0],
        9..=12 => [34.0, 22.0, 7.0],
        _ => [40.0, 25.0, 8.0],
    };
    Hall {
        size_m,
        columns: Hall::grid_columns(size_m, [10.0, 10.0]),
        column_size_m: 0.4,
    }
}

#[derive(Default, Clone, Copy)]
struct Figures {
    machines: usize,
    found: usize,
    merges: usize,
    phantoms: usize,
    fragments: usize,
    regions: usize,
    registered: usize,
    phantom_outputs: usize,
    fragment_placements: usize,
    segment_secs: f64,
    points: usize,
}

impl Figures {
    fn add(&mut self, o: &Figures) {
        self.machines += o.machines;
        self.found += o.found;
        self.merges += o.merges;
        self.phantoms += o.phantoms;
        self.fragments += o.fragments;
        self.regions += o.regions;
        self.registered += o.registered;
        self.phantom_outputs += o.phantom_outputs;
        self.fragment_placements += o.fragment_placements;
        self.segment_secs += o.segment_secs;
        self.points += o.points;
    }

    fn line(&self, register: bool) -> String {
        let pct = |a: usize| 100.0 * a as f64 / self.machines.max(1) as f64;
        let mut s = format!(
            "found {}/{} ({:.1} %), merges {}, phantoms {}, fragments {}, regions {}",
            self.found,
            self.machines,
            pct(self.found),
            self.merges,
            self.phantoms,
            self.fragments,
            self.regions
        );
        if register {
            s += &format!(
                "; registered {}/{} ({:.1} %) right model ADD-S ≤ 2 cm, outputs where no machine {}, extra placements on fragments {}",
                self.registered,
                self.machines,
                pct(self.registered),
                self.phantom_outputs,
                self.fragment_placements
            );
        }
        s
    }
}

fn empty_outcome(id: &str) -> RegionOutcome {
    RegionOutcome {
        region: id.to_string(),
        verdict: Verdict::Dummy,
        candidates: Vec::new(),
        considered: Vec::new(),
        set_aside: Vec::new(),
        set_aside_more: 0,
        asked: Vec::new(),
        box_world_from_model: Isometry3::identity(),
        box_extent_m: [0.0; 3],
        points: 0,
        seconds: 0.0,
        stage_secs: Default::default(),
    }
}

fn main() {
    init_logging();
    let args: Vec<String> = std::env::args().collect();
    let seeds: u64 = arg(&args, "--seeds").unwrap_or(3);
    let first_seed: u64 = arg(&args, "--first-seed").unwrap_or(1);
    let clearance_m: f64 = arg(&args, "--clearance").unwrap_or(0.3);
    let sizes: Vec<usize> = arg::<String>(&args, "--sizes")
        .map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_else(|| vec![8, 12, 15]);
    let register = !args.iter().any(|a| a == "--no-register");
    let verbose = args.iter().any(|a| a == "--verbose");
    let mut twin_params = scan2twin::twin::TwinParams::default();
    common::pipework_from_args(&args, &mut twin_params);
    let segment_params = twin_params.segment;

    let bench = BenchLibrary::build("segment");
    let (dir, db, lib, records, candidates, failed) = (
        &bench.dir,
        &bench.db,
        &bench.lib,
        &bench.records,
        &bench.candidates,
        bench.failed,
    );
    println!(
        "library: {} models ({failed} failed), {} in the simulator's candidates; clearance {clearance_m} m",
        records.len(),
        candidates.len()
    );
    let bank = register.then(|| {
        scan2twin::twin::bank_from_library(Library::open(db).expect("library")).expect("bank")
    });

    let mut total = Figures::default();
    for &machines in &sizes {
        let mut per_size = Figures::default();
        for seed in first_seed..first_seed + seeds {
            let params = RandomSceneParams {
                hall: hall_for(machines),
                machines,
                layout: LayoutParams {
                    clearance_m,
                    ..Default::default()
                },
                ..Default::default()
            };
            let scene = match sim::random_scene(candidates, &params, seed) {
                Ok(s) => s,
                Err(e) => {
                    println!("{machines} machines, seed {seed}: no scene ({e})");
                    continue;
                }
            };
            let scan = sim::simulate(&scene).expect("simulate");
            let gt = GroundTruth::of_scene(&scene, Some(&scan));
            let t = Instant::now();
            let seg = segment(&scan.cloud, &segment_params);
            let segment_secs = t.elapsed().as_secs_f64();

            // counts[r][k]: points of region r (0-based) that belong to machine k; k = n for none.
            let n = machines;
            let nr = seg.regions.len();
            let mut counts = vec![vec![0usize; n + 1]; nr];
            let mut survived = vec![0usize; n];
            for (&truth, &label) in scan.labels.iter().zip(&seg.labels) {
                let k = if truth >= 1 && (truth as usize) <= n {
                    truth as usize - 1
                } else {
                    n
                };
                if label != LABEL_STRUCTURE && k < n {
                    survived[k] += 1;
                }
                if label != LABEL_STRUCTURE && label != LABEL_CLUTTER {
                    counts[label as usize - 1][k] += 1;
                }
            }
            let mut f = Figures {
                machines: n,
                regions: nr,
                segment_secs,
                points: scan.cloud.len(),
                ..Default::default()
            };
            let total_of = |r: usize| counts[r].iter().sum::<usize>();
            let owner: Vec<Option<usize>> = (0..nr)
                .map(|r| {
                    let t = total_of(r).max(1);
                    (0..n)
                        .max_by_key(|&k| counts[r][k])
                        .filter(|&k| 2 * counts[r][k] > t)
                })
                .collect();
            let mut found = vec![false; n];
            for k in 0..n {
                found[k] = (0..nr).any(|r| {
                    let c = counts[r][k] as f64;
                    survived[k] > 0
                        && c >= 0.8 * survived[k] as f64
                        && c >= 0.9 * total_of(r) as f64
                });
            }
            f.found = found.iter().filter(|&&x| x).count();
            for r in 0..nr {
                let t = total_of(r) as f64;
                let big = (0..n).filter(|&k| counts[r][k] as f64 >= 0.1 * t).count();
                if big >= 2 {
                    f.merges += 1;
                }
                if owner[r].is_none() {
                    f.phantoms += 1;
                }
            }
            // Each machine's main region: the one it owns with most of its points.
            let main: Vec<Option<usize>> = (0..n)
                .map(|k| {
                    (0..nr)
                        .filter(|&r| owner[r] == Some(k))
                        .max_by_key(|&r| counts[r][k])
                })
                .collect();
            f.fragments = (0..nr)
                .filter(|&r| owner[r].is_some_and(|k| main[k] != Some(r)))
                .count();

            let mut reg_line = String::new();
            if let Some(bank) = &bank {
                let t = Instant::now();
                let out = scan2twin::register::pipeline::register_segmented(
                    &scan.cloud,
                    &seg,
                    bank,
                    &RegisterParams {
                        seed,
                        ..Default::default()
                    },
                );
                let reg_secs = t.elapsed().as_secs_f64();
                let per_machine: Vec<RegionOutcome> = (0..n)
                    .map(|k| main[k].map_or_else(|| empty_outcome("none"), |r| out[r].clone()))
                    .collect();
                let ev = evaluate(&per_machine, &gt.placements, 0.02, |m| samples_of(lib, m));
                f.registered = ev.correct;
                f.phantom_outputs = (0..nr).filter(|&r| owner[r].is_none()).count();
                f.fragment_placements = (0..nr)
                    .filter(|&r| {
                        owner[r].is_some_and(|k| main[k] != Some(r))
                            && out[r].verdict != Verdict::Dummy
                    })
                    .count();
                reg_line = format!(", registration {reg_secs:.1} s");
                if verbose {
                    for (k, m) in ev.machines.iter().enumerate().filter(|(_, m)| !m.correct) {
                        let o = &per_machine[k];
                        let cands: Vec<String> = o
                            .candidates
                            .iter()
                            .map(|c| {
                                format!(
                                    "{} f{:.2} c{:.2} r{:.4}",
                                    c.model, c.fit.fitness, c.fit.coverage, c.fit.rmse_m
                                )
                            })
                            .collect();
                        println!(
                            "   miss {} true {} chose {:?} ADD-S {:?} region {:?}; observed {:.2?} m, {} points; considered {:?}; scored {:?}",
                            m.facility,
                            m.true_model,
                            m.chosen_model,
                            m.add_s_m.map(|a| (a * 1000.0).round() / 1000.0),
                            main[k].map(|r| &seg.regions[r].id),
                            o.box_extent_m,
                            o.points,
                            o.considered,
                            cands
                        );
                    }
                }
            }
            if verbose {
                for k in (0..n).filter(|&k| !found[k]) {
                    let parts: Vec<String> = (0..nr)
                        .filter(|&r| counts[r][k] > 0)
                        .map(|r| {
                            let g = &seg.regions[r];
                            format!(
                                "{}: {}/{} pts {:.2?}..{:.2?}",
                                g.id,
                                counts[r][k],
                                total_of(r),
                                g.min,
                                g.max
                            )
                        })
                        .collect();
                    println!(
                        "   not found {} {} ({} object points of {:?}, at {:.1?}..{:.1?}): {parts:?}",
                        gt.placements[k].facility,
                        gt.placements[k].model,
                        survived[k],
                        gt.placements[k].points,
                        gt.placements[k].world_min_m,
                        gt.placements[k].world_max_m
                    );
                }
                for r in (0..nr).filter(|&r| owner[r].is_none()) {
                    let reg = &seg.regions[r];
                    println!(
                        "   phantom {} {:.1?}..{:.1?} ({} points, {} of no machine)",
                        reg.id,
                        reg.min,
                        reg.max,
                        total_of(r),
                        counts[r][n]
                    );
                }
            }
            println!(
                "{machines} machines, seed {seed}: {}; {} points, segment {:.2} s{reg_line}",
                f.line(register),
                f.points,
                segment_secs
            );
            per_size.add(&f);
        }
        println!(
            "== {machines} machines, {seeds} seeds: {}",
            per_size.line(register)
        );
        total.add(&per_size);
    }
    println!(
        "TOTAL: {}; mean segment {:.2} s per hall",
        total.line(register),
        total.segment_secs / (seeds as usize * sizes.len()).max(1) as f64
    );
    let _ = std::fs::remove_dir_all(dir);
}
