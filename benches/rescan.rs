//! Rescans as a service receives them (prints figures; `cargo bench --bench rescan`).
//!
//! Per seed: a random hall (8 machines from every machine-like model of
//! the sample data's models/, columns every 10 m) is scanned and registered
//! automatically — the *registered* layout, not the ground truth, is the
//! previous one, as in the daemon. Its facility ids are mapped to the
//! simulator's by footprint centre. Then, through `Twin::process_cloud`:
//!
//! * `identical`: the unchanged hall from other stations — every change is false;
//! * `tls`: `sim::rescan` (a large move, a turn, a creep, a removal, an arrival) from tripods;
//! * `merged`: the same scan with its station origins dropped (a merged PLY/LAS export);
//! * `agv`: the changes seen from 12 AGV stops 0.5–0.9 m high, 0.5° step, 1.5 cm noise;
//! * `own_frame`: the `tls` scan moved by a random upright transform (yaw ≤ 40°,
//!   shift ≤ 4 m, height ± 0.5 m): the layout must come out in the site frame;
//! * `agv_drift`: `agv` with SLAM drift along the path: 5 cm and 0.3° (plus
//!   1 cm height, 0.05° tilt) by the last stop (`sim::drift`);
//! * `people_tls`, `people_agv`: `tls` and `agv` with 4 people and 2 carts or
//!   pallet stacks in the aisles (`sim::transients`): no change, at most `appeared`;
//! * `half`: the changes and 4 tripod stations in one half of the hall
//!   (`sim::coverage`): the other half's facilities must not be reported changed;
//! * `formats`: the `tls` scan written as a merged PLY, an E57 with a posed scan
//!   per station, LAS and LAZ, each read back through `Twin::process` (the
//!   daemon's ingest): right only when all four are right and report the
//!   same changes (printed side by side);
//! * `approximate`: a hall of its own where half the machines are scanned as
//!   a variant of their model (stretched 5–10 % along one or two axes, or 15–30 %
//!   of their length cut off at one end; `sim::variant`) while the library holds
//!   the originals: its first scan (every variant placed as its model) and a
//!   `tls` rescan of it.
//!
//! A seed is right when every true change is reported with the right kind and
//! facility id (an arrival: an `added` or `appeared` facility within 0.5 m of
//! it) and nothing else is. `own_frame` also prints the alignment error at the
//! hall's corners.
//!
//! Arguments: `--seeds N` (default 10), `--only KIND` (one scenario), `--first S` (first seed),
//! `--align-stations` / `--no-align-stations` (station alignment on / off,
//! whatever the default; it is on by default), `--overhead-from-m M` (the
//! segmentation's pipework step, `[segment] overhead_from_m`; 0 turns it off).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;

use scan2twin::align::into_site;
use scan2twin::layout::{Pose, Status};
use scan2twin::rng::Rng;
use scan2twin::sim::coverage::Half;
use scan2twin::sim::drift::DriftParams;
use scan2twin::sim::layout::{pick_stations, FloorPlan, LayoutParams};
use scan2twin::sim::scene::Scene;
use scan2twin::sim::transients::TransientParams;
use scan2twin::sim::variant::VariantParams;
use scan2twin::sim::{self, Changes, Rescan, RescanParams};
use scan2twin::twin::{Twin, TwinParams};

mod common;
use common::rescan_judge::{Input, Seed};
use common::{init_logging, BenchLibrary};

const KINDS: [&str; 11] = [
    "identical",
    "tls",
    "merged",
    "agv",
    "own_frame",
    "agv_drift",
    "people_tls",
    "people_agv",
    "half",
    "formats",
    "approximate",
];

fn restationed(scene: &Scene, n: usize, seed: u64) -> Scene {
    let mut again = scene.clone();
    let plan = FloorPlan::of_scene(scene, LayoutParams::default());
    again.stations = pick_stations(&plan, n, &mut Rng::new(seed)).expect("stations");
    again.seed = seed;
    again
}

/// Seeds right per kind, and the own-frame alignment errors.
#[derive(Default)]
struct Tally {
    right: BTreeMap<&'static str, (usize, usize)>,
    align_errors: Vec<(f64, f64)>,
}

impl Tally {
    fn add(&mut self, kind: &'static str, ok: bool) {
        let e = self.right.entry(kind).or_default();
        e.0 += usize::from(ok);
        e.1 += 1;
    }
}

/// 4 people and 2 carts or pallet stacks.
fn people() -> TransientParams {
    TransientParams {
        people: 4,
        carts: 2,
        ..Default::default()
    }
}

