//! A machine without CAD, tracked as a scanned model (prints figures;
//! `cargo bench --bench scanned_hall`).
//!
//! Per seed: a random hall (8 machines, columns) is scanned; one machine's model
//! (one the hall holds once) is left out of the library, so the first scan,
//! registered automatically, makes it a dummy (or whatever it takes it for).
//! That facility's points become a scanned model (`scanned::import_from_scan`
//! on the facility's box, then `scanned::adopt`), exactly as
//! `library import-from-scan --facility` does. The machine is then moved (≥ 2 m,
//! any heading) and the hall scanned again from other stations; tracking must
//! keep the facility id, report it `moved` and nothing else, and place the
//! scanned model where the machine now stands: ADD-S of the machine's true mesh
//! carried by the placed pose against the true pose (the mean distance from
//! each vertex to the nearest true one, so that a symmetric machine turned
//! onto itself counts as right) within 2 cm; ADD (no symmetry) beside it.
//!
//! Arguments: `--seeds N` (default 10), `--first S` (first seed).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;

use scan2twin::cloud::kdtree::KdTree;
use scan2twin::layout::{ChangeKind, Pose, ScanRef};
use scan2twin::library::{ImportSettings, Library};
use scan2twin::rng::Rng;
use scan2twin::scanned::{self, box_of, CutParams, Source};
use scan2twin::sim::layout::{pick_stations, FloorPlan, LayoutParams};

use scan2twin::sim::score::IdMap;
use scan2twin::sim::{self, GroundTruth};
use scan2twin::twin::{ScanInput, Twin, TwinParams};

mod common;
use common::{init_logging, model_files, BenchLibrary};

