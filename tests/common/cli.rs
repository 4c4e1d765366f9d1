//! Running the real binary from the CLI tests: the command (alone, or in a
//! folder with the environment that would redirect it removed), a run that
//! must succeed, its stderr, a fresh scratch folder per test process, and
//! two layouts for `diff`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `scan2twin` binary cargo built for these tests.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_scan2twin"))
}

/// The binary run in `dir`, without the variables a developer's shell may
/// have set that move its data (`SCAN2TWIN_DATA_DIR`, `SCAN2TWIN_LIBRARY`) or
/// change what it prints (`SCAN2TWIN_LOG`, `SCAN2TWIN_TABLE`; a test that
/// wants one sets it after this).
pub fn bin_in(dir: &Path) -> Command {
    let mut c = bin();
    c.current_dir(dir);
    for var in [
        "SCAN2TWIN_DATA_DIR",
        "SCAN2TWIN_LIBRARY",
        "SCAN2TWIN_LOG",
        "SCAN2TWIN_TABLE",
    ] {
        c.env_remove(var);
    }
    c
}

/// A finished run's stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs `cmd`; panics with its stderr unless it succeeds. Returns its stdout.
pub fn run(cmd: &mut Command) -> String {
    let out = cmd.output().expect("run scan2twin");
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// An empty folder `scan2twin-NAME-PID` under the system's temp folder.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("scan2twin-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// Writes two layouts of one placed 1 m facility F-0001 (`press`) to `a.json`
/// and `b.json` in `dir`: at the origin, then moved `moved_m` along x.
pub fn write_moved_press(dir: &Path, moved_m: f64) {
    let layout = |x: f64| {
        serde_json::json!({"units": "m", "placements": [{
            "facility": "F-0001", "model": "press", "status": "placed",
            "world_from_model": [[1, 0, 0, x], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
            "position_mm": [x * 1000.0, 0, 0], "yaw_deg": 0, "extent_m": [1, 1, 1]}]})
        .to_string()
    };
    std::fs::write(dir.join("a.json"), layout(0.0)).expect("write");
    std::fs::write(dir.join("b.json"), layout(moved_m)).expect("write");
}
