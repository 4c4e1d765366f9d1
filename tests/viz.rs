//! Issue 12: `register --rerun out.rrd` writes a recording the real Rerun CLI
//! (`pip install rerun-sdk==0.36.3`) verifies and reads back with the expected
//! entities: the scan's points, the regions, one mesh instance per placement,
//! a labelled box per facility, one arrow per move and a text entry per change.
//!
//! Skipped, with a message, only when the `rerun` CLI is not installed; CI
//! (`scripts/test`) installs it in `target/pyenv`. Built only with the `rerun` feature (default).

#![cfg(feature = "rerun")]
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_scan2twin"))
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().expect("run");
    assert!(
        out.status.success(),
        "{:?} failed: {}\n{}",
        cmd,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn rerun_cli() -> Option<PathBuf> {
    let cli = common::tools::rerun();
    let ok = Command::new(&cli)
        .arg("--version")
        .output()
        .ok()?
        .status
        .success();
    ok.then_some(cli)
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("scan2twin-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("read")).expect("json")
}

/// Per entity, per component: the instance count of each row, in log order,
/// read with the Rerun SDK's own reader (`rerun.experimental.RrdReader`).
type Counts = BTreeMap<String, BTreeMap<String, Vec<usize>>>;

const READER: &str = r#"
import json, sys
import rerun.experimental as rx
out = {}
for ch in rx.RrdReader(sys.argv[1]).stream():
    rb = ch.to_record_batch()
    e = out.setdefault(ch.entity_path, {})
    for name in rb.schema.names:
        if ":" in name:
            e.setdefault(name, []).extend(len(v) if v is not None else 0 for v in rb.column(name).to_pylist())
print(json.dumps(out))
"#;

fn counts(rrd: &Path) -> Counts {
    let out = run(Command::new(common::tools::python())
        .args(["-c", READER])
        .arg(rrd));
    serde_json::from_str(&out).expect("reader json")
}

/// The last row's instance count of `component` at `entity` (0 when absent).
fn last(c: &Counts, entity: &str, component: &str) -> usize {
    c.get(entity)
        .and_then(|e| e.get(component))
        .and_then(|rows| rows.last().copied())
        .unwrap_or(0)
}

fn verify_and_print(rerun: &Path, rrd: &Path) -> String {
    let verify = Command::new(rerun)
        .args(["rrd", "verify"])
        .arg(rrd)
        .output()
        .expect("rerun rrd verify");
    assert!(
        verify.status.success(),
        "rerun rrd verify {}: {}",
        rrd.display(),
        String::from_utf8_lossy(&verify.stderr)
    );
    run(Command::new(rerun).args(["rrd", "print"]).arg(rrd))
}

#[test]
fn register_with_rerun_logs_points_regions_meshes_moves_and_changes() {
    let Some(rerun) = rerun_cli() else {
        eprintln!(
            "SKIPPED viz test: the `rerun` CLI is not installed (pip install rerun-sdk==0.36.3)"
        );
        return;
    };
    let dir = scratch("viz");
    let db = dir.join("lib.sqlite");
    let mut import = bin();
    import.args(["library", "import", "--db"]).arg(&db);
    for m in [
        "ariac/assembly_table.stl",
        "gazebo/dumpster.stl",
        "ariac/kit_tray_table.stl",
    ] {
        import.arg(common::data(&format!("models/{m}")));
    }
    run(&mut import);

    // A small hall, then the same hall with the dumpster moved 1.6 m.
    let scan = |name: &str, dumpster_x: f64| {
        let scene = serde_json::json!({
            "library": db, "hall_m": [14, 10, 4],
            "placements": [
                {"model": "assembly_table", "world_from_model": [[1,0,0,3.5],[0,1,0,3],[0,0,1,0],[0,0,0,1]]},
                {"model": "dumpster", "world_from_model": [[0,-1,0,dumpster_x],[1,0,0,7],[0,0,1,0],[0,0,0,1]]},
                {"model": "kit_tray_table", "world_from_model": [[1,0,0,10],[0,1,0,3],[0,0,1,0],[0,0,0,1]]}
            ],
            "stations": [[2, 5, 1.6], [12, 5, 1.6], [7, 1.2, 1.6]],
            "step_deg": 0.4, "range_noise_m": 0.002, "max_range_m": 30, "seed": 3
        });
        let scene_path = dir.join(format!("{name}.json"));
        std::fs::write(&scene_path, scene.to_string()).expect("scene");
        let out = dir.join(format!("{name}.ply"));
        run(bin()
            .arg("simulate")
            .arg(&scene_path)
            .arg("--out")
            .arg(&out));
        out
    };
    let (scan1, scan2) = (scan("hall", 5.0), scan("rescan", 6.6));

    // First scan: rough regions around the true boxes, logged to first.rrd.
    let gt = json(&dir.join("hall.gt.json"));
    let regions = common::truth::rough_regions(&gt, 0.15, false);
    let regions_path = dir.join("regions.json");
    std::fs::write(&regions_path, regions.to_string()).expect("regions");
    let (layout1, first) = (dir.join("layout1.json"), dir.join("first.rrd"));
    run(bin()
        .arg("register")
        .arg(&scan1)
        .arg("--library")
        .arg(&db)
        .arg("--regions")
        .arg(&regions_path)
        .arg("--out")
        .arg(&layout1)
        .arg("--rerun")
        .arg(&first));
    let printed = verify_and_print(&rerun, &first);
    for entity in [
        "/world/scan/points",
        "/world/scan/stations",
        "/world/regions",
        "/world/facilities",
        "/plan/facilities",
    ] {
        assert!(
            printed.contains(entity),
            "rerun rrd print lists no {entity}:\n{printed}"
        );
    }
    let c = counts(&first);
    let placements = json(&layout1)["placements"]
        .as_array()
        .expect("placements")
        .len();
    assert_eq!(placements, 3);
    assert_eq!(last(&c, "/world/regions", "Boxes3D:centers"), 3, "{c:?}");
    assert_eq!(last(&c, "/world/facilities", "Boxes3D:centers"), placements);
    assert_eq!(last(&c, "/world/scan/stations", "Points3D:positions"), 3);
    let points = last(&c, "/world/scan/points", "Points3D:positions");
    assert!(
        points > 10_000 && points <= 1_000_000,
        "{points} points logged"
    );

    // The rescan, tracked from the first layout: one arrow per move.
    let (layout2, second) = (dir.join("layout2.json"), dir.join("out.rrd"));
    run(bin()
        .arg("register")
        .arg(&scan2)
        .arg("--library")
        .arg(&db)
        .arg("--initial")
        .arg(&layout1)
        .arg("--out")
        .arg(&layout2)
        .arg("--rerun")
        .arg(&second));
    let diff: serde_json::Value =
        serde_json::from_str(&run(bin().arg("diff").arg(&layout1).arg(&layout2))).expect("diff");
    let changes = diff["changes"].as_array().expect("changes");
    let moves = changes.iter().filter(|c| c["kind"] == "moved").count();
    assert!(moves >= 1, "the rescan moved the dumpster: {diff}");
    let printed = verify_and_print(&rerun, &second);
    for entity in [
        "/world/scan/points",
        "/world/facilities",
        "/world/changes/moved",
        "/plan/changes/moved",
        "/log/changes",
    ] {
        assert!(
            printed.contains(entity),
            "rerun rrd print lists no {entity}:\n{printed}"
        );
    }
    let c = counts(&second);
    let layout2 = json(&layout2);
    let placed = layout2["placements"].as_array().expect("placements");
    let with_mesh = placed.iter().filter(|p| p["model"] != "dummy").count();
    let mesh_entities: Vec<&String> = c
        .keys()
        .filter(|e| e.starts_with("/world/models/"))
        .collect();
    let instances: usize = mesh_entities
        .iter()
        .map(|e| last(&c, e, "InstancePoses3D:translations"))
        .sum();
    assert_eq!(
        instances, with_mesh,
        "one mesh instance per placement: {c:?}"
    );
    for e in &mesh_entities {
        assert_eq!(
            c[*e].get("Mesh3D:vertex_positions").map(Vec::len),
            Some(1),
            "{e}: its mesh is logged once"
        );
    }
    assert_eq!(
        last(&c, "/world/facilities", "Boxes3D:centers"),
        placed.len()
    );
    assert_eq!(last(&c, "/world/changes/moved", "Arrows3D:vectors"), moves);
    let texts = c
        .get("/log/changes")
        .and_then(|e| e.get("TextLog:text"))
        .map_or(0, Vec::len);
    assert_eq!(texts, changes.len(), "a text entry per change");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn serve_refuses_an_unknown_rerun_sink_in_the_config() {
    let dir = scratch("viz-config");
    let cfg = dir.join("c.toml");
    std::fs::write(&cfg, "[rerun]\nsink = \"carrier-pigeon\"\n").expect("config");
    let out = bin()
        .arg("--config")
        .arg(&cfg)
        .args(["serve", "--listen", "127.0.0.1:0"])
        .output()
        .expect("run");
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("carrier-pigeon"));
    let _ = std::fs::remove_dir_all(&dir);
}
