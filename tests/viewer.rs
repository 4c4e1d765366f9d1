//! Issue 35 item 5: the daemon serves the Rerun web viewer at `/viewer`,
//! connected to its own live recording (`[rerun] sink = "serve"`, its gRPC
//! server on 127.0.0.1 port 0), after two scans of a small hall whose rescan
//! adds a machine (so the layout holds a `pending` object).
//!
//! - `/viewer` redirects to the bundled viewer's page with the recording's URL;
//!   `?facility=` of an unknown facility is a 404; the page's files are served.
//! - The recording the daemon serves, saved by the Rerun CLI of the pinned SDK
//!   (`rerun URL --save`) and read back with its `RrdReader`, holds every point
//!   of the last scan (the ceiling split off but there), a mesh per model with
//!   one instance per facility, and one box per facility.
//! - In headless Chromium (tests/browser/viewer.js, when Chromium and
//!   playwright-core are there): the dashboard's key figures count the pending
//!   object apart from the facilities (the bug of "8 facilities" where 7 are
//!   placed), its "in 3-D" link opens the viewer, which starts, connects and
//!   holds the last scan. `SCAN2TWIN_TEST_SHOTS=DIR` keeps the screenshots.
//!
//! Needs the `rerun` feature (default); skipped, saying so, without the `rerun`
//! CLI outside CI.

#![cfg(feature = "rerun")]
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::browser;
use common::daemon::{client, drop_scan, run_ok, Daemon};
use serde_json::{json, Value};

/// `[rerun] max_points` of the test's daemon.
const MAX_POINTS: usize = 60_000;
const MAX_POINTS_TEXT: &str = "60000";

const MODELS: [&str; 4] = [
    "ariac/assembly_table.stl",
    "gazebo/dumpster.stl",
    "gazebo/control_console.stl",
    "aws_warehouse/ShelfD_01.stl",
];

/// The library and two scans under `dir`: three machines, then the same hall
/// with a shelf more (new in the rescan: `pending`).
fn hall(dir: &Path) -> (PathBuf, [PathBuf; 2]) {
    let library = dir.join("library.sqlite");
    drop(common::models::library_of(&library, &MODELS));
    let at = |x: f64, y: f64, turned: bool| {
        let (c, s) = if turned { (0.0, 1.0) } else { (1.0, 0.0) };
        json!([[c, -s, 0, x], [s, c, 0, y], [0, 0, 1, 0], [0, 0, 0, 1]])
    };
    let mut placements = vec![
        json!({"model": "assembly_table", "world_from_model": at(3.0, 3.0, false)}),
        json!({"model": "dumpster", "world_from_model": at(8.0, 5.5, true)}),
        json!({"model": "control_console", "world_from_model": at(3.5, 6.5, false)}),
    ];
    let mut scans = Vec::new();
    for (k, seed) in [(1, 7), (2, 8)] {
        if k == 2 {
            placements.push(json!({"model": "ShelfD_01", "world_from_model": at(8.5, 2.0, false)}));
        }
        let scene = json!({
            "library": library, "hall_m": [11, 8, 4], "placements": placements,
            "stations": [[2, 4, 1.6], [9.5, 4, 1.6], [5.5, 1, 1.6]],
            "step_deg": 0.6, "range_noise_m": 0.003, "max_range_m": 25, "seed": seed
        });
        let scene_path = dir.join(format!("scene-{k}.json"));
        std::fs::write(&scene_path, scene.to_string()).unwrap();
        let scan = dir.join(format!("hall-{k}.ply"));
        run_ok(&[
            "simulate".as_ref(),
            scene_path.as_os_str(),
            "--out".as_ref(),
            scan.as_os_str(),
        ]);
        scans.push(scan);
    }
    (library, [scans[0].clone(), scans[1].clone()])
}

/// `http://ADDR` of the daemon (its base is `…/api/v1`).
fn root(d: &Daemon) -> String {
    d.base.trim_end_matches("/api/v1").to_string()
}

/// `GET /viewer…` without following the redirect: status, Location, body.
fn viewer(d: &Daemon, query: &str) -> (u16, String, String) {
    let c = reqwest::blocking::Client::builder()
        .redirect(reqwest::redirect::Policy::none())
        .build()
        .unwrap();
    let r = c
        .get(format!("{}/viewer{query}", root(d)))
        .send()
        .expect("GET /viewer");
    let status = r.status().as_u16();
    let location = r
        .headers()
        .get("location")
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default();
    (status, location, r.text().unwrap_or_default())
}

/// The recording URL of a `/viewer/index.html?url=…` redirect, %-decoded.
fn recording_url(location: &str) -> String {
    let enc = location.split("url=").nth(1).expect("a url argument");
    let bytes = enc.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            out.push(u8::from_str_radix(&enc[i + 1..i + 3], 16).unwrap());
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).unwrap()
}