/// The AGV rescan's stations: 12 stops 0.5–0.9 m high.
fn agv_params(transients: TransientParams) -> RescanParams {
    RescanParams {
        agv: true,
        stations: Some(12),
        agv_height_m: [0.5, 0.9],
        transients,
        ..Default::default()
    }
}

/// The drift of `agv_drift`, by the last stop.
fn drift() -> DriftParams {
    DriftParams {
        end_m: 0.05,
        end_yaw_deg: 0.3,
        end_z_m: 0.01,
        end_tilt_deg: 0.05,
        ..Default::default()
    }
}

/// A rescan of `scene` for `kind`, or `None` (printed) when none can be drawn.
fn draw(
    kind: &str,
    case: &Seed,
    scene: &Scene,
    bench: &BenchLibrary,
    p: &RescanParams,
) -> Option<Rescan> {
    match sim::rescan(scene, &bench.candidates, 400 + case.seed, p) {
        Ok(r) => Some(r),
        Err(e) => {
            println!("{kind} seed {}: no rescan ({e})", case.seed);
            None
        }
    }
}

/// An AGV rescan (0.5° step, 1.5 cm noise), optionally drifted, optionally with people.
fn agv(
    kind: &'static str,
    case: &Seed,
    scene: &Scene,
    bench: &BenchLibrary,
    drifted: bool,
    t: TransientParams,
    tally: &mut Tally,
) {
    let Some(mut re) = draw(kind, case, scene, bench, &agv_params(t)) else {
        return;
    };
    re.scene.scanner.range_noise_m = 0.015;
    re.scene.scanner.step_deg = 0.5;
    if drifted {
        re.scene.scanner.drift = drift();
    }
    let scan = sim::simulate(&re.scene).expect("simulate");
    if let (Some(e), Some(s)) = (scan.station_errors.last(), re.scene.stations.last()) {
        let moved = sim::pose::apply(e, *s);
        println!(
            "   {kind} seed {}: drift at the last of {} stops {:.1} cm horizontal, {:.1} cm height, {:.2}°",
            case.seed,
            re.scene.stations.len(),
            100.0 * (moved[0] - s[0]).hypot(moved[1] - s[1]),
            100.0 * (moved[2] - s[2]),
            sim::pose::rotation_between_deg(&sim::pose::IDENTITY, e)
        );
    }
    let v = case.judge(kind, &re.changes, &re.scene, Input::Cloud(scan.cloud));
    tally.add(kind, v.ok);
}

/// The `tls` rescan, with people (`people_tls`) or written in four formats.
fn tls_family(
    case: &Seed,
    scene: &Scene,
    bench: &BenchLibrary,
    wants: &dyn Fn(&str) -> bool,
    tally: &mut Tally,
) {
    let Some(re) = draw("tls", case, scene, bench, &RescanParams::default()) else {
        return;
    };
    let scan = sim::simulate(&re.scene).expect("simulate");
    let counts = scan.points_per_object(re.scene.objects.len());
    let seen: Vec<String> = re
        .changes
        .changes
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
        let v = case.judge(
            "tls",
            &re.changes,
            &re.scene,
            Input::Cloud(scan.cloud.clone()),
        );
        tally.add("tls", v.ok);
    }
    if wants("merged") {
        let mut merged = scan.cloud.clone();
        merged.sensor_origins.clear();
        let v = case.judge("merged", &re.changes, &re.scene, Input::Cloud(merged));
        tally.add("merged", v.ok);
    }
    if wants("own_frame") {
        own_frame(case, &re, scan.cloud.clone(), tally);
    }
    if wants("formats") {
        formats(case, &re, &scan.cloud, &bench.dir, tally);
    }
    if wants("people_tls") {
        let p = RescanParams {
            transients: people(),
            ..Default::default()
        };
        if let Some(re) = draw("people_tls", case, scene, bench, &p) {
            let scan = sim::simulate(&re.scene).expect("simulate");
            let v = case.judge(
                "people_tls",
                &re.changes,
                &re.scene,
                Input::Cloud(scan.cloud),
            );
            tally.add("people_tls", v.ok);
        }
    }
}

/// The `tls` scan moved by a random upright transform; prints the alignment
/// error at the hall's corners.
fn own_frame(case: &Seed, re: &Rescan, mut cloud: scan2twin::cloud::PointCloud, tally: &mut Tally) {
    let seed = case.seed;
    let size = re.scene.hall.size_m;
    let mut rng = Rng::new(500 + seed);
    let (r, a) = (rng.range(0.0, 4.0), rng.range(0.0, std::f64::consts::TAU));
    let scan_from_site = Pose::from_xyz_yaw(
        [r * a.cos(), r * a.sin(), rng.range(-0.5, 0.5)],
        rng.range(-40.0, 40.0),
    );
    into_site(&mut cloud, &scan_from_site);
    let v = case.judge("own_frame", &re.changes, &re.scene, Input::Cloud(cloud));
    tally.add("own_frame", v.ok);
    let site = v.site.unwrap_or_else(Pose::identity);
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
    tally.align_errors.push((worst_m, deg));
}

