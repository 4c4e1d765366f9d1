//! Running the real binary from the CLI tests: the command, a run that must
//! succeed, and a fresh scratch folder per test process.

use std::path::PathBuf;
use std::process::Command;

/// The `scan2twin` binary cargo built for these tests.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_scan2twin"))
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
