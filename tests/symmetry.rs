//! Turn symmetries of real library models, measured on their prepared
//! samples as the model bank does: a square disposal bin looks the same after
//! a quarter turn, a euro pallet and a jersey barrier after a half turn, a
//! robot arm and a pallet jack (its handle) only after a full one. The diff
//! reduces turns by them.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::PathBuf;

use scan2twin::library::{ImportSettings, Library};

#[test]
fn real_models_have_the_turn_symmetries_their_shapes_have() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lib.sqlite");
    let mut lib = Library::open(&db).unwrap();
    let models = [
        "aws_warehouse/Bucket_01.stl",
        "gazebo/euro_pallet.stl",
        "robots/kuka_kr16_2_zero_pose.stl",
        "ariac/disposal_bin.stl",
        "ariac/parts_bin.stl",
        "gazebo/jersey_barrier.stl",
        "aws_warehouse/PalletJackB_01.stl",
        "gazebo/warehouse_robot.stl",
        "ariac/box_pallet.stl",
        "aws_warehouse/TrashCanC_01.stl",
    ];
    let files: Vec<PathBuf> = models
        .iter()
        .map(|m| common::data(&format!("models/{m}")))
        .collect();
    let out = lib.import(&files, &ImportSettings::default(), |_| {});
    assert!(out.iter().all(|o| o.result.is_ok()));
    let bank = scan2twin::twin::bank_from_library(lib).unwrap();
    let of = |name: &str| {
        let i = bank.entries().iter().position(|e| e.name == name).unwrap();
        bank.turn_symmetry_deg(i)
    };
    for e in bank.entries() {
        eprintln!("{}: {:?}", e.name, of(&e.name));
    }
    assert_eq!(of("disposal_bin"), Some(90.0));
    assert_eq!(of("euro_pallet"), Some(180.0));
    assert_eq!(of("jersey_barrier"), Some(180.0));
    assert_eq!(of("kuka_kr16_2_zero_pose"), None);
    assert_eq!(of("PalletJackB_01"), None);
}