/// The `tls` scan as PLY, E57, LAS and LAZ through the daemon's ingest: right
/// when all four are right and their changes are the same.
fn formats(
    case: &Seed,
    re: &Rescan,
    cloud: &scan2twin::cloud::PointCloud,
    dir: &std::path::Path,
    tally: &mut Tally,
) {
    let files = common::scan_files::write_all(dir, &format!("rescan-{}", case.seed), cloud);
    let mut all_ok = true;
    let mut reported: Vec<(&str, Vec<String>)> = Vec::new();
    for (ext, path) in &files {
        let v = case.judge(
            &format!("formats/{ext}"),
            &re.changes,
            &re.scene,
            Input::File(path.clone()),
        );
        all_ok &= v.ok;
        reported.push((ext, v.changes));
        let _ = std::fs::remove_file(path);
    }
    let same = reported.windows(2).all(|w| w[0].1 == w[1].1);
    let rows = reported.iter().map(|(_, c)| c.len()).max().unwrap_or(0);
    println!(
        "   formats seed {}: changes side by side{}",
        case.seed,
        if same { " (identical)" } else { " (DIFFER)" }
    );
    for (ext, _) in &reported {
        print!("   {ext:<34}");
    }
    println!();
    for i in 0..rows {
        for (_, c) in &reported {
            print!("   {:<34}", c.get(i).map_or("", String::as_str));
        }
        println!();
    }
    tally.add("formats", all_ok && same);
}

/// Half the hall: stations and changes in one half; reports the unseen facilities.
fn half(case: &Seed, scene: &Scene, bench: &BenchLibrary, tally: &mut Tally) {
    let h = Half {
        axis: 0,
        low: case.seed % 2 == 1,
    };
    let p = RescanParams {
        half: Some(h),
        ..Default::default()
    };
    let Some(re) = draw("half", case, scene, bench, &p) else {
        return;
    };
    let scan = sim::simulate(&re.scene).expect("simulate");
    let counts = scan.points_per_object(re.scene.objects.len());
    let unseen: Vec<String> = re
        .changes
        .unseen
        .iter()
        .map(|f| {
            let k = re.scene.objects.iter().position(|o| &o.facility == f);
            format!("{f}: {} points", k.map_or(0, |k| counts[k]))
        })
        .collect();
    println!(
        "   half seed {}: stations in x {} {:.0} m; unseen {}",
        case.seed,
        if h.low { "<" } else { ">" },
        0.5 * re.scene.hall.size_m[0],
        unseen.join(", ")
    );
    let v = case.judge("half", &re.changes, &re.scene, Input::Cloud(scan.cloud));
    let on_unseen = v
        .score
        .false_changes
        .iter()
        .filter(|g| {
            case.ids
                .truth_of(&g.facility)
                .is_some_and(|t| re.changes.unseen.iter().any(|u| u == t))
        })
        .count();
    if on_unseen > 0 {
        println!(
            "   half seed {}: {on_unseen} false changes on unseen facilities",
            case.seed
        );
    }
    tally.add("half", v.ok);
}

