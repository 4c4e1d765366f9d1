//! The simulator against geometry with an exact answer: a box hall seen from its
//! centre, a cube casting a shadow on a wall, and the bookkeeping of random
//! layouts and rescans.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::Arc;

use scan2twin::mesh::Mesh;
use scan2twin::sim::footprint::Footprint;
use scan2twin::sim::layout::{Candidate, LayoutParams, RandomSceneParams};
use scan2twin::sim::pose;
use scan2twin::sim::scene::{Hall, PlacedModel, ScannerParams};
use scan2twin::sim::shapes::{box_mesh, machine_mesh};
use scan2twin::sim::truth::{ChangeKind, Motion};
use scan2twin::sim::{
    self, GroundTruth, RescanParams, Scene, SceneFile, SimScan, LABEL_STRAY, LABEL_STRUCTURE,
};

fn hall_scene(size_m: [f64; 3], station: [f64; 3], scanner: ScannerParams) -> Scene {
    Scene {
        library: String::new(),
        hall: Hall::new(size_m),
        objects: vec![],
        stations: vec![station],
        scanner,
        seed: 7,
        transients: Vec::new(),
    }
}

/// Distance from `o` (inside) to the wall of the box [0, size] along unit `d`.
fn box_exit(size: [f64; 3], o: [f64; 3], d: [f64; 3]) -> f64 {
    (0..3)
        .filter(|&k| d[k] != 0.0)
        .map(|k| {
            if d[k] > 0.0 {
                (size[k] - o[k]) / d[k]
            } else {
                -o[k] / d[k]
            }
        })
        .fold(f64::INFINITY, f64::min)
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Range of each point from the station and the true range along its ray.
fn residuals(scan: &SimScan, size: [f64; 3], station: [f64; 3]) -> Vec<f64> {
    (0..scan.cloud.len())
        .map(|i| {
            let v = sub(scan.cloud.world(i), station);
            let r = norm(v);
            r - box_exit(size, station, v.map(|c| c / r))
        })
        .collect()
}

#[test]
fn box_hall_from_its_centre_puts_every_point_on_a_face_within_the_noise() {
    let size = [12.0, 8.0, 5.0];
    let station = [6.0, 4.0, 2.5];
    let sigma = 0.005;
    let params = ScannerParams {
        step_deg: 1.0,
        range_noise_m: sigma,
        stray_share: 0.0,
        ..Default::default()
    };
    let scan = sim::simulate(&hall_scene(size, station, params)).unwrap();

    assert_eq!(params.pattern(), (360, 141));
    assert_eq!(scan.cloud.len(), 360 * 141, "every ray hits a 12 m hall");
    assert!(scan.labels.iter().all(|&l| l == LABEL_STRUCTURE));

    let res = residuals(&scan, size, station);
    let worst = res.iter().fold(0.0f64, |m, r| m.max(r.abs()));
    let rms = (res.iter().map(|r| r * r).sum::<f64>() / res.len() as f64).sqrt();
    let mean = res.iter().sum::<f64>() / res.len() as f64;
    // 50 760 draws: beyond 5σ has odds 3·10⁻² for the whole scan; beyond 4σ would be expected.
    assert!(worst < 5.0 * sigma, "worst residual {worst}");
    assert!((rms / sigma - 1.0).abs() < 0.03, "rms {rms} for σ {sigma}");
    assert!(mean.abs() < 0.05 * sigma, "biased: mean {mean}");
    let beyond_4 = res.iter().filter(|r| r.abs() > 4.0 * sigma).count();
    assert!(beyond_4 <= 10, "{beyond_4} points beyond 4σ");

    // And each point lies on a face: within 5σ of one of the six planes, inside the box grown by 5σ.
    for i in 0..scan.cloud.len() {
        let p = scan.cloud.world(i);
        let to_face = (0..3)
            .map(|k| p[k].abs().min((p[k] - size[k]).abs()))
            .fold(f64::INFINITY, f64::min);
        assert!(
            to_face < 5.0 * sigma,
            "point {i} {p:?} is {to_face} m from every face"
        );
        assert!(
            (0..3).all(|k| p[k] > -5.0 * sigma && p[k] < size[k] + 5.0 * sigma),
            "point {i} {p:?} outside"
        );
    }
}

#[test]
fn without_noise_points_are_exact_and_max_range_cuts_exactly_the_far_rays() {
    let size = [12.0, 8.0, 5.0];
    let station = [6.0, 4.0, 2.5];
    let max_range_m = 5.0;
    let params = ScannerParams {
        step_deg: 1.0,
        range_noise_m: 0.0,
        stray_share: 0.0,
        max_range_m,
        ..Default::default()
    };
    let scan = sim::simulate(&hall_scene(size, station, params)).unwrap();

    // Count the rays within reach independently of the simulator.
    let (n_az, n_el) = params.pattern();
    let mut expected = 0;
    for r in 0..n_el {
        let el = (params.elevation_min_deg + r as f64).to_radians();
        for c in 0..n_az {
            let az = (c as f64).to_radians();
            let d = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
            if box_exit(size, station, d) <= max_range_m {
                expected += 1;
            }
        }
    }
    assert!(
        expected > 1000 && expected < n_az * n_el,
        "the test must cut some rays: {expected}"
    );
    assert_eq!(scan.cloud.len(), expected);
    let worst = residuals(&scan, size, station)
        .iter()
        .fold(0.0f64, |m, r| m.max(r.abs()));
    assert!(
        worst < 1e-5,
        "noise-free residual {worst} (f32 storage only)"
    );
}

/// Does the segment from `a` to `b` pass through the box [lo, hi]? (slab test)
fn segment_hits_box(a: [f64; 3], b: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..3 {
        let d = b[k] - a[k];
        if d.abs() < 1e-15 {
            if a[k] < lo[k] || a[k] > hi[k] {
                return false;
            }
            continue;
        }
        let (mut u, mut v) = ((lo[k] - a[k]) / d, (hi[k] - a[k]) / d);
        if u > v {
            std::mem::swap(&mut u, &mut v);
        }
        t0 = t0.max(u);
        t1 = t1.min(v);
        if t0 > t1 {
            return false;
        }
    }
    true
}

#[test]
fn a_cube_in_front_of_a_wall_shadows_it_and_hides_its_far_face() {
    let size = [12.0, 10.0, 4.0];
    let station = [2.0, 5.0, 1.0];
    let sigma = 0.002;
    let mut scene = hall_scene(
        size,
        station,
        ScannerParams {
            step_deg: 0.5,
            range_noise_m: sigma,
            stray_share: 0.0,
            ..Default::default()
        },
    );
    // Cube x ∈ [5, 6], y ∈ [4.5, 5.5], z ∈ [0, 2]: the station sees only its front face x = 5.
    scene.objects.push(PlacedModel {
        facility: "F-0001".into(),
        model: "cube".into(),
        mesh: Arc::new(box_mesh([-0.5, -0.5, 0.0], [0.5, 0.5, 2.0])),
        world_from_model: pose::upright([5.5, 5.0, 0.0], 0.0),
        variant: None,
    });
    let scan = sim::simulate(&scene).unwrap();

    let cube: Vec<[f64; 3]> = (0..scan.cloud.len())
        .filter(|&i| scan.labels[i] == 1)
        .map(|i| scan.cloud.world(i))
        .collect();
    assert!(cube.len() > 1000, "cube barely seen: {}", cube.len());
    for p in &cube {
        assert!(
            (p[0] - 5.0).abs() < 5.0 * sigma,
            "cube point {p:?} is not on the front face (far face x = 6 must get none)"
        );
        assert!(
            p[1] > 4.5 - 1e-4 && p[1] < 5.5 + 1e-4 && p[2] > -1e-4 && p[2] < 2.0 + 1e-4,
            "{p:?}"
        );
    }

    // No hall point may lie behind the cube as seen from the station (a 1 cm
    // smaller cube keeps grazing rays and noise out of the question).
    let (lo, hi) = ([5.01, 4.51, 0.01], [5.99, 5.49, 1.99]);
    let mut wall_beside = 0;
    for i in 0..scan.cloud.len() {
        if scan.labels[i] != LABEL_STRUCTURE {
            continue;
        }
        let p = scan.cloud.world(i);
        assert!(
            !segment_hits_box(station, p, lo, hi),
            "hall point {p:?} seen through the cube"
        );
        // The far wall x = 12: the front face's silhouette covers y ∈ 5 ± 0.5·10/3 there.
        if p[0] > 11.99 {
            assert!(
                !(3.4..=6.6).contains(&p[1]),
                "wall point {p:?} inside the shadow"
            );
            if (2.5..3.2).contains(&p[1]) {
                wall_beside += 1;
            }
        }
    }
    assert!(
        wall_beside > 100,
        "the wall beside the shadow must be scanned: {wall_beside}"
    );
}

fn candidates() -> Vec<Candidate> {
    (0..6)
        .map(|i| {
            Candidate::new(
                format!("machine_{i}"),
                machine_mesh(
                    i,
                    [
                        1.2 + 0.4 * i as f64,
                        0.8 + 0.2 * i as f64,
                        1.0 + 0.2 * i as f64,
                    ],
                ),
            )
        })
        .collect()
}

fn small_random_scene(seed: u64) -> Scene {
    let params = RandomSceneParams {
        hall: Hall::new([14.0, 10.0, 4.0]),
        machines: 3,
        stations: 2,
        scanner: ScannerParams {
            step_deg: 1.0,
            stray_share: 0.01,
            ..Default::default()
        },
        ..Default::default()
    };
    sim::random_scene(&candidates(), &params, seed).unwrap()
}

fn bits(scan: &SimScan) -> Vec<[u32; 3]> {
    scan.cloud
        .points
        .iter()
        .map(|p| p.map(f32::to_bits))
        .collect()
}

#[test]
fn same_scene_same_seed_same_bits_on_any_thread_count() {
    let scene = small_random_scene(5);
    let a = sim::simulate(&scene).unwrap();
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let b = one_thread.install(|| sim::simulate(&scene)).unwrap();
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.labels, b.labels);
    assert_eq!(a.cloud.sensor_origins, b.cloud.sensor_origins);

    let mut reseeded = scene.clone();
    reseeded.seed += 1;
    let c = sim::simulate(&reseeded).unwrap();
    let differ = a
        .cloud
        .points
        .iter()
        .zip(&c.cloud.points)
        .filter(|(p, q)| p != q)
        .count();
    assert!(
        differ as f64 > 0.9 * a.cloud.len().min(c.cloud.len()) as f64,
        "other seed, other noise: only {differ} differ"
    );
}

