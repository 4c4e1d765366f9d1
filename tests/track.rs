//! Tracking on simulated rescans of a small hall of real machine models
//! (tests/data/models): the layout of the first scan (its ground truth)
//! carried onto a rescan with one large move, one turn in place, one creep, one
//! removal and one arrival, from other stations; and onto an identical-layout
//! rescan from other stations, which must diff empty.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::models::Catalogue;

use std::sync::OnceLock;

use scan2twin::layout::{diff, ChangeKind, DiffParams, Layout, Pose};
use scan2twin::library::Library;
use scan2twin::register::bank::ModelBank;
use scan2twin::rng::Rng;
use scan2twin::sim::layout::{pick_stations, FloorPlan, LayoutParams};
use scan2twin::sim::scene::Scene;
use scan2twin::sim::truth::ChangeKind as TrueKind;
use scan2twin::sim::{self, GroundTruth, RandomSceneParams, RescanParams};
use scan2twin::track::{track, Resolution, TrackOutcome, TrackParams};

const MODELS: [&str; 8] = common::models::HALL_MACHINES;

fn fixture() -> &'static Catalogue {
    static F: OnceLock<Catalogue> = OnceLock::new();
    F.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("scan2twin-track-{}", std::process::id()));
        Catalogue::make(&dir, &MODELS)
    })
}

fn bank() -> ModelBank {
    scan2twin::twin::bank_from_library(Library::open(&fixture().db).expect("library"))
        .expect("bank")
}

fn first_scene(seed: u64) -> Scene {
    sim::random_scene(
        &fixture().candidates,
        &common::scenes::six_machine_hall(),
        seed,
    )
    .expect("scene")
}

/// The first scan's layout: its ground truth, as registration would write it.
fn layout_of(scene: &Scene) -> Layout {
    GroundTruth::of_scene(scene, None).layout()
}

fn run(scene: &Scene, previous: &Layout) -> TrackOutcome {
    run_on(scene, previous).0
}

/// [`run`], and the scan it tracked on.
fn run_on(scene: &Scene, previous: &Layout) -> (TrackOutcome, scan2twin::cloud::PointCloud) {
    let scan = sim::simulate(scene).expect("simulate");
    let out = track(&scan.cloud, previous, &bank(), &TrackParams::default());
    for f in &out.facilities {
        eprintln!(
            "{} {}: {:?} step 1 fitness {:.2} coverage {:.2} moved {:?} m {:?}°",
            f.facility,
            f.model,
            f.resolution,
            f.step1_fitness,
            f.step1_coverage,
            f.step1_translation_m.map(|v| (v * 1000.0).round() / 1000.0),
            f.step1_rotation_deg.map(|v| (v * 100.0).round() / 100.0)
        );
    }
    eprintln!("{} points; {:?}", scan.cloud.len(), out.timings);
    (out, scan.cloud)
}

/// Translation (m) and rotation (°) of each tracked facility from the truth.
fn errors_from_truth(layout: &Layout, scene: &Scene) -> Vec<(String, f64, f64)> {
    let gt = GroundTruth::of_scene(scene, None);
    layout
        .placements
        .iter()
        .filter_map(|p| {
            let t = gt.placements.iter().find(|t| t.facility == p.facility)?;
            let truth = Pose::from_rows(&t.world_from_model);
            Some((
                p.facility.clone(),
                p.pose().translation_to(&truth),
                p.pose().rotation_to_deg(&truth),
            ))
        })
        .collect()
}

#[test]
fn identical_layout_from_other_stations_diffs_empty() {
    let scene = first_scene(11);
    let previous = layout_of(&scene);
    let mut again = scene.clone();
    let plan = FloorPlan::of_scene(&scene, LayoutParams::default());
    again.stations = pick_stations(&plan, 4, &mut Rng::new(99)).expect("stations");
    again.seed = 12;
    let out = run(&again, &previous);
    let d = diff(&previous, &out.layout, &DiffParams::default());
    for (f, t, r) in errors_from_truth(&out.layout, &again) {
        eprintln!("{f}: {:.1} mm, {:.2}° from the truth", t * 1000.0, r);
        assert!(t < 0.01 && r < 0.5, "{f}: ICP noise {t} m {r}°");
    }
    assert!(d.changes.is_empty(), "false changes: {:#?}", d.changes);
}

