//! `simulate` as a person meets it (issue 15): a scene's library is read and
//! written relative to the scene file, and a failed run leaves no file behind.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::cli::{bin_in, stderr};

use std::path::Path;

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("read dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// A small hall of two machines whose library sits in `lib/`, the scene in `scenes/`.
fn setup(dir: &Path) {
    for sub in ["lib", "scenes", "out"] {
        std::fs::create_dir(dir.join(sub)).expect("mkdir");
    }
    let o = bin_in(dir)
        .args(["library", "import", "--db", "lib/lib.sqlite"])
        .arg(common::data("models/ariac/agv.stl"))
        .arg(common::data("models/ariac/kit_tray_table.stl"))
        .output()
        .expect("import");
    assert!(o.status.success(), "{}", stderr(&o));
    let scene = serde_json::json!({
        "library": "../lib/lib.sqlite", "hall_m": [12, 10, 4],
        "placements": [
            {"model": "agv", "world_from_model": [[1,0,0,3],[0,1,0,3],[0,0,1,0],[0,0,0,1]]},
            {"model": "kit_tray_table", "world_from_model": [[1,0,0,8],[0,1,0,6],[0,0,1,0],[0,0,0,1]]}
        ],
        "stations": [[6, 5, 1.6]], "step_deg": 1.0, "range_noise_m": 0.003, "max_range_m": 30, "seed": 3
    });
    std::fs::write(dir.join("scenes/scene.json"), scene.to_string()).expect("write scene");
}

#[test]
fn a_scenes_library_is_relative_to_the_scene_file_when_read_and_written() {
    let dir = tempfile::tempdir().expect("dir");
    let root = dir.path();
    setup(root);
    // Read relative to the scene file, not to the working directory.
    let o = bin_in(root)
        .args(["simulate", "scenes/scene.json", "--out", "out/s.ply"])
        .output()
        .expect("simulate");
    assert!(o.status.success(), "{}", stderr(&o));
    let written: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("out/s.scene.json")).expect("scene sidecar"),
    )
    .expect("scene json");
    // Written relative to the written scene file.
    assert_eq!(written["library"], "../lib/lib.sqlite");
    // A rescan of the written scene from another working directory finds it.
    let o = bin_in(&root.join("lib"))
        .args(["simulate", "../out/s.scene.json", "--rescan", "--out"])
        .arg(root.join("out/r.ply"))
        .output()
        .expect("rescan");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(root.join("out/r.changes.json").is_file());
    assert_eq!(
        files_in(&root.join("lib")),
        ["lib.sqlite"],
        "nothing created"
    );
}

#[test]
fn a_scene_whose_library_is_missing_fails_and_leaves_nothing_behind() {
    let dir = tempfile::tempdir().expect("dir");
    let root = dir.path();
    setup(root);
    let text = std::fs::read_to_string(root.join("scenes/scene.json")).expect("scene");
    std::fs::write(
        root.join("scenes/typo.json"),
        text.replace("../lib/lib.sqlite", "lib.sqlite"),
    )
    .expect("write");
    let o = bin_in(root)
        .args([
            "simulate",
            "scenes/typo.json",
            "--rescan",
            "--out",
            "out/s.ply",
        ])
        .output()
        .expect("simulate");
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("scenes/lib.sqlite") && e.contains("no model library"),
        "{e}"
    );
    assert_eq!(files_in(&root.join("scenes")), ["scene.json", "typo.json"]);
    assert!(files_in(&root.join("out")).is_empty());
    assert!(!root.join("lib.sqlite").exists());
}

#[test]
fn simulate_into_a_missing_folder_or_format_fails_before_any_work() {
    let dir = tempfile::tempdir().expect("dir");
    let root = dir.path();
    setup(root);
    let o = bin_in(root)
        .args(["simulate", "scenes/scene.json", "--out", "nowhere/s.ply"])
        .output()
        .expect("simulate");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("nowhere") && e.contains("does not exist"), "{e}");
    assert_eq!(e.lines().count(), 1, "one message: {e}");
    let o = bin_in(root)
        .args(["simulate", "scenes/scene.json", "--out", "out/s.xyz"])
        .output()
        .expect("simulate");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains(".ply or .e57"), "{}", stderr(&o));
    assert!(files_in(&root.join("out")).is_empty());
}

#[test]
fn variants_transients_and_their_misuse_reach_the_files_or_a_usage_error() {
    let dir = tempfile::tempdir().expect("dir");
    let root = dir.path();
    setup(root);
    let text = std::fs::read_to_string(root.join("scenes/scene.json")).expect("scene");
    let mut scene: serde_json::Value = serde_json::from_str(&text).expect("json");
    scene["placements"][0]["scan_variant"] = serde_json::json!({"stretch": [1.08, 1.0, 1.0]});
    std::fs::write(root.join("scenes/variant.json"), scene.to_string()).expect("write");
    let o = bin_in(root)
        .args(["simulate", "scenes/variant.json", "--out", "out/v.ply"])
        .output()
        .expect("simulate");
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |name: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(root.join("out").join(name)).expect(name))
            .expect("json")
    };
    let gt = read("v.gt.json");
    assert_eq!(gt["placements"][0]["scan_variant"]["stretch"][0], 1.08);
    assert!(gt["placements"][1].get("scan_variant").is_none());
    assert_eq!(
        read("v.scene.json")["placements"][0]["scan_variant"]["stretch"][0],
        1.08
    );

    let o = bin_in(root)
        .args([
            "simulate",
            "out/v.scene.json",
            "--rescan",
            "--people",
            "2",
            "--carts",
            "1",
        ])
        .args(["--out", "out/r.ply"])
        .output()
        .expect("rescan");
    assert!(o.status.success(), "{}", stderr(&o));
    let changes = read("r.changes.json");
    let kinds: Vec<&str> = changes["transients"]
        .as_array()
        .expect("transients")
        .iter()
        .map(|t| t["kind"].as_str().expect("kind"))
        .collect();
    assert_eq!(kinds, ["person", "person", "cart"]);
    assert!(read("r.scene.json").get("transients").is_none());

    for bad in [
        vec![
            "simulate",
            "scenes/scene.json",
            "--people",
            "2",
            "--out",
            "out/x.ply",
        ],
        vec![
            "simulate",
            "scenes/scene.json",
            "--variants",
            "0.5",
            "--out",
            "out/x.ply",
        ],
        vec![
            "simulate",
            "scenes/scene.json",
            "--rescan",
            "--half",
            "left",
            "--out",
            "out/x.ply",
        ],
    ] {
        let o = bin_in(root).args(&bad).output().expect("simulate");
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {}", stderr(&o));
        assert!(!root.join("out/x.ply").exists());
    }
}