#[test]
fn stray_points_are_the_asked_share_and_float_before_the_surface() {
    let size = [12.0, 8.0, 5.0];
    let station = [6.0, 4.0, 2.5];
    let params = ScannerParams {
        step_deg: 1.0,
        range_noise_m: 0.0,
        stray_share: 0.02,
        ..Default::default()
    };
    let scan = sim::simulate(&hall_scene(size, station, params)).unwrap();
    let strays: Vec<usize> = (0..scan.cloud.len())
        .filter(|&i| scan.labels[i] == LABEL_STRAY)
        .collect();
    let share = strays.len() as f64 / scan.cloud.len() as f64;
    assert!((0.016..0.024).contains(&share), "stray share {share}");
    let res = residuals(&scan, size, station);
    for &i in &strays {
        assert!(res[i] < -1e-6, "stray {i} is not in front of the surface");
    }
}

#[test]
fn a_random_hall_with_eight_machines_is_seen_and_its_truth_adds_up() {
    let params = RandomSceneParams {
        scanner: ScannerParams {
            step_deg: 0.5,
            ..Default::default()
        },
        ..Default::default()
    };
    let scene = sim::random_scene(&candidates(), &params, 21).unwrap();
    assert_eq!(scene.objects.len(), 8);
    let scan = sim::simulate(&scene).unwrap();
    let gt = GroundTruth::of_scene(&scene, Some(&scan));
    let seen: Vec<u64> = gt
        .placements
        .iter()
        .map(|p| p.points.unwrap_or(0))
        .collect();
    assert!(
        seen.iter().all(|&n| n > 200),
        "every machine is seen from some station: {seen:?}"
    );
    let on_models: u64 = seen.iter().sum();
    let other = scan
        .labels
        .iter()
        .filter(|&&l| l == LABEL_STRUCTURE || l == LABEL_STRAY)
        .count() as u64;
    assert_eq!(on_models + other, scan.cloud.len() as u64);
    let ids: Vec<&str> = gt.placements.iter().map(|p| p.facility.as_str()).collect();
    assert_eq!(
        ids,
        ["F-0001", "F-0002", "F-0003", "F-0004", "F-0005", "F-0006", "F-0007", "F-0008"]
    );
    // Deterministic bytes.
    assert_eq!(
        sim::truth::to_json(&gt).unwrap(),
        sim::truth::to_json(&GroundTruth::of_scene(&scene, Some(&scan))).unwrap()
    );
}

