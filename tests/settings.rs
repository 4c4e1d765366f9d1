//! The geometry's settings reach the code: a `[register]` value in a config
//! file changes what the real binary's `register` places, and a setting that
//! would be ignored (an unknown key, an impossible value) is refused, named;
//! `segment` reads its `[segment]` section as `register` does.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_scan2twin"))
}

fn ok(cmd: &mut Command) -> Output {
    let out = cmd.output().expect("run scan2twin");
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `register` of `scan` with `config` (if any); the statuses of its placements.
fn register_statuses(
    dir: &Path,
    config: Option<&Path>,
    regions: &Path,
    scan: &Path,
) -> Vec<String> {
    let out = dir.join("layout.json");
    let mut cmd = bin();
    if let Some(c) = config {
        cmd.arg("--config").arg(c);
    }
    ok(cmd
        .arg("register")
        .arg(scan)
        .arg("--library")
        .arg(dir.join("lib.sqlite"))
        .arg("--regions")
        .arg(regions)
        .arg("--out")
        .arg(&out));
    let layout: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    layout["placements"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["status"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn a_register_setting_in_the_config_changes_the_result_and_bad_ones_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let db = dir.join("lib.sqlite");
    ok(bin()
        .args(["library", "import", "--db"])
        .arg(&db)
        .arg(common::data("models/ariac/kit_tray_table.stl"))
        .arg(common::data("models/gazebo/warehouse_robot.stl")));
    let scene = serde_json::json!({
        "library": db, "hall_m": [10, 8, 4],
        "placements": [
            {"model": "kit_tray_table", "world_from_model": [[1,0,0,4],[0,1,0,4],[0,0,1,0],[0,0,0,1]]}
        ],
        "stations": [[1.5, 1.5, 1.6], [8.5, 6.5, 1.6]],
        "step_deg": 0.4, "range_noise_m": 0.003, "max_range_m": 30, "seed": 2
    });
    std::fs::write(dir.join("scene.json"), scene.to_string()).unwrap();
    let scan = dir.join("hall.ply");
    ok(bin()
        .arg("simulate")
        .arg(dir.join("scene.json"))
        .arg("--out")
        .arg(&scan));
    let gt: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("hall.gt.json")).unwrap()).unwrap();
    let t = &gt["placements"][0];
    let [lo, hi] = common::truth::grown_corners(t, 0.15);
    let regions = dir.join("regions.json");
    let region = serde_json::json!({"id": "F-1", "min": lo, "max": hi});
    std::fs::write(
        &regions,
        serde_json::json!({ "regions": [region] }).to_string(),
    )
    .unwrap();

    // Defaults: the table is placed.
    assert_eq!(register_statuses(dir, None, &regions, &scan), ["placed"]);

    // `[register.score] min_fitness` above 1: nothing can fit, a dummy.
    let strict = dir.join("strict.toml");
    std::fs::write(&strict, "[register.score]\nmin_fitness = 1.01\n").unwrap();
    assert_eq!(
        register_statuses(dir, Some(&strict), &regions, &scan),
        ["dummy"]
    );

    // An unknown key and an impossible value are refused, named, before any work.
    for (text, names) in [
        ("[track]\nmargin = 0.5\n", "margin"),
        ("[register]\ndof = 5\n", "dof must be 4 or 6"),
        ("[register.schedule]\niterations = \"many\"\n", "iterations"),
    ] {
        let bad = dir.join("bad.toml");
        std::fs::write(&bad, text).unwrap();
        let out = bin()
            .arg("--config")
            .arg(&bad)
            .arg("register")
            .arg(&scan)
            .arg("--library")
            .arg(&db)
            .arg("--out")
            .arg(dir.join("never.json"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{text} was accepted");
        assert!(
            stderr.contains(names) && stderr.contains("bad.toml"),
            "{text}: {stderr}"
        );
        assert!(!dir.join("never.json").exists());
    }

    // `segment` reads `[segment]` too: by default the table is a region; with
    // `min_points` beyond the scan's, nothing is.
    let regions_of = |config: Option<&Path>| -> usize {
        let mut cmd = bin();
        if let Some(c) = config {
            cmd.arg("--config").arg(c);
        }
        let out = ok(cmd.arg("segment").arg(&scan));
        let file: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        file["regions"].as_array().unwrap().len()
    };
    assert_eq!(regions_of(None), 1);
    let few = dir.join("few.toml");
    std::fs::write(
        &few,
        "[segment]
min_points = 100000000
",
    )
    .unwrap();
    assert_eq!(regions_of(Some(&few)), 0);
}
