//! The browser steps of the daemon tests: a playwright script of
//! tests/browser run by node against a real daemon's dashboard, its lines
//! echoed, its `DONE {…}` answer read, and its screenshots kept on request
//! (`SCAN2TWIN_TEST_SHOTS=DIR`), or all of that for a script that takes a
//! page and a screenshot folder. What the page must show is the test's.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use serde_json::Value;

/// tests/browser when Debian's Chromium and playwright-core (`npm ci` there)
/// are installed. Without them: `None` after saying that `what` is skipped,
/// except in CI, where the script is run anyway and its failure fails the test.
pub fn scripts(what: &str) -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/browser");
    let ready = Path::new("/usr/bin/chromium").exists()
        && dir.join("node_modules/playwright-core").exists();
    if !ready && std::env::var_os("CI").is_none() {
        eprintln!("SKIPPED {what}: needs Debian's chromium and `npm ci` in tests/browser (scripts/test installs both)");
        return None;
    }
    Some(dir)
}

/// Runs `node DIR/SCRIPT ARGS…` with `env`, echoing every line it prints and
/// handing it to `on_line` (a script says `READY` when it waits for the test);
/// the JSON of its `DONE {…}` line. Panics when it printed none.
pub fn run(
    dir: &Path,
    script: &str,
    args: &[&OsStr],
    env: &[(&str, &str)],
    mut on_line: impl FnMut(&str),
) -> Value {
    let mut node = Command::new("node");
    node.arg(dir.join(script)).args(args).stdout(Stdio::piped());
    for (key, value) in env {
        node.env(key, value);
    }
    let mut node = node
        .spawn()
        .expect("node (with playwright-core from tests/browser)");
    let out = BufReader::new(node.stdout.take().expect("node's stdout"));
    let mut done = None;
    for line in out.lines().map_while(Result::ok) {
        eprintln!("[browser] {line}");
        on_line(&line);
        if let Some(rest) = line.strip_prefix("DONE ") {
            done = serde_json::from_str::<Value>(rest).ok();
        }
    }
    let _ = node.wait();
    done.unwrap_or_else(|| panic!("the browser script {script} did not finish (no DONE line)"))
}

/// Copies `shots` into `$SCAN2TWIN_TEST_SHOTS` when it names a folder, to be
/// looked at after the test.
pub fn keep_shots(shots: &[PathBuf]) {
    let Some(keep) = std::env::var_os("SCAN2TWIN_TEST_SHOTS") else {
        return;
    };
    for shot in shots {
        let to = Path::new(&keep).join(shot.file_name().expect("a screenshot's file name"));
        std::fs::copy(shot, &to).unwrap_or_else(|e| panic!("{}: {e}", to.display()));
    }
}

/// Runs `node DIR/SCRIPT PAGE SHOTS` with `env` ([`run`], no line handler),
/// `SHOTS` a fresh `work/shots`; says on stderr how long it took, keeps the
/// screenshots ([`keep_shots`]) and returns the script's `DONE` answer.
pub fn run_shooting(
    dir: &Path,
    script: &str,
    page: &str,
    env: &[(&str, &str)],
    work: &Path,
) -> Value {
    let shots = work.join("shots");
    std::fs::create_dir_all(&shots).expect("the screenshots' folder");
    let t = std::time::Instant::now();
    let done = run(dir, script, &[page.as_ref(), shots.as_ref()], env, |_| {});
    eprintln!("browser steps: {:.1} s", t.elapsed().as_secs_f64());
    let taken: Vec<PathBuf> = std::fs::read_dir(&shots)
        .expect("the screenshots' folder")
        .map(|e| e.expect("a screenshot").path())
        .collect();
    keep_shots(&taken);
    done
}