#[test]
fn truth_reports_the_model_extent_whatever_its_heading() {
    let mesh = Arc::new(box_mesh([0.0, 0.0, 0.0], [1.0, 2.5, 1.5]));
    let o = PlacedModel {
        facility: "F-0007".into(),
        model: "b".into(),
        mesh,
        world_from_model: pose::upright([4.0, 3.0, 0.0], 0.7),
        variant: None,
    };
    let t = sim::truth::TruePlacement::of(&o, None);
    for (got, want) in t.extent_m.iter().zip([2.5, 1.0, 1.5]) {
        assert!((got - want).abs() < 1e-6, "{:?}", t.extent_m);
    }
    assert!((t.yaw_deg - 0.7f64.to_degrees()).abs() < 1e-9);
    assert_eq!(t.position_mm, [4000.0, 3000.0, 0.0]);
}

#[test]
fn rescan_moves_turns_creeps_removes_and_adds_as_specified() {
    let scene = sim::random_scene(&candidates(), &RandomSceneParams::default(), 3).unwrap();
    let arrivals = vec![Candidate::new(
        "newcomer",
        machine_mesh(99, [2.0, 1.0, 1.2]),
    )];
    let re = sim::rescan(&scene, &arrivals, 11, &RescanParams::default()).unwrap();
    assert_eq!(
        re,
        sim::rescan(&scene, &arrivals, 11, &RescanParams::default()).unwrap(),
        "deterministic"
    );

    let ch = &re.changes.changes;
    let by = |m: Motion| ch.iter().find(|c| c.motion == Some(m)).unwrap();
    assert_eq!(ch.len(), 5);
    assert!(
        ch.windows(2).all(|w| w[0].facility < w[1].facility),
        "sorted by facility"
    );

    let large = by(Motion::LargeMove);
    assert!(large.translation_m.unwrap() >= 2.0);

    let turn = by(Motion::Turn);
    let rot = turn.rotation_deg.unwrap();
    assert!((10.0..=90.0).contains(&rot), "turn {rot}°");
    // In place: the floor point the outline was centred on stays where it was.
    let mesh = &scene
        .objects
        .iter()
        .find(|o| o.facility == turn.facility)
        .unwrap()
        .mesh;
    let c0 = Footprint::of_mesh(mesh, &turn.before.unwrap())
        .center()
        .unwrap();
    let model_from_world = pose::to_matrix(&turn.before.unwrap())
        .try_inverse()
        .unwrap();
    let pivot_in_model =
        model_from_world.transform_point(&nalgebra::Point3::new(c0[0], c0[1], 0.0));
    let pivot_after = pose::apply(
        &turn.after.unwrap(),
        [pivot_in_model.x, pivot_in_model.y, pivot_in_model.z],
    );
    assert!(
        (pivot_after[0] - c0[0]).hypot(pivot_after[1] - c0[1]) < 1e-9,
        "turned about {pivot_after:?}, not {c0:?}"
    );

    let creep = by(Motion::Creep);
    let d = creep.translation_m.unwrap();
    assert!((0.05..=0.10 + 1e-12).contains(&d), "creep {d} m");
    assert!(creep.rotation_deg.unwrap() < 1e-9);

    let removed: Vec<_> = ch
        .iter()
        .filter(|c| c.kind == ChangeKind::Removed)
        .collect();
    let added: Vec<_> = ch.iter().filter(|c| c.kind == ChangeKind::Added).collect();
    assert_eq!((removed.len(), added.len()), (1, 1));
    assert_eq!(added[0].facility, "F-0009");
    assert_eq!(added[0].model, "newcomer");

    // The new scene: removed gone, added present, ids stable, unchanged untouched.
    let ids: Vec<&str> = re
        .scene
        .objects
        .iter()
        .map(|o| o.facility.as_str())
        .collect();
    assert!(!ids.contains(&removed[0].facility.as_str()));
    assert!(ids.contains(&"F-0009"));
    assert_eq!(re.changes.unchanged.len(), 4);
    for id in &re.changes.unchanged {
        let a = scene.objects.iter().find(|o| &o.facility == id).unwrap();
        let b = re.scene.objects.iter().find(|o| &o.facility == id).unwrap();
        assert_eq!(a.world_from_model, b.world_from_model);
    }
    for c in ch.iter().filter(|c| c.kind == ChangeKind::Moved) {
        let b = re
            .scene
            .objects
            .iter()
            .find(|o| o.facility == c.facility)
            .unwrap();
        assert_eq!(Some(b.world_from_model), c.after);
    }
    // Still apart, stations moved.
    let outlines: Vec<Footprint> = re.scene.objects.iter().map(|o| o.footprint()).collect();
    for i in 0..outlines.len() {
        for j in i + 1..outlines.len() {
            assert!(outlines[i].clear_of(&outlines[j], LayoutParams::default().clearance_m - 1e-6));
        }
    }
    assert_ne!(re.scene.stations, scene.stations);
    assert_eq!(re.scene.stations.len(), 4);

    // The changed scene survives the file round trip with its ids.
    let file = SceneFile::from_json(&re.scene.to_file().to_json()).unwrap();
    let meshes: Vec<(String, Arc<Mesh>)> = re
        .scene
        .objects
        .iter()
        .map(|o| (o.model.clone(), o.mesh.clone()))
        .collect();
    let again = Scene::resolve(&file, |name| {
        meshes
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, m)| (**m).clone())
            .ok_or("unknown model")
    })
    .unwrap();
    // serde_json parses floats to within an ulp unless its `float_roundtrip` feature is on.
    assert_eq!(again.objects.len(), re.scene.objects.len());
    for (a, b) in again.objects.iter().zip(&re.scene.objects) {
        assert_eq!(
            (&a.facility, &a.model, &a.mesh),
            (&b.facility, &b.model, &b.mesh)
        );
        assert!(close(&a.world_from_model, &b.world_from_model));
    }
    for (a, b) in again.stations.iter().zip(&re.scene.stations) {
        assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-12));
    }
    assert_eq!(
        (again.seed, &again.hall, again.scanner),
        (re.scene.seed, &re.scene.hall, re.scene.scanner)
    );
}