/// ADD (mean distance of `points` between their place at `a` and at `b`) and
/// ADD-S (mean distance from each point at `a` to the nearest point at `b`: a
/// symmetric machine turned onto itself is right).
fn add_m(points: &[[f64; 3]], a: &Pose, b: &Pose) -> (f64, f64) {
    let at = |pose: &Pose| -> Vec<[f32; 3]> {
        points
            .iter()
            .map(|p| pose.apply(*p).map(|v| v as f32))
            .collect()
    };
    let (pa, pb) = (at(a), at(b));
    let tree = KdTree::build(&pb);
    let n = points.len().max(1) as f64;
    let add = pa
        .iter()
        .zip(&pb)
        .map(|(u, v)| {
            (0..3)
                .map(|k| f64::from(u[k] - v[k]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .sum::<f64>()
        / n;
    let adds = pa
        .iter()
        .map(|u| {
            tree.k_nearest(u, 1)
                .first()
                .map_or(f64::INFINITY, |nb| f64::from(nb.distance_sq_m2).sqrt())
        })
        .sum::<f64>()
        / n;
    (add, adds)
}

fn main() {
    init_logging();
    let args: Vec<String> = std::env::args().collect();
    let seeds: u64 = common::arg(&args, "--seeds").unwrap_or(10);
    let first: u64 = common::arg(&args, "--first").unwrap_or(1);
    let bench = BenchLibrary::build("scanned-hall");
    let scene_params = common::columned_hall();
    let (mut right, mut runs) = (0, 0);
    let mut adds = Vec::new();
    for seed in first..first + seeds {
        let t0 = Instant::now();
        let scene = sim::random_scene(&bench.candidates, &scene_params, 300 + seed).expect("scene");
        // The machine without CAD: one whose model the hall holds once.
        let once: Vec<usize> = (0..scene.objects.len())
            .filter(|&k| {
                scene
                    .objects
                    .iter()
                    .filter(|o| o.model == scene.objects[k].model)
                    .count()
                    == 1
            })
            .collect();
        let Some(&k) = once.get(seed as usize % once.len().max(1)) else {
            println!("seed {seed}: every model appears twice; skipped");
            continue;
        };
        let (no_cad, truth_id) = (
            scene.objects[k].model.clone(),
            scene.objects[k].facility.clone(),
        );
        // The library without that model.
        let dir = bench.dir.join(format!("seed-{seed}"));
        std::fs::create_dir_all(&dir).unwrap();
        let db = dir.join("lib.sqlite");
        let files: Vec<_> = model_files()
            .into_iter()
            .filter(|f| f.file_stem().and_then(|s| s.to_str()) != Some(no_cad.as_str()))
            .collect();
        Library::open(&db)
            .unwrap()
            .import(&files, &ImportSettings::default(), |_| {});
        let twin = Twin::open(&db, TwinParams::default()).expect("twin");
        let scan1 = sim::simulate(&scene).expect("simulate");
        let report = twin
            .process_cloud(
                scan1.cloud.clone(),
                ScanRef::default(),
                &ScanInput::default(),
                None,
            )
            .expect("first scan");
        let centre = |p: &scan2twin::layout::Placement| twin.footprint_centre(p);
        let ids = IdMap::by_footprint(
            &report.layout,
            &GroundTruth::of_scene(&scene, None),
            &centre,
            1.0,
        );
        let Some(facility) = ids
            .0
            .iter()
            .find(|(_, t)| **t == truth_id)
            .map(|(f, _)| f.clone())
        else {
            println!("seed {seed}: {no_cad} ({truth_id}) not found in the first scan  ← not right");
            runs += 1;
            continue;
        };
        let placed = report.layout.facility(&facility).unwrap().clone();
        // Its points become a model, as `library import-from-scan --facility` does.
        let mut lib = Library::open(&db).unwrap();
        let name = format!("scanned_{}", no_cad.to_lowercase());
        let made = match scanned::import_from_scan(
            &mut lib,
            &scan1.cloud,
            &box_of(&placed),
            &name,
            &Source {
                scan: "S-000001".into(),
                facility: Some(facility.clone()),
            },
            &CutParams::default(),
        ) {
            Ok(m) => m,
            Err(e) => {
                println!("seed {seed}: {no_cad} as {facility} ({}) could not be cut out: {e}  ← not right", placed.model);
                runs += 1;
                continue;
            }
        };
        drop(lib);
        let (previous, _) = scanned::adopt(&report.layout, &facility, &made).unwrap();
        let twin = Twin::open(&db, TwinParams::default()).expect("twin");
        // The machine moves ≥ 2 m; the hall is scanned from other stations.
        let mut moved = scene.clone();
        let plan = FloorPlan::of_scene(&scene, LayoutParams::default());
        let before = scene.objects[k].world_from_model;
        let mut rng = Rng::new(700 + seed);
        let Some((after, _)) =
            plan.draw_free_pose_where(&scene.objects[k].mesh, &mut rng, None, |a| {
                sim::pose::translation_between_m(&before, a) >= 2.0
            })
        else {
            println!("seed {seed}: no free place to move {no_cad} to; skipped");
            continue;
        };
        moved.objects[k].world_from_model = after;
        let plan = FloorPlan::of_scene(&moved, LayoutParams::default());
        moved.stations = pick_stations(&plan, 4, &mut Rng::new(1000 + seed)).expect("stations");
        moved.seed = 1000 + seed;
        let scan2 = sim::simulate(&moved).expect("simulate");
        let t1 = Instant::now();
        let next = twin
            .process_cloud(
                scan2.cloud,
                ScanRef::default(),
                &ScanInput::default(),
                Some(&previous),
            )
            .expect("rescan");
        let track_secs = t1.elapsed().as_secs_f64();
        let diff = next.diff.clone().unwrap_or_default();
        let (m1, m2) = (Pose::from_rows(&before), Pose::from_rows(&after));
        let truth = m2.compose(&m1.inverse()).compose(&made.world_from_model);
        let now = next.layout.facility(&facility);
        // The whole machine (its true mesh, not only the scanned side), carried
        // by the placed pose and by the true one.
        let mesh_in_model: Vec<[f64; 3]> = scene.objects[k]
            .mesh
            .vertices
            .iter()
            .map(|v| {
                made.world_from_model
                    .inverse()
                    .apply(m1.apply(v.map(f64::from)))
            })
            .collect();
        let (add, add_s) = now.map_or((f64::INFINITY, f64::INFINITY), |p| {
            add_m(&mesh_in_model, &p.pose(), &truth)
        });
        let how = next
            .facilities
            .iter()
            .find(|t| t.facility == facility)
            .map(|t| format!("{:?}", t.resolution))
            .unwrap_or_default();
        let fit = now.map_or(String::new(), |p| {
            format!(
                "fitness {:.2} coverage {:.2} rmse {:.1} mm",
                p.fitness,
                p.coverage,
                p.rmse_m * 1e3
            )
        });
        let reported_move = diff
            .changes
            .iter()
            .any(|c| c.kind == ChangeKind::Moved && c.facility == facility);
        let others: Vec<String> = diff
            .changes
            .iter()
            .filter(|c| c.facility != facility || c.kind != ChangeKind::Moved)
            .map(|c| format!("{:?} {} {}", c.kind, c.facility, c.model))
            .collect();
        let same_model = now.is_some_and(|p| p.model == name);
        for c in diff.changes.iter().filter(|c| c.kind == ChangeKind::Added) {
            if let Some(p) = next.layout.facility(&c.facility) {
                let tried: Vec<String> = p
                    .candidates
                    .iter()
                    .take(6)
                    .map(|c| match &c.rejected {
                        Some(why) => format!("{} set aside: {why}", c.model),
                        None => format!(
                            "{} rmse {:.1} mm fitness {:.2} coverage {:.2}",
                            c.model,
                            c.rmse_m * 1e3,
                            c.fitness,
                            c.coverage
                        ),
                    })
                    .collect();
                println!(
                    "   added {} {} {:?}: tried {tried:?}; {:?}",
                    p.facility, p.model, p.extent_m, p.reason
                );
            }
        }
        let ok = same_model && reported_move && add_s <= 0.02 && others.is_empty();
        runs += 1;
        right += usize::from(ok);
        adds.push(add_s);
        println!(
            "seed {seed}: {no_cad} ({truth_id}) first scan {facility} {} {:?}; scanned model {} points (floor {}, strays {}, neighbours {} removed); moved {:.2} m: {} {}, ADD-S {:.1} mm (ADD {:.1} mm; {how}, {fit}), other changes {others:?}; track {track_secs:.1} s, seed {:.0} s{}",
            placed.model,
            placed.status,
            made.cut.points.len(),
            made.cut.floor,
            made.cut.strays,
            made.cut.neighbours,
            sim::pose::translation_between_m(&before, &after),
            now.map_or("gone".to_string(), |p| format!("{} {:?}", p.model, p.status)),
            if reported_move { "reported moved" } else { "NOT reported moved" },
            add_s * 1e3,
            add * 1e3,
            t0.elapsed().as_secs_f64(),
            if ok { "" } else { "  ← not right" }
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
    adds.sort_by(f64::total_cmp);
    println!(
        "SCANNED hall: {right}/{runs} seeds with the scanned model tracked through its move (same id, moved, ADD-S ≤ 2 cm, nothing else); median ADD-S {:.1} mm",
        adds.get(adds.len() / 2).copied().unwrap_or(f64::NAN) * 1e3
    );
    let _ = std::fs::remove_dir_all(&bench.dir);
}
