//! Registration of a machine seen sparsely, from far away and from one side,
//! in a merged scan (no station origins): a pallet jack 10 m from the scanner
//! leaves a few hundred points on its forks and handle tubes, too few for each
//! point's own plane, and its view's rectangle can lie turned off the model's.
//! It must still be placed with its own model, at its true pose.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::scenes::{placed, scanned_hall};

use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use scan2twin::cloud::{Aabb, PointCloud};
use scan2twin::io::read_cloud;
use scan2twin::mesh::Mesh;
use scan2twin::register::bank::ModelBank;
use scan2twin::register::pipeline::{register_regions, RegionInput, RegisterParams};
use scan2twin::register::score::Verdict;
use scan2twin::sim::pose::{from_matrix, yaw_deg};
use scan2twin::sim::scanner::simulate;

const MODELS: [&str; 4] = [
    "aws_warehouse/PalletJackB_01.stl",
    "aws_warehouse/Bucket_01.stl",
    "gazebo/euro_pallet.stl",
    "aws_warehouse/DeskC_01.stl",
];

/// The bank of [`MODELS`] (its library in `dir`) and the pallet jack's mesh
/// with its lowest z.
fn bank(dir: &Path) -> (ModelBank, Mesh, f64) {
    let lib = common::models::library_of(&dir.join("lib.sqlite"), &MODELS);
    let (mesh, min_z) = common::models::mesh_of(&lib, "PalletJackB_01");
    (
        scan2twin::twin::bank_from_library(lib).unwrap(),
        mesh,
        min_z,
    )
}

/// A region around the box `lo`..`hi` with a margin, floor included.
fn region_around(lo: [f64; 3], hi: [f64; 3]) -> RegionInput {
    RegionInput {
        id: "R1".into(),
        bounds: Aabb {
            min: [lo[0] - 0.4, lo[1] - 0.4, -0.1],
            max: [hi[0] + 0.4, hi[1] + 0.4, hi[2] + 0.3],
        },
    }
}

/// The view tracking's cluster had of a pallet jack moved far in a merged
/// rescan (benches/rescan.rs, merged seed 2), on a flat floor: GICP slid on its
/// 227 points (fitness 0.39, a dummy) until the re-run without early exits
/// aligned it point-to-plane from turned guesses too.
#[test]
fn a_pallet_jack_seen_with_227_points_is_placed() {
    let dir = tempfile::tempdir().unwrap();
    let (bank, _, _) = bank(dir.path());
    let view = read_cloud(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/register_sparse/pallet_jack_view.xyz"
    )))
    .unwrap()
    .cloud;
    let b = view.bounds().unwrap();
    let mut points: Vec<[f32; 3]> = (0..view.len())
        .map(|i| view.world(i).map(|c| c as f32))
        .collect();
    // The floor around it, a 2 cm grid as the ingest leaves it.
    let (x0, y0) = (b.min[0] - 0.5, b.min[1] - 0.5);
    for i in 0..((b.max[0] - x0 + 0.5) / 0.02) as usize {
        for j in 0..((b.max[1] - y0 + 0.5) / 0.02) as usize {
            points.push([
                (x0 + i as f64 * 0.02) as f32,
                (y0 + j as f64 * 0.02) as f32,
                0.0,
            ]);
        }
    }
    let cloud = PointCloud::from_points([0.0; 3], points);
    let region = region_around(b.min, b.max);
    let outcome = &register_regions(&cloud, &[region], &bank, &RegisterParams::default())[0];
    let best = outcome.candidates.first().expect("a candidate");
    eprintln!(
        "{:?} {} fitness {:.3} coverage {:.3}",
        outcome.verdict, best.model, best.fit.fitness, best.fit.coverage
    );
    assert_eq!(outcome.verdict, Verdict::Placed);
    assert_eq!(best.model, "PalletJackB_01");
    assert!(best.fit.fitness > 0.9, "fitness {:.3}", best.fit.fitness);
}

/// Simulated far views from one or two stations, merged, at turns all round.
#[test]
fn far_pallet_jacks_seen_from_one_side_are_placed_at_their_poses() {
    let dir = tempfile::tempdir().unwrap();
    let (bank, mesh, min_z) = bank(dir.path());

    let mut worst = (0.0f64, 0.0f64);
    for k in 0..6 {
        let (yaw, x, y) = (
            k as f64 * 60.0 + 7.0,
            9.0 + (k % 3) as f64,
            5.0 + (k % 4) as f64 * 0.8,
        );
        let truth = Isometry3::from_parts(
            Translation3::new(x, y, -min_z),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw.to_radians()),
        );
        let stations = if k % 2 == 0 {
            vec![[1.5, 1.5, 1.6]]
        } else {
            vec![[1.5, 1.5, 1.6], [12.5, 1.0, 0.8]]
        };
        let scene = scanned_hall(
            [14.0, 10.0, 4.0],
            vec![placed("F-0001", "PalletJackB_01", mesh.clone(), &truth)],
            stations,
            0.15,
            7 + k as u64,
        );
        let mut cloud = simulate(&scene).unwrap().cloud;
        // A merged export: no station origins.
        cloud.sensor_origins.clear();
        let (lo, hi) = scene.objects[0].world_bounds();
        let region = region_around(lo, hi);
        let outcome = &register_regions(&cloud, &[region], &bank, &RegisterParams::default())[0];
        let best = outcome.candidates.first().expect("a candidate");
        eprintln!(
            "yaw {yaw}°: {} points, {:?} {} fitness {:.3} coverage {:.3}",
            outcome.points, outcome.verdict, best.model, best.fit.fitness, best.fit.coverage
        );
        assert_eq!(outcome.verdict, Verdict::Placed, "yaw {yaw}°");
        assert_eq!(best.model, "PalletJackB_01", "yaw {yaw}°");
        let found = best.world_from_model;
        let off_m = (found.translation.vector - truth.translation.vector)
            .xy()
            .norm();
        let turn = yaw_deg(&from_matrix(&found.to_homogeneous())) - yaw;
        let turn_deg = (turn + 180.0).rem_euclid(360.0) - 180.0;
        worst = (worst.0.max(off_m), worst.1.max(turn_deg.abs()));
        assert!(
            off_m < 0.03 && turn_deg.abs() < 2.0,
            "yaw {yaw}°: placed {off_m:.3} m and {turn_deg:.2}° off"
        );
    }
    eprintln!("worst: {:.1} mm, {:.2}°", worst.0 * 1e3, worst.1);
}
