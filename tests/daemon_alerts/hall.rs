//! A small simulated hall (three machines from the shared model files, a
//! coarse scan) and a rescan in which one machine moved: quick to process in a
//! debug build, with exactly one true change.

use std::path::{Path, PathBuf};

use super::harness::bin;

pub struct Hall {
    pub library: PathBuf,
    pub scan1: PathBuf,
    pub scan2: PathBuf,
}

const MODELS: [&str; 3] = [
    "ariac/agv.stl",
    "gazebo/warehouse_robot.stl",
    "ariac/kit_tray_table.stl",
];

fn run(cmd: &mut std::process::Command) {
    let out = cmd.output().expect("run scan2twin");
    assert!(
        out.status.success(),
        "{cmd:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn scene(library: &Path, agv_x: f64) -> serde_json::Value {
    serde_json::json!({
        "library": library, "hall_m": [14, 10, 4],
        "placements": [
            {"model": "agv", "world_from_model": [[1,0,0,agv_x],[0,1,0,3],[0,0,1,0],[0,0,0,1]]},
            {"model": "warehouse_robot", "world_from_model": [[1,0,0,9],[0,1,0,7],[0,0,1,0],[0,0,0,1]]},
            {"model": "kit_tray_table", "world_from_model": [[0,-1,0,10],[1,0,0,3],[0,0,1,0],[0,0,0,1]]}
        ],
        "stations": [[2, 5, 1.6], [12, 5, 1.6], [7, 1.2, 1.6], [7, 8.8, 1.6]],
        "step_deg": 0.4, "range_noise_m": 0.003, "max_range_m": 30, "seed": 3
    })
}

/// The library and both scans, under `dir/input`.
pub fn build(dir: &Path) -> Hall {
    let input = dir.join("input");
    std::fs::create_dir_all(&input).unwrap();
    let library = input.join("library.sqlite");
    let mut import = bin();
    import.args(["library", "import", "--db"]).arg(&library);
    for m in MODELS {
        import.arg(crate::common::data(&format!("models/{m}")));
    }
    run(&mut import);
    let mut scans = Vec::new();
    for (k, agv_x) in [(1, 3.0), (2, 4.5)] {
        let scene_path = input.join(format!("scene{k}.json"));
        std::fs::write(&scene_path, scene(&library, agv_x).to_string()).unwrap();
        let scan = input.join(format!("hall{k}.ply"));
        run(bin()
            .arg("simulate")
            .arg(&scene_path)
            .arg("--out")
            .arg(&scan));
        scans.push(scan);
    }
    let scan2 = scans.pop().unwrap();
    let scan1 = scans.pop().unwrap();
    Hall {
        library,
        scan1,
        scan2,
    }
}
