//! The real binary end to end on real model files: import into a library,
//! simulate a hall with look-alike machines (Shelf D and Shelf E share one box),
//! register it with rough regions, and diff the layout with itself.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::cli::{bin, run, scratch};

use std::path::Path;

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).expect("write");
}

#[test]
fn import_simulate_register_and_diff_with_look_alike_shelves() {
    let dir = scratch("cli");
    let db = dir.join("lib.sqlite");
    let models = [
        "aws_warehouse/ShelfD_01.stl",
        "aws_warehouse/ShelfE_01.stl",
        "ariac/agv.stl",
        "gazebo/warehouse_robot.stl",
        "ariac/kit_tray_table.stl",
    ];
    let mut import = bin();
    import.args(["library", "import", "--db"]).arg(&db);
    for m in models {
        import.arg(common::data(&format!("models/{m}")));
    }
    let lines = run(&mut import);
    assert_eq!(
        lines.lines().count(),
        models.len(),
        "one JSON object per model: {lines}"
    );

    // A hall with the look-alikes at known poses: Shelf D and E side by side, turned.
    let scene = serde_json::json!({
        "library": db, "hall_m": [16, 12, 5],
        "placements": [
            {"model": "ShelfD_01", "world_from_model": [[1,0,0,4],[0,1,0,3],[0,0,1,0],[0,0,0,1]]},
            {"model": "ShelfE_01", "world_from_model": [[0,-1,0,11],[1,0,0,5],[0,0,1,0],[0,0,0,1]]},
            {"model": "agv", "world_from_model": [[0.866,-0.5,0,4],[0.5,0.866,0,8],[0,0,1,0],[0,0,0,1]]},
            {"model": "warehouse_robot", "world_from_model": [[1,0,0,7],[0,1,0,8.5],[0,0,1,0],[0,0,0,1]]}
        ],
        "stations": [[2, 6, 1.6], [14, 6, 1.6], [8, 1.5, 1.6], [8, 10.5, 1.6]],
        "step_deg": 0.3, "range_noise_m": 0.003, "max_range_m": 40, "seed": 4
    });
    let scene_path = dir.join("scene.json");
    write(&scene_path, &scene.to_string());
    let scan = dir.join("hall.ply");
    run(bin()
        .arg("simulate")
        .arg(&scene_path)
        .arg("--out")
        .arg(&scan));
    let gt: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("hall.gt.json")).expect("gt"))
            .expect("gt json");

    // `info` reports the stations the scan carries.
    let info: serde_json::Value =
        serde_json::from_str(&run(bin().arg("info").arg(&scan).arg("--json"))).expect("info json");
    assert_eq!(info["sensor_origins"].as_array().map(Vec::len), Some(4));

    // Rough regions: the true boxes, 15 cm too big on each side, with the two
    // corners given the other way round (the contract allows any order).
    let regions = common::truth::rough_regions(&gt, 0.15, true);
    let regions_path = dir.join("regions.json");
    write(&regions_path, &regions.to_string());
    let layout_path = dir.join("layout.json");
    run(bin()
        .arg("register")
        .arg(&scan)
        .arg("--library")
        .arg(&db)
        .arg("--regions")
        .arg(&regions_path)
        .arg("--out")
        .arg(&layout_path));
    let layout: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&layout_path).expect("layout"))
            .expect("layout json");
    // The layout says which scan it came from: absolute path, time, id (issue 15).
    let absolute = std::fs::canonicalize(&scan).expect("canonical");
    assert_eq!(layout["scan"]["file"], absolute.display().to_string());
    assert_eq!(layout["scan"]["id"], "S-000001");
    let time = layout["scan"]["time"].as_str().expect("scan.time");
    assert!(
        time.len() == 24 && time.ends_with('Z') && time.as_bytes()[10] == b'T',
        "RFC 3339: {time}"
    );
    let placed = layout["placements"].as_array().expect("placements");
    assert_eq!(placed.len(), 4);
    for (p, t) in placed
        .iter()
        .zip(gt["placements"].as_array().expect("truth"))
    {
        assert_eq!(p["model"], t["model"], "{p}");
        let (a, b) = (
            p["position_mm"].as_array().expect("pos"),
            t["position_mm"].as_array().expect("pos"),
        );
        let d: f64 = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x.as_f64().unwrap_or(0.0) - y.as_f64().unwrap_or(0.0)).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(d < 20.0, "{} is {d:.1} mm from the truth", p["model"]);
    }

    // A layout diffed with itself has no changes.
    let diff: serde_json::Value =
        serde_json::from_str(&run(bin().arg("diff").arg(&layout_path).arg(&layout_path)))
            .expect("diff json");
    assert_eq!(diff["changes"].as_array().map(Vec::len), Some(0));
    assert_eq!(diff["unchanged"].as_array().map(Vec::len), Some(4));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_gets_exit_code_3_and_names_the_file() {
    let dir = scratch("badinput");
    let bad = dir.join("broken.ply");
    write(&bad, "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nend_header\n");
    let out = bin().arg("info").arg(&bad).output().expect("run");
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("broken.ply"), "{err}");
    let out = bin()
        .arg("info")
        .arg(dir.join("missing.e57"))
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(3));
    let out = bin()
        .arg("register")
        .arg(&bad)
        .arg("--dof")
        .arg("5")
        .arg("--out")
        .arg(dir.join("x.json"))
        .output()
        .expect("run");
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
