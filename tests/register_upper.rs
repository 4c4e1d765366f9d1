//! A tall machine with a low neighbour against it: the view holds both (the
//! table stands within the join gap), so it is wider than the machine's model,
//! and a library with models nearer that view in size ranks the machine's own
//! model low among those smaller than the view. The view's upper part, above
//! the table, is the shelf alone: the models sized for it are tried too.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::scenes::{placed, scanned_hall};

use std::path::Path;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use scan2twin::cloud::Aabb;
use scan2twin::library::Library;
use scan2twin::mesh::primitives::cuboid;
use scan2twin::register::pipeline::RegionInput;
use scan2twin::register::score::Verdict;
use scan2twin::sim::scanner::simulate;

/// Imports a closed box of `size_m` standing on z = 0, centred on the origin.
fn box_of(lib: &mut Library, dir: &Path, name: &str, size_m: [f64; 3]) {
    let half = [size_m[0] / 2.0, size_m[1] / 2.0];
    common::models::import_cuboid(
        lib,
        dir,
        name,
        [-half[0], -half[1], 0.0],
        [half[0], half[1], size_m[2]],
    );
}

#[test]
fn a_tall_machine_is_found_by_its_upper_part_when_a_low_neighbour_widens_the_view() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lib.sqlite");
    let mut lib = common::models::library_of(&db, &["aws_warehouse/ShelfE_01.stl"]);
    let (mesh, min_z) = common::models::mesh_of(&lib, "ShelfE_01");
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for v in &mesh.vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k] as f64);
            hi[k] = hi[k].max(v[k] as f64);
        }
    }
    let (long, short) = if hi[0] - lo[0] >= hi[1] - lo[1] {
        (0, 1)
    } else {
        (1, 0)
    };
    let (length_m, width_m, height_m) = (hi[long] - lo[long], hi[short] - lo[short], hi[2] - lo[2]);
    // Boxes as big as the shelf and the table together (the first pass and
    // the models ranked next), and one smaller than that view but nearer it
    // in size than the shelf.
    let both = [length_m + 0.08, width_m + 1.05, height_m + 0.05];
    box_of(&mut lib, dir.path(), "AA_box", both);
    box_of(
        &mut lib,
        dir.path(),
        "AB_box",
        [both[0] + 0.1, both[1] + 0.1, both[2] + 0.1],
    );
    box_of(
        &mut lib,
        dir.path(),
        "AC_box",
        [length_m - 0.4, width_m + 0.4, height_m - 0.1],
    );
    let bank = scan2twin::twin::bank_from_library(lib).unwrap();

    let truth = Isometry3::from_parts(
        Translation3::new(6.0, 4.5, -min_z),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 20f64.to_radians()),
    );
    // The table (1.3 × 0.9 × 0.73 m) 8 cm from the shelf's long side.
    let mut centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
    centre[short] = hi[short] + 0.08 + 0.45;
    let table_at = truth * Point3::new(centre[0], centre[1], min_z);
    let mut half = [0.0; 2];
    half[long] = 0.65;
    half[short] = 0.45;
    let table = cuboid([-half[0], -half[1], 0.0], [half[0], half[1], 0.73]);
    let table_pose = Isometry3::from_parts(
        Translation3::new(table_at.x, table_at.y, 0.0),
        truth.rotation,
    );
    let scene = scanned_hall(
        [12.0, 9.0, 4.0],
        vec![
            placed("F-0001", "ShelfE_01", mesh, &truth),
            placed("F-0002", "table", table, &table_pose),
        ],
        vec![[2.0, 1.5, 1.6], [10.0, 1.0, 1.6], [9.0, 8.0, 1.6]],
        0.2,
        3,
    );
    let cloud = simulate(&scene).unwrap().cloud;
    // A region drawn around the shelf and the table together.
    let (a, b) = scene.objects[0].world_bounds();
    let (c, d) = scene.objects[1].world_bounds();
    let region = RegionInput {
        id: "R1".into(),
        bounds: Aabb {
            min: [a[0].min(c[0]) - 0.1, a[1].min(c[1]) - 0.1, -0.1],
            max: [b[0].max(d[0]) + 0.1, b[1].max(d[1]) + 0.1, b[2] + 0.2],
        },
    };
    let outcome = common::models::register_top_k(&cloud, region, &bank, 1);
    assert_ne!(outcome.verdict, Verdict::Dummy);
    let best = &outcome.candidates[0];
    assert_eq!(best.model, "ShelfE_01");
    let off_m = (best.world_from_model.translation.vector - truth.translation.vector)
        .xy()
        .norm();
    assert!(off_m < 0.03, "placed {off_m:.3} m off");
}
