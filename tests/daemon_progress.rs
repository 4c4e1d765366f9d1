//! The daemon reports a scan's read progress in `GET /api/v1/scans/{id}`
//! (issue 14, item 1): points read, points the header claims, voxels, done.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::ffi::OsStr;

use common::daemon::{drop_scan, run_ok, Daemon};

#[test]
fn a_processed_scan_states_how_its_read_went() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let data = root.join("var");
    std::fs::create_dir_all(&data).unwrap();
    let lib = data.join("library.sqlite");
    let agv = common::data("models/ariac/agv.stl");
    run_ok(&[
        OsStr::new("library"),
        OsStr::new("import"),
        OsStr::new("--db"),
        lib.as_os_str(),
        agv.as_os_str(),
    ]);
    let scene = serde_json::json!({
        "library": lib, "hall_m": [10, 8, 4],
        "placements": [{"model": "agv", "world_from_model": [[1,0,0,4],[0,1,0,4],[0,0,1,0],[0,0,0,1]]}],
        "stations": [[7, 5, 1.6]], "step_deg": 0.5, "range_noise_m": 0.003, "max_range_m": 30, "seed": 3
    });
    let scene_path = root.join("scene.json");
    std::fs::write(&scene_path, scene.to_string()).unwrap();
    let scan = root.join("hall.ply");
    run_ok(&[
        OsStr::new("simulate"),
        scene_path.as_os_str(),
        OsStr::new("--out"),
        scan.as_os_str(),
    ]);
    let daemon = Daemon::start(&data, &[]);
    drop_scan(&scan, &data.join("inbox"), "hall.ply");
    let scans = daemon.wait_for_scans(1, 120);
    let id = scans[0]["id"].as_str().unwrap().to_string();
    assert_eq!(scans[0]["status"], "done", "{scans:#?}");
    let (status, row) = daemon.get(&format!("/scans/{id}"));
    assert_eq!(status, 200);
    let p = &row["progress"];
    assert_eq!(p["done"], true, "{row:#}");
    assert_eq!(p["fraction"], 1.0);
    assert_eq!(p["points_read"], row["points"], "{row:#}");
    assert_eq!(p["points_expected"], row["points"]);
    let voxels = p["voxels"].as_u64().unwrap();
    assert!(
        voxels > 0 && voxels < p["points_read"].as_u64().unwrap(),
        "{row:#}"
    );
    // The list carries it too.
    assert_eq!(scans[0]["progress"], *p);
}
