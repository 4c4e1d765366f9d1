//! A region whose best-ranked candidates by size all fail is registered again
//! with the models ranked next: a library of near-duplicates (a 1 000-model
//! library's variants of one rack) can fill the best K with one family while
//! the machine's own model ranks just below them. Here K = 1 and a closed box
//! of the shelf's size (named to rank first in the tie) takes the one place.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::scenes::{placed, scanned_hall};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use scan2twin::cloud::Aabb;
use scan2twin::register::pipeline::RegionInput;
use scan2twin::register::region::{prepare_region, RegionParams};
use scan2twin::register::score::Verdict;
use scan2twin::sim::scanner::simulate;

#[test]
fn the_model_ranked_after_the_best_k_is_tried_when_they_all_fail() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lib.sqlite");
    let mut lib = common::models::library_of(&db, &["aws_warehouse/ShelfE_01.stl"]);
    let (mesh, min_z) = common::models::mesh_of(&lib, "ShelfE_01");

    let truth = Isometry3::from_parts(
        Translation3::new(6.0, 4.5, -min_z),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 20f64.to_radians()),
    );
    let scene = scanned_hall(
        [12.0, 9.0, 4.0],
        vec![placed("F-0001", "ShelfE_01", mesh, &truth)],
        vec![[2.0, 1.5, 1.6], [10.0, 1.0, 1.6]],
        0.2,
        3,
    );
    let cloud = simulate(&scene).unwrap().cloud;
    let (a, b) = scene.objects[0].world_bounds();
    let region = RegionInput {
        id: "R1".into(),
        bounds: Aabb {
            min: [a[0] - 0.2, a[1] - 0.2, -0.1],
            max: [b[0] + 0.2, b[1] + 0.2, b[2] + 0.2],
        },
    };
    // The decoy: a closed box of the size the shelf is seen at, which ranks
    // first by size (its deviation from the view is nil).
    let view = prepare_region(&cloud, &region.bounds, &RegionParams::default())
        .expect("the shelf is seen")
        .descriptor;
    common::models::import_cuboid(
        &mut lib,
        dir.path(),
        "AA_box",
        [0.0, 0.0, 0.0],
        [view.length_m, view.width_m, view.height_m],
    );
    let bank = scan2twin::twin::bank_from_library(lib).unwrap();
    let outcome = common::models::register_top_k(&cloud, region, &bank, 1);
    assert_eq!(
        outcome.considered.first().map(String::as_str),
        Some("AA_box")
    );
    assert_ne!(outcome.verdict, Verdict::Dummy);
    let best = &outcome.candidates[0];
    assert_eq!(best.model, "ShelfE_01");
    assert!(outcome.considered.iter().any(|m| m == "ShelfE_01"));
    assert!(outcome.asked.is_empty(), "{:?}", outcome.asked);
    let off_m = (best.world_from_model.translation.vector - truth.translation.vector)
        .xy()
        .norm();
    assert!(off_m < 0.03, "placed {off_m:.3} m off");
}