#[test]
fn moves_turn_creep_removal_and_arrival_are_reported_with_their_ids() {
    let scene = first_scene(21);
    let previous = layout_of(&scene);
    let re =
        sim::rescan(&scene, &fixture().candidates, 22, &RescanParams::default()).expect("rescan");
    let out = run(&re.scene, &previous);
    let d = diff(&previous, &out.layout, &DiffParams::default());
    eprintln!(
        "true changes: {:?}",
        re.changes
            .changes
            .iter()
            .map(|c| (c.kind, &c.facility, c.motion))
            .collect::<Vec<_>>()
    );
    eprintln!(
        "diff: {:?}",
        d.changes
            .iter()
            .map(|c| (c.kind, &c.facility, c.translation_m, c.rotation_deg))
            .collect::<Vec<_>>()
    );
    for c in &re.changes.changes {
        let kind = match c.kind {
            TrueKind::Added => ChangeKind::Added,
            TrueKind::Removed => ChangeKind::Removed,
            TrueKind::Moved => ChangeKind::Moved,
        };
        assert!(
            d.changes
                .iter()
                .any(|g| g.kind == kind && g.facility == c.facility),
            "{:?} {} ({:?}) not reported: {:#?}",
            c.kind,
            c.facility,
            c.motion,
            d.changes
        );
    }
    assert_eq!(
        d.changes.len(),
        re.changes.changes.len(),
        "extra changes: {:#?}",
        d.changes
    );
    // Every machine that stayed or moved keeps its id and model; those tracked
    // from their last pose stand where they really are.
    let errors = errors_from_truth(&out.layout, &re.scene);
    for p in &previous.placements {
        if re
            .changes
            .changes
            .iter()
            .any(|c| c.facility == p.facility && c.kind == TrueKind::Removed)
        {
            continue;
        }
        let now = out.layout.facility(&p.facility).expect("facility kept");
        assert_eq!(now.model, p.model, "{}", p.facility);
    }
    for f in out
        .facilities
        .iter()
        .filter(|f| f.resolution == Resolution::Tracked)
    {
        let (_, t, r) = errors.iter().find(|e| e.0 == f.facility).expect("tracked");
        assert!(
            *t < 0.01 && *r < 0.5,
            "{}: {t} m {r}° from the truth",
            f.facility
        );
    }
}