/// A hall of its own with half its machines scanned as variants: first scan
/// and a `tls` rescan.
fn approximate(
    twin: &Twin,
    seed: u64,
    bench: &BenchLibrary,
    tally: &mut Tally,
    first_right: &mut (usize, usize),
) {
    let params = sim::RandomSceneParams {
        variants: VariantParams {
            share: 0.5,
            ..Default::default()
        },
        ..common::columned_hall()
    };
    let scene = sim::random_scene(&bench.candidates, &params, 700 + seed).expect("scene");
    let variants: Vec<String> = scene
        .objects
        .iter()
        .filter_map(|o| {
            o.variant
                .as_ref()
                .map(|v| format!("{} {} {:?}", o.facility, o.model, v.spec))
        })
        .collect();
    println!(
        "   approximate seed {seed}: scanned as variants: {}",
        variants.join("; ")
    );
    let case = Seed::first(twin, seed, &scene);
    let wrong = case.wrong_first(&scene);
    let placed_right = scene
        .objects
        .iter()
        .filter(|o| {
            case.previous.placements.iter().any(|p| {
                case.ids.truth_of(&p.facility) == Some(o.facility.as_str())
                    && p.model == o.model
                    && p.status != Status::Dummy
            })
        })
        .count();
    first_right.0 += placed_right;
    first_right.1 += scene.objects.len();
    let Some(re) = draw(
        "approximate",
        &case,
        &scene,
        bench,
        &RescanParams::default(),
    ) else {
        return;
    };
    let truth: Vec<String> = re
        .changes
        .changes
        .iter()
        .map(|c| {
            format!(
                "{:?} {} {} {:?} {:.3} m {:.1}°",
                c.kind,
                c.facility,
                c.model,
                c.motion,
                c.translation_m.unwrap_or(0.0),
                c.rotation_deg.unwrap_or(0.0)
            )
        })
        .collect();
    println!(
        "   approximate seed {seed}: true changes: {}",
        truth.join("; ")
    );
    let scan = sim::simulate(&re.scene).expect("simulate");
    let v = case.judge(
        "approximate",
        &re.changes,
        &re.scene,
        Input::Cloud(scan.cloud),
    );
    println!(
        "   approximate seed {seed}: first scan {placed_right}/{} machines placed as their model",
        scene.objects.len()
    );
    tally.add(
        "approximate",
        v.ok && wrong.is_empty() && placed_right == scene.objects.len(),
    );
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
    if let Some(o) = only.as_deref().filter(|o| !KINDS.contains(o)) {
        panic!("--only {o}: not one of {KINDS:?}");
    }
    let wants = |k: &str| only.as_deref().is_none_or(|o| o == k);
    let bench = BenchLibrary::build("rescan");
    println!(
        "library: {} models imported in {:.1} s ({} failed)",
        bench.records.len(),
        bench.import_secs,
        bench.failed
    );
    let mut twin_params = TwinParams::default();
    if args.iter().any(|a| a == "--align-stations") {
        twin_params.align.stations.enabled = true;
    }
    if args.iter().any(|a| a == "--no-align-stations") {
        twin_params.align.stations.enabled = false;
    }
    println!(
        "station alignment {} ([align.stations] enabled)",
        if twin_params.align.stations.enabled {
            "on"
        } else {
            "off"
        }
    );
    common::pipework_from_args(&args, &mut twin_params);
    let twin = Twin::open(&bench.db, twin_params).expect("twin");
    let scene_params = common::columned_hall();
    let mut tally = Tally::default();
    let mut first_right = (0, 0);
    let base = KINDS[..10].iter().any(|k| wants(k));
    for seed in first..first + seeds {
        if base {
            let scene =
                sim::random_scene(&bench.candidates, &scene_params, 300 + seed).expect("scene");
            let case = Seed::first(&twin, seed, &scene);
            if wants("identical") {
                let again = sim::simulate(&restationed(&scene, 4, 1000 + seed)).expect("simulate");
                let none = Changes::default();
                let v = case.judge("identical", &none, &scene, Input::Cloud(again.cloud));
                tally.add("identical", v.ok);
            }
            if ["tls", "merged", "own_frame", "formats", "people_tls"]
                .iter()
                .any(|k| wants(k))
            {
                tls_family(&case, &scene, &bench, &wants, &mut tally);
            }
            if wants("agv") {
                agv(
                    "agv",
                    &case,
                    &scene,
                    &bench,
                    false,
                    TransientParams::default(),
                    &mut tally,
                );
            }
            if wants("agv_drift") {
                agv(
                    "agv_drift",
                    &case,
                    &scene,
                    &bench,
                    true,
                    TransientParams::default(),
                    &mut tally,
                );
            }
            if wants("people_agv") {
                agv(
                    "people_agv",
                    &case,
                    &scene,
                    &bench,
                    false,
                    people(),
                    &mut tally,
                );
            }
            if wants("half") {
                half(&case, &scene, &bench, &mut tally);
            }
        }
        if wants("approximate") {
            approximate(&twin, seed, &bench, &mut tally, &mut first_right);
        }
    }
    for k in KINDS {
        if let Some((ok, n)) = tally.right.get(k) {
            println!("RESCAN {k}: {ok}/{n} seeds with every change right and no false one");
        }
    }
    if first_right.1 > 0 {
        println!(
            "APPROXIMATE first scans: {}/{} machines placed as their model (half scanned as variants)",
            first_right.0, first_right.1
        );
    }
    if !tally.align_errors.is_empty() {
        let e = &tally.align_errors;
        let worst = e
            .iter()
            .fold((0.0f64, 0.0f64), |a, b| (a.0.max(b.0), a.1.max(b.1)));
        let within = e.iter().filter(|e| e.0 <= 0.01 && e.1 <= 0.1).count();
        println!(
            "ALIGN own_frame: {within}/{} within 1 cm and 0.1° at every hall corner; worst {:.1} mm, {:.3}°",
            e.len(),
            worst.0 * 1000.0,
            worst.1
        );
    }
    let _ = std::fs::remove_dir_all(&bench.dir);
}
