//! No silent failures (issue 15): the binary refuses what would surprise a
//! person, with one clear message and the right exit code.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::cli::{bin_in, stderr};

use std::path::Path;
use std::process::Command;

/// `register` of the bunny scan, run in `dir`; the caller adds the flags.
fn register_bunny(dir: &Path) -> Command {
    let mut c = bin_in(dir);
    c.arg("register")
        .arg(common::data("scans/stanford_bunny/bun000.ply"));
    c
}

#[test]
fn a_missing_library_is_refused_not_created() {
    let dir = tempfile::tempdir().expect("dir");
    let scan = common::data("scans/stanford_bunny/bun000.ply");
    for args in [
        vec![
            "register".as_ref(),
            scan.as_os_str(),
            "--library".as_ref(),
            "typo.sqlite".as_ref(),
            "--out".as_ref(),
            "x.json".as_ref(),
        ],
        vec![
            "register".as_ref(),
            scan.as_os_str(),
            "--out".as_ref(),
            "x.json".as_ref(),
        ],
        vec![
            "library".as_ref(),
            "list".as_ref(),
            "--db".as_ref(),
            "nonexist.sqlite".as_ref(),
        ],
    ] {
        let o = bin_in(dir.path()).args(&args).output().expect("run");
        assert_eq!(o.status.code(), Some(3), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("no model library"), "{}", stderr(&o));
    }
    assert!(
        !dir.path().join("typo.sqlite").exists() && !dir.path().join("nonexist.sqlite").exists()
    );
    assert!(
        !dir.path().join("var").exists(),
        "nothing created: {:?}",
        std::fs::read_dir(dir.path()).map(|d| d.count())
    );
}

#[test]
fn an_empty_library_is_an_error_for_register() {
    let dir = tempfile::tempdir().expect("dir");
    // A library that exists but holds nothing: one import of a file that fails.
    let bad = dir.path().join("bad.stl");
    std::fs::write(&bad, b"solid x\nendsolid x\n").expect("write");
    let _ = bin_in(dir.path())
        .args(["library", "import", "--db", "lib.sqlite"])
        .arg(&bad)
        .output();
    let o = register_bunny(dir.path())
        .args(["--library", "lib.sqlite", "--out", "x.json"])
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("holds no models"), "{}", stderr(&o));
}

#[test]
fn an_output_folder_that_does_not_exist_fails_before_any_work() {
    let dir = tempfile::tempdir().expect("dir");
    let scan = common::data("scans/stanford_bunny/bun000.ply");
    let o = register_bunny(dir.path())
        .args(["--library", "x.sqlite", "--out", "/missing/dir/x.json"])
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("/missing/dir") && stderr(&o).contains("does not exist"),
        "{}",
        stderr(&o)
    );
    assert_eq!(stderr(&o).lines().count(), 1, "one message: {}", stderr(&o));
    let o = bin_in(dir.path())
        .args(["simulate", "--random", "2", "--out", "/missing/dir/s.ply"])
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = bin_in(dir.path())
        .arg("segment")
        .arg(&scan)
        .args(["--out", "/missing/dir/r.json"])
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
    let o = bin_in(dir.path())
        .args(["diff", "a.json", "b.json", "--out", "/missing/dir/d.json"])
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn a_missing_file_is_said_once() {
    let dir = tempfile::tempdir().expect("dir");
    let o = bin_in(dir.path())
        .args(["info", "nothere.ply"])
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(3));
    let e = stderr(&o);
    assert!(e.contains("nothere.ply"), "{e}");
    assert_eq!(e.matches("No such file").count(), 1, "{e}");
    assert!(
        !e.contains('\u{1b}'),
        "no colour codes off a terminal: {e:?}"
    );
}