#[test]
fn the_daemon_serves_the_web_viewer_on_its_live_recording() {
    let started = Instant::now();
    let dir = tempfile::tempdir().unwrap();
    let (library, scans) = hall(dir.path());
    let data = dir.path().join("var");
    std::fs::create_dir_all(&data).unwrap();
    std::fs::copy(&library, data.join("library.sqlite")).unwrap();
    let mut d = Daemon::start(
        &data,
        &[
            ("SCAN2TWIN_RERUN_SINK", "serve"),
            ("SCAN2TWIN_RERUN_GRPC_LISTEN", "127.0.0.1:0"),
            // Few enough points for a software renderer to draw them in time.
            ("SCAN2TWIN_RERUN_MAX_POINTS", MAX_POINTS_TEXT),
        ],
    );
    // The recording opens with the worker, just after the daemon listens (a 503 until then).
    let deadline = Instant::now() + Duration::from_secs(20);
    let (status, location, body) = loop {
        let answer = viewer(&d, "");
        if answer.0 != 503 || Instant::now() > deadline {
            break answer;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    assert_eq!(status, 303, "{body}");
    assert!(
        location.starts_with("/viewer/index.html?url="),
        "{location}"
    );
    let url = recording_url(&location);
    assert!(
        url.starts_with("rerun+http://127.0.0.1:") && url.ends_with("/proxy"),
        "{url}"
    );
    let files_are_served = |name: &str| {
        let r = client()
            .get(format!("{}/viewer/{name}", root(&d)))
            .send()
            .unwrap();
        (r.status().as_u16(), r.bytes().unwrap().len())
    };
    let (status, wasm_bytes) = files_are_served("re_viewer_bg.wasm");
    assert!(
        status == 200 && wasm_bytes > 1_000_000,
        "{status} {wasm_bytes}"
    );
    assert_eq!(files_are_served("no-such-file.js").0, 404);
    let saver = save_recording(&url, dir.path());

    for (k, scan) in scans.iter().enumerate() {
        drop_scan(scan, &data.join("inbox"), &format!("hall-{}.ply", k + 1));
        let done = d.wait_for_scans(k + 1, 300);
        assert!(done.iter().all(|s| s["status"] == "done"), "{done:#?}");
    }
    eprintln!(
        "two scans processed ({:.1} s)",
        started.elapsed().as_secs_f64()
    );
    let (_, layout) = d.get("/layout");
    let placements = layout["placements"].as_array().unwrap().clone();
    let pending: Vec<&Value> = placements
        .iter()
        .filter(|p| p["status"] == "pending")
        .collect();
    assert_eq!(pending.len(), 1, "the rescan's shelf is pending: {layout}");
    let first = placements[0]["facility"].as_str().unwrap().to_string();
    let (status, _, body) = viewer(&d, "?facility=F-9999");
    assert_eq!(status, 404, "{body}");
    assert!(body.contains("F-9999"), "{body}");
    let (status, location, _) = viewer(&d, &format!("?facility={first}"));
    assert_eq!(status, 303);
    assert!(
        recording_url(&location).contains("#selection=/world/facilities[#0]"),
        "{location}"
    );

    browser_steps(&d, &first, &placements, dir.path());
    // Stopping the daemon closes the recording: the CLI's saving ends with it.
    assert_eq!(d.terminate(), Some(0), "the daemon stops cleanly");
    let rrd = saver.finish();
    the_recording_holds_the_hall_and_a_mesh_per_facility(&rrd, &layout);
    eprintln!(
        "viewer test: {:.1} s in all",
        started.elapsed().as_secs_f64()
    );
}

/// `rerun URL --save FILE`: the Rerun CLI saving what the daemon serves.
struct Saver {
    child: Option<Child>,
    rrd: PathBuf,
}

fn save_recording(url: &str, dir: &Path) -> Saver {
    let rrd = dir.join("served.rrd");
    let cli = common::tools::rerun();
    let child = Command::new(&cli)
        .arg(url)
        .arg("--save")
        .arg(&rrd)
        // The CLI also listens for SDKs: on this machine only, on any free port.
        .args(["--bind", "127.0.0.1", "--port", "0"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn();
    match child {
        Ok(c) => Saver {
            child: Some(c),
            rrd,
        },
        Err(e) if std::env::var_os("CI").is_none() => {
            eprintln!("SKIPPED reading the recording: no Rerun CLI at {} ({e}); pip install rerun-sdk==0.36.3", cli.display());
            Saver { child: None, rrd }
        }
        Err(e) => panic!("{}: {e}", cli.display()),
    }
}

impl Saver {
    /// Waits (at most 30 s) for the CLI to end with the stream; the file, if it ran.
    fn finish(mut self) -> Option<PathBuf> {
        let mut child = self.child.take()?;
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                assert!(status.success(), "rerun --save: {status}");
                return Some(self.rrd.clone());
            }
            if Instant::now() > deadline {
                let _ = child.kill();
                panic!("rerun --save did not end when the daemon's recording closed");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Drop for Saver {
    fn drop(&mut self) {
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Per entity, the instance count of each component in its final state (a
/// `Clear` empties it), read with the Rerun SDK's `RrdReader`.
const READER: &str = r#"
import json, sys
import rerun.experimental as rx
out = {}
for ch in rx.RrdReader(sys.argv[1]).stream():
    rb = ch.to_record_batch()
    names = [n for n in rb.schema.names if ":" in n]
    cols = {n: rb.column(n).to_pylist() for n in names}
    e = out.setdefault(ch.entity_path, {})
    for i in range(rb.num_rows):
        if "Clear:is_recursive" in cols and cols["Clear:is_recursive"][i] is not None:
            e.clear()
            continue
        for n in names:
            v = cols[n][i]
            if v is not None:
                e[n] = len(v) if isinstance(v, list) else 1
print(json.dumps(out))
"#;

type Counts = BTreeMap<String, BTreeMap<String, usize>>;

fn the_recording_holds_the_hall_and_a_mesh_per_facility(rrd: &Option<PathBuf>, layout: &Value) {
    let Some(rrd) = rrd else { return };
    let out = Command::new(common::tools::python())
        .args(["-c", READER])
        .arg(rrd)
        .output()
        .expect("python with rerun-sdk");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let c: Counts = serde_json::from_slice(&out.stdout).expect("the reader's JSON");
    let n = |entity: &str, component: &str| {
        c.get(entity)
            .and_then(|e| e.get(component))
            .copied()
            .unwrap_or(0)
    };
    let (points, ceiling) = (
        n("/world/scan/points", "Points3D:positions"),
        n("/world/scan/ceiling", "Points3D:positions"),
    );
    let scanned = layout["scan"]["points"].as_u64().unwrap() as usize;
    eprintln!(
        "the served recording: {points} points + {ceiling} of the ceiling, of {scanned} scanned"
    );
    assert!(ceiling > 0 && points > ceiling / 10, "{points} {ceiling}");
    // Every `ceil(n / max_points)`-th point of the cloud (which holds at least
    // the points the layout counts), split in two; the plan shows the rest.
    let stride = scanned.div_ceil(MAX_POINTS).max(1);
    assert!(
        (scanned.div_ceil(stride)..=MAX_POINTS).contains(&(points + ceiling)),
        "{points} + {ceiling} points logged of {scanned}: {c:?}"
    );
    assert_eq!(n("/plan/points", "Points2D:positions"), points);
    let placements = layout["placements"].as_array().unwrap();
    let mut want: BTreeMap<String, usize> = BTreeMap::new();
    for p in placements {
        let key = format!(
            "/world/models/{}/{}",
            p["model"].as_str().unwrap(),
            p["status"].as_str().unwrap()
        );
        *want.entry(key).or_default() += 1;
    }
    let got: BTreeMap<String, usize> = c
        .iter()
        .filter(|(e, comps)| e.starts_with("/world/models/") && !comps.is_empty())
        .map(|(e, _)| (e.clone(), n(e, "InstancePoses3D:translations")))
        .collect();
    assert_eq!(
        got, want,
        "one mesh instance per facility, per model and status"
    );
    for e in want.keys() {
        assert!(
            n(e, "Mesh3D:vertex_positions") > 0,
            "{e} has no mesh: {c:?}"
        );
    }
    assert_eq!(n("/world/facilities", "Boxes3D:centers"), placements.len());
}

/// Runs tests/browser/viewer.js: skipped (outside CI) without Chromium.
fn browser_steps(d: &Daemon, facility: &str, placements: &[Value], dir: &Path) {
    let Some(scripts) = browser::scripts("the viewer's browser steps") else {
        return;
    };
    let page = format!("{}/", root(d));
    let done = browser::run_shooting(
        &scripts,
        "viewer.js",
        &page,
        &[("FACILITY", facility), ("LAST_SCAN", "2")],
        dir,
    );
    assert!(done.get("failed").is_none(), "{done}");
    assert_eq!(done["errors"], json!([]), "{done}");
    assert_eq!(done["panicked"], false, "{done}");
    let pending = placements
        .iter()
        .filter(|p| p["status"] == "pending")
        .count();
    let counted = format!(
        "{} facilities + {pending} pending object on ",
        placements.len() - pending
    );
    assert!(
        done["kpis"].as_str().unwrap().starts_with(&counted),
        "key figures {:?}, wanted {counted:?}…",
        done["kpis"]
    );
    assert_eq!(done["link"], format!("/viewer?facility={facility}"));
    assert!(
        done["location"]
            .as_str()
            .unwrap()
            .contains("/viewer/index.html?url=rerun%2Bhttp"),
        "{done}"
    );
    assert!(done["range"][1].as_i64().unwrap() >= 2, "{done}");
}