fn close(a: &pose::RowMajor4, b: &pose::RowMajor4) -> bool {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .all(|(x, y)| (x - y).abs() < 1e-12)
}

#[test]
fn agv_rescan_puts_stations_on_a_path_at_varying_heights() {
    let scene = sim::random_scene(&candidates(), &RandomSceneParams::default(), 4).unwrap();
    let params = RescanParams {
        agv: true,
        stations: Some(8),
        ..Default::default()
    };
    let re = sim::rescan(&scene, &[], 12, &params).unwrap();
    assert_eq!(re.scene.stations.len(), 8);
    let heights: Vec<f64> = re.scene.stations.iter().map(|s| s[2]).collect();
    assert!(
        heights.iter().all(|h| (0.5..=2.0).contains(h)),
        "{heights:?}"
    );
    let spread = heights.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - heights.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(spread > 0.3, "heights should vary: {heights:?}");
    // With no arrival list the newcomer is one of the hall's own models.
    let added = re
        .changes
        .changes
        .iter()
        .find(|c| c.kind == ChangeKind::Added)
        .unwrap();
    assert!(scene.objects.iter().any(|o| o.model == added.model));
}

#[test]
fn sidecars_sit_beside_the_scan_and_unknown_formats_are_refused() {
    let dir = std::env::temp_dir().join(format!("scan2twin-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (gt_path, changes_path) = sim::sidecar_paths(&dir.join("hall.ply"));
    assert_eq!(gt_path, dir.join("hall.gt.json"));
    assert_eq!(changes_path, dir.join("hall.changes.json"));

    let scene = small_random_scene(1);
    let gt = GroundTruth::of_scene(&scene, None);
    sim::write_json(&gt_path, &gt).unwrap();
    let back: GroundTruth =
        serde_json::from_str(&std::fs::read_to_string(&gt_path).unwrap()).unwrap();
    assert_eq!(back.placements.len(), gt.placements.len());
    for (a, b) in back.placements.iter().zip(&gt.placements) {
        assert_eq!((&a.facility, &a.model), (&b.facility, &b.model));
        assert!(close(&a.world_from_model, &b.world_from_model));
    }

    let scan = sim::simulate(&scene).unwrap();
    let e = sim::write_outputs(&dir.join("hall.xyz"), &scan, &gt, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("hall.xyz") && e.contains("extension"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