#[test]
fn the_config_diff_thresholds_apply_and_flags_override_them() {
    let dir = tempfile::tempdir().expect("dir");
    common::cli::write_moved_press(dir.path(), 0.05);
    std::fs::write(dir.path().join("c.toml"), "[diff]\ntranslation_m = 0.1\n").expect("write");
    let changes = |extra: &[&str]| -> usize {
        let o = bin_in(dir.path())
            .args(extra)
            .args(["diff", "a.json", "b.json"])
            .output()
            .expect("run");
        assert!(o.status.success(), "{}", stderr(&o));
        let d: serde_json::Value = serde_json::from_slice(&o.stdout).expect("diff json");
        d["changes"].as_array().map_or(0, |c| c.len())
    };
    assert_eq!(changes(&[]), 1, "5 cm is a move by default");
    assert_eq!(
        changes(&["--config", "c.toml"]),
        0,
        "the config's 10 cm threshold applies"
    );
    let o = bin_in(dir.path())
        .args([
            "--config",
            "c.toml",
            "diff",
            "a.json",
            "b.json",
            "--translation-m",
            "0.01",
        ])
        .output()
        .expect("run");
    let d: serde_json::Value = serde_json::from_slice(&o.stdout).expect("diff json");
    assert_eq!(
        d["changes"].as_array().map(|c| c.len()),
        Some(1),
        "the flag overrides the config"
    );
}

#[test]
fn an_unknown_forced_model_and_duplicate_region_ids_are_refused() {
    let dir = tempfile::tempdir().expect("dir");
    let model = common::data("models/gazebo/dumpster.stl");
    let o = bin_in(dir.path())
        .args(["library", "import", "--db", "lib.sqlite"])
        .arg(&model)
        .output()
        .expect("import");
    assert!(o.status.success(), "{}", stderr(&o));
    let o = register_bunny(dir.path())
        .args([
            "--library",
            "lib.sqlite",
            "--model",
            "nosuch",
            "--out",
            "x.json",
        ])
        .output()
        .expect("run");
    assert!(!o.status.success());
    assert!(stderr(&o).contains("no model \"nosuch\""), "{}", stderr(&o));
    assert!(!dir.path().join("x.json").exists());
    let regions = dir.path().join("regions.json");
    std::fs::write(
        &regions,
        r#"{"regions": [{"id": "R1", "min": [0,0,0], "max": [1,1,1]},
                        {"id": "R1", "min": [2,0,0], "max": [3,1,1]}]}"#,
    )
    .expect("write");
    let o = register_bunny(dir.path())
        .args(["--library", "lib.sqlite", "--out", "x.json", "--regions"])
        .arg(&regions)
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("regions.json") && stderr(&o).contains("more than once"),
        "{}",
        stderr(&o)
    );
    let o = register_bunny(dir.path())
        .args([
            "--library",
            "lib.sqlite",
            "--tolerance",
            "-1",
            "--out",
            "x.json",
        ])
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

/// `info SCAN | head` ends quietly when the reader goes away first (as `cat`
/// does): no panic about a broken pipe, no error message.
#[test]
fn a_reader_that_goes_away_ends_the_output_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let scan = common::data("scans/stanford_bunny/bun000.ply");
    for _ in 0..3 {
        let mut child = bin_in(dir.path())
            .arg("info")
            .arg(&scan)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // The reader is gone before the scan is read and described.
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !stderr.contains("panicked") && !stderr.contains("Broken pipe"),
            "{stderr}"
        );
        use std::os::unix::process::ExitStatusExt;
        assert!(
            out.status.success() || out.status.signal() == Some(libc_sigpipe()),
            "{:?}",
            out.status
        );
    }
}

/// SIGPIPE's number on Linux.
fn libc_sigpipe() -> i32 {
    13
}

/// `serve --worker-id` names the daemon in the store's leases; a name the
/// leases cannot hold (a space) is bad usage, said before anything starts.
#[test]
fn a_worker_id_with_a_space_is_refused_naming_the_flag() {
    let dir = tempfile::tempdir().expect("dir");
    let out = bin_in(dir.path())
        .args(["serve", "--listen", "127.0.0.1:0", "--worker-id", "pod 1"])
        .env("SCAN2TWIN_DATA_DIR", dir.path())
        .output()
        .expect("run scan2twin serve");
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--worker-id") && err.contains("[worker] id"),
        "{err}"
    );
    assert!(
        !dir.path().join("twin.sqlite").exists(),
        "nothing was started"
    );
}