/// The binary: `register --initial` on a rescan of an unchanged hall keeps every
/// id and `diff` finds nothing; `--initial` with `--regions` is bad usage.
#[test]
fn register_initial_keeps_ids_through_the_cli() {
    use std::process::Command;
    let dir = std::env::temp_dir().join(format!("scan2twin-track-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch");
    let db = &fixture().db;
    let bin = || Command::new(env!("CARGO_BIN_EXE_scan2twin"));
    let ok = |cmd: &mut Command| {
        let out = cmd.output().expect("run scan2twin");
        assert!(
            out.status.success(),
            "{cmd:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let scene = serde_json::json!({
        "library": db, "hall_m": [14, 10, 5],
        "placements": [
            {"model": "ShelfD_01", "world_from_model": [[1,0,0,4],[0,1,0,3],[0,0,1,0],[0,0,0,1]]},
            {"model": "dumpster", "world_from_model": [[0,-1,0,10],[1,0,0,5],[0,0,1,0],[0,0,0,1]]},
            {"model": "assembly_table", "world_from_model": [[0.866,-0.5,0,4],[0.5,0.866,0,7],[0,0,1,0],[0,0,0,1]]}
        ],
        "stations": [[2, 5, 1.6], [12, 5, 1.6], [7, 1.5, 1.6]],
        "step_deg": 0.3, "range_noise_m": 0.003, "max_range_m": 40, "seed": 4
    });
    let scene_path = dir.join("scene.json");
    std::fs::write(&scene_path, scene.to_string()).expect("write scene");
    let scan = dir.join("hall.ply");
    ok(bin()
        .arg("simulate")
        .arg(&scene_path)
        .arg("--out")
        .arg(&scan));
    let gt: GroundTruth =
        serde_json::from_str(&std::fs::read_to_string(dir.join("hall.gt.json")).expect("gt"))
            .expect("gt json");
    let previous = gt.layout();
    let before = dir.join("before.json");
    std::fs::write(&before, serde_json::to_string(&previous).expect("json")).expect("write");
    let after = dir.join("after.json");
    ok(bin()
        .arg("register")
        .arg(&scan)
        .arg("--library")
        .arg(db)
        .arg("--initial")
        .arg(&before)
        .arg("--out")
        .arg(&after));
    let tracked: Layout =
        serde_json::from_str(&std::fs::read_to_string(&after).expect("after")).expect("layout");
    let ids: Vec<&str> = tracked
        .placements
        .iter()
        .map(|p| p.facility.as_str())
        .collect();
    assert_eq!(ids, ["F-0001", "F-0002", "F-0003"]);
    assert!(tracked.scan.points > 0 && !tracked.scan.sha256.is_empty());
    let d: serde_json::Value =
        serde_json::from_str(&ok(bin().arg("diff").arg(&before).arg(&after))).expect("diff json");
    assert_eq!(d["changes"].as_array().map(Vec::len), Some(0), "{d}");

    let out = bin()
        .arg("register")
        .arg(&scan)
        .arg("--initial")
        .arg(&before)
        .arg("--regions")
        .arg(&before)
        .arg("--out")
        .arg(dir.join("x.json"))
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every machine scanned as a variant of its model (stretched 5–10 % or cut
/// 15–30 %): the layout registered on the first scan, carried onto a rescan
/// from other stations, diffs empty (the models' slide is not a move), and a
/// 7 cm creep of one of them is reported moved by about that much.
#[test]
fn approximate_models_stay_put_and_their_creep_is_seen() {
    let params = RandomSceneParams {
        variants: scan2twin::sim::variant::VariantParams {
            share: 1.0,
            ..Default::default()
        },
        ..common::scenes::six_machine_hall()
    };
    let scene = sim::random_scene(&fixture().candidates, &params, 23).expect("scene");
    let (bank, track_params) = (bank(), TrackParams::default());
    // The first scan's layout as tracking fits it from the truth, with what it saw.
    let (out, cloud) = run_on(&scene, &layout_of(&scene));
    let mut first = out.layout;
    scan2twin::track::seen::observe(&cloud, &mut first, &bank, &track_params);
    assert!(first.placements.iter().all(|p| p.seen_m.is_some()));

    let mut again = scene.clone();
    let plan = FloorPlan::of_scene(&scene, LayoutParams::default());
    again.stations = pick_stations(&plan, 4, &mut Rng::new(98)).expect("stations");
    again.seed = 24;
    let d = diff(&first, &run(&again, &first).layout, &DiffParams::default());
    assert!(d.changes.is_empty(), "false changes: {:#?}", d.changes);

    let crept = &mut again.objects[0];
    crept.world_from_model[1][3] += 0.07;
    let id = crept.facility.clone();
    let d = diff(&first, &run(&again, &first).layout, &DiffParams::default());
    let kinds: Vec<_> = d
        .changes
        .iter()
        .map(|c| (c.kind, c.facility.clone()))
        .collect();
    assert_eq!(kinds, vec![(ChangeKind::Moved, id)], "{:#?}", d.changes);
    let moved_m = d.changes[0].translation_m.unwrap_or(0.0);
    assert!((moved_m - 0.07).abs() < 0.025, "moved {moved_m} m");
}
