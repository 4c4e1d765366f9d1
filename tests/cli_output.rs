//! Output a person can read (issue 15): `library list`, `library filter` and
//! `diff` print a table on a terminal (forced here with `SCAN2TWIN_TABLE=1`,
//! since a test's stdout is a pipe) and the same JSON as before with `--json`
//! or when piped; `info` shows units.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::cli::bin_in;

use std::path::Path;
use std::process::{Command, Output};

fn run(cmd: &mut Command) -> String {
    let o: Output = cmd.output().expect("run");
    assert!(
        o.status.success(),
        "{cmd:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn library(dir: &Path) {
    run(bin_in(dir)
        .args([
            "library",
            "import",
            "--db",
            "lib.sqlite",
            "--tag",
            "logistics",
        ])
        .arg(common::data("models/gazebo/euro_pallet.stl"))
        .arg(common::data("models/ariac/agv.stl")));
}

#[test]
fn library_list_is_a_table_on_a_terminal_and_json_when_piped() {
    let dir = tempfile::tempdir().expect("dir");
    library(dir.path());
    let list = ["library", "list", "--db", "lib.sqlite"];
    let piped = run(bin_in(dir.path()).args(list));
    let models: serde_json::Value = serde_json::from_str(&piped).expect("JSON when piped");
    assert_eq!(models.as_array().map(Vec::len), Some(2));
    let json = run(bin_in(dir.path())
        .args(list)
        .arg("--json")
        .env("SCAN2TWIN_TABLE", "1"));
    assert_eq!(json, piped, "--json wins and is the same JSON");
    let table = run(bin_in(dir.path()).args(list).env("SCAN2TWIN_TABLE", "1"));
    let lines: Vec<&str> = table.lines().collect();
    assert!(
        lines[0].starts_with("ID") && lines[0].contains("NAME"),
        "{table}"
    );
    assert!(
        lines[0].contains("LENGTH_M") && lines[0].contains("TAGS"),
        "{table}"
    );
    assert_eq!(lines.len(), 3, "{table}");
    assert!(
        table.contains("euro_pallet") && table.contains("logistics"),
        "{table}"
    );
    assert!(serde_json::from_str::<serde_json::Value>(&table).is_err());
}

#[test]
fn library_filter_is_a_table_on_a_terminal_and_json_when_piped() {
    let dir = tempfile::tempdir().expect("dir");
    library(dir.path());
    std::fs::write(
        dir.path().join("f.json"),
        r#"{"filters": [{"criterion": "length", "value": 1.2, "tolerance": 0.01}]}"#,
    )
    .expect("write");
    let filter = ["library", "filter", "--db", "lib.sqlite", "f.json"];
    let piped: serde_json::Value =
        serde_json::from_str(&run(bin_in(dir.path()).args(filter))).expect("JSON when piped");
    assert_eq!(piped[0]["name"], "euro_pallet");
    assert!(piped[0]["deviation"].is_number());
    let table = run(bin_in(dir.path()).args(filter).env("SCAN2TWIN_TABLE", "1"));
    assert!(
        table.lines().next().unwrap().contains("DEVIATION"),
        "{table}"
    );
    assert!(
        table.contains("euro_pallet") && !table.contains("agv"),
        "{table}"
    );
}

#[test]
fn diff_is_a_table_on_a_terminal_and_json_when_piped() {
    let dir = tempfile::tempdir().expect("dir");
    common::cli::write_moved_press(dir.path(), 0.5);
    let piped = run(bin_in(dir.path()).args(["diff", "a.json", "b.json"]));
    let d: serde_json::Value = serde_json::from_str(&piped).expect("JSON when piped");
    assert_eq!(d["changes"][0]["kind"], "moved");
    let json = run(bin_in(dir.path())
        .args(["diff", "a.json", "b.json", "--json"])
        .env("SCAN2TWIN_TABLE", "1"));
    assert_eq!(json, piped);
    let table = run(bin_in(dir.path())
        .args(["diff", "a.json", "b.json"])
        .env("SCAN2TWIN_TABLE", "1"));
    assert!(
        table.contains("FACILITY") && table.contains("MOVED_M"),
        "{table}"
    );
    let row = table
        .lines()
        .find(|l| l.starts_with("F-0001"))
        .expect("a row for F-0001");
    assert!(
        row.contains("moved") && row.contains("press") && row.contains("0.500"),
        "{row}"
    );
}

#[test]
fn info_shows_units() {
    let dir = tempfile::tempdir().expect("dir");
    let cube = common::data("models/step/occt-cube.step");
    let text = run(bin_in(dir.path()).arg("info").arg(&cube));
    assert!(
        text.contains("units:      m (the file's mm, converted)"),
        "{text}"
    );
    assert!(text.contains("0.0100 × 0.0100 × 0.0100 m"), "{text}");
    let json: serde_json::Value = serde_json::from_str(&run(bin_in(dir.path())
        .arg("info")
        .arg(&cube)
        .arg("--json")))
    .expect("json");
    assert_eq!(json["units"], "m");
    assert_eq!(json["file_unit"], "mm");
    let scan = common::data("scans/stanford_bunny/bun000.ply");
    let text = run(bin_in(dir.path()).arg("info").arg(&scan));
    assert!(text.contains("units:      m"), "{text}");
}

/// `line` run under a pseudo-terminal by util-linux `script`, `None` where
/// there is no `script` (the env-forced tests above still run).
fn on_a_terminal(dir: &Path, line: &str) -> Option<String> {
    let probe = Command::new("script").arg("--version").output().ok()?;
    if !probe.status.success() {
        return None;
    }
    let o = Command::new("script")
        .args(["-qec", line, "/dev/null"])
        .current_dir(dir)
        .env_remove("SCAN2TWIN_TABLE")
        .output()
        .ok()?;
    Some(String::from_utf8_lossy(&o.stdout).replace('\r', ""))
}

#[test]
fn a_real_terminal_gets_the_table() {
    let dir = tempfile::tempdir().expect("dir");
    library(dir.path());
    let line = format!(
        "{} library list --db lib.sqlite",
        env!("CARGO_BIN_EXE_scan2twin")
    );
    let Some(out) = on_a_terminal(dir.path(), &line) else {
        eprintln!("no `script` here: the pty check is skipped");
        return;
    };
    assert!(
        out.starts_with("ID") && out.contains("euro_pallet"),
        "{out}"
    );
}
