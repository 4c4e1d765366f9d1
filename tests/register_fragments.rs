//! A machine that segmentation cut in two (a cluttered pallet whose middle
//! the stations did not see): neither fragment fits a model alone, the two
//! registered as one do. Automatic registration must place the machine once,
//! with its own model at its pose, and leave no placement on the other part.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::scenes::{placed, scanned_hall};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use scan2twin::register::pipeline::{register_segmented, RegisterParams};
use scan2twin::register::score::Verdict;
use scan2twin::segment::{segment, Region, SegmentParams, LABEL_CLUTTER, LABEL_STRUCTURE};
use scan2twin::sim::scanner::simulate;

const MODELS: [&str; 5] = [
    "aws_warehouse/ClutteringD_01.stl",
    "aws_warehouse/ClutteringA_01.stl",
    "gazebo/warehouse_robot.stl",
    "ariac/agv.stl",
    "ariac/workcell_shelf.stl",
];

#[test]
fn a_machine_cut_in_two_is_placed_once_whole() {
    let dir = tempfile::tempdir().unwrap();
    let lib = common::models::library_of(&dir.path().join("lib.sqlite"), &MODELS);
    let (mesh, min_z) = common::models::mesh_of(&lib, "ClutteringD_01");
    let bank = scan2twin::twin::bank_from_library(lib).unwrap();

    // Turned a quarter: its 1.5 m side runs along x, from 5.25 to 6.75 m.
    let truth = Isometry3::from_parts(
        Translation3::new(6.0, 5.0, -min_z),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 90f64.to_radians()),
    );
    let scene = scanned_hall(
        [12.0, 10.0, 4.0],
        vec![placed("F-0001", "ClutteringD_01", mesh, &truth)],
        vec![[2.0, 2.0, 1.6], [10.0, 8.0, 1.6]],
        0.2,
        5,
    );
    let cloud = simulate(&scene).unwrap().cloud;
    let mut seg = segment(&cloud, &SegmentParams::default());
    // The machine's region (specks beside the tripods may be regions too).
    let machine = (0..seg.regions.len())
        .max_by_key(|&r| seg.regions[r].points)
        .unwrap() as u32
        + 1;
    assert!(
        seg.regions[machine as usize - 1].points > 10_000,
        "{:?}",
        seg.regions
    );

    // Cut it at x = 5.85 m: points within 7 cm of the cut go (unseen), the
    // rest beyond it become a second region.
    let cut_x = 5.85;
    let mut bounds = [[f64::INFINITY; 3], [f64::NEG_INFINITY; 3]];
    let mut second = [[f64::INFINITY; 3], [f64::NEG_INFINITY; 3]];
    let (mut first_points, mut second_points) = (0, 0);
    for (i, label) in seg.labels.iter_mut().enumerate() {
        if *label != machine {
            if *label != LABEL_STRUCTURE {
                *label = LABEL_CLUTTER;
            }
            continue;
        }
        let w = cloud.world(i);
        let b = if (w[0] - cut_x).abs() < 0.07 {
            *label = LABEL_STRUCTURE;
            continue;
        } else if w[0] > cut_x {
            *label = 2;
            second_points += 1;
            &mut second
        } else {
            *label = 1;
            first_points += 1;
            &mut bounds
        };
        for k in 0..3 {
            b[0][k] = b[0][k].min(w[k]);
            b[1][k] = b[1][k].max(w[k]);
        }
    }
    seg.regions = vec![
        Region {
            id: "R1".into(),
            min: bounds[0],
            max: bounds[1],
            points: first_points,
        },
        Region {
            id: "R2".into(),
            min: second[0],
            max: second[1],
            points: second_points,
        },
    ];

    let params = RegisterParams::default();
    let alone = register_segmented(
        &cloud,
        &seg,
        &bank,
        &RegisterParams {
            join_fragments_m: 0.0,
            ..params
        },
    );
    let joined = register_segmented(&cloud, &seg, &bank, &params);
    for (name, outs) in [("alone", &alone), ("joined", &joined)] {
        for o in outs {
            let best = o.candidates.first();
            eprintln!(
                "{name} {}: {} points, {:?} {:?}",
                o.region,
                o.points,
                o.verdict,
                best.map(|c| (&c.model, c.fit.fitness, c.fit.coverage))
            );
        }
    }
    let whole = |o: &&scan2twin::register::pipeline::RegionOutcome| {
        o.verdict != Verdict::Dummy && o.candidates[0].model == "ClutteringD_01"
    };
    // Alone, one fragment is a dummy of thousands of points (a false facility
    // beside the other fragment's partial fit): else the cut is no test.
    assert!(
        alone
            .iter()
            .any(|o| o.verdict == Verdict::Dummy && o.points > 5000),
        "both fragments fit alone: the cut is no test"
    );
    let placed: Vec<_> = joined
        .iter()
        .filter(|o| o.verdict != Verdict::Dummy)
        .collect();
    assert_eq!(placed.len(), 1, "one placement, none on the other part");
    assert!(whole(&placed[0]));
    assert!(
        placed[0].points > first_points.max(second_points),
        "the placement is on both parts' points"
    );
    assert!(placed[0].candidates[0].fit.fitness > 0.95);
    let found = placed[0].candidates[0].world_from_model;
    let off_m = (found.translation.vector - truth.translation.vector)
        .xy()
        .norm();
    assert!(off_m < 0.02, "placed {off_m:.3} m off");
}
