//! `library import` as a person meets it (issue 15): progress, errors said
//! once, warnings without colour codes off a terminal, another `--unit` said
//! and `--force` re-reading, a unit overriding the file's own warned, absurd
//! sizes warned, and `remove` taking the id that import prints.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::cli::{bin_in, stderr};

use std::path::Path;
use std::process::Output;

/// Imports into `lib.sqlite` in `dir`; the objects printed, and the output.
fn import(dir: &Path, extra: &[&str], files: &[&Path]) -> (Vec<serde_json::Value>, Output) {
    let o = bin_in(dir)
        .args(["library", "import", "--db", "lib.sqlite"])
        .args(extra)
        .args(files)
        .output()
        .expect("import");
    let objects = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect();
    (objects, o)
}

#[test]
fn import_reports_a_line_per_model_and_each_error_once() {
    let dir = tempfile::tempdir().expect("dir");
    let bad = dir.path().join("bad.stl");
    std::fs::write(&bad, b"solid x\nendsolid x\n").expect("write");
    let pallet = common::data("models/gazebo/euro_pallet.stl");
    let (objects, o) = import(dir.path(), &[], &[&pallet, &bad]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("importing 1/2: ") && e.contains("importing 2/2: "),
        "{e}"
    );
    assert_eq!(e.matches("no triangles").count(), 1, "said once: {e}");
    assert!(e.contains("1 of 2 files could not be imported"), "{e}");
    assert_eq!(objects.len(), 1);
    assert_eq!(objects[0]["status"], "imported");
}

#[test]
fn another_unit_is_said_and_force_reimports_it() {
    let dir = tempfile::tempdir().expect("dir");
    let pallet = common::data("models/gazebo/euro_pallet.stl");
    let (first, o) = import(dir.path(), &[], &[&pallet]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(first[0]["unit"], "m");
    let (again, o) = import(dir.path(), &["--unit", "cm"], &[&pallet]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(again[0]["status"], "already_present");
    assert_eq!(again[0]["unit"], "m", "the stored unit stays");
    let e = stderr(&o);
    assert!(
        e.contains("already in the library")
            && e.contains("unit cm not applied")
            && e.contains("--force"),
        "{e}"
    );
    assert!(
        !e.contains('\u{1b}'),
        "no colour codes off a terminal: {e:?}"
    );
    let (forced, o) = import(dir.path(), &["--unit", "cm", "--force"], &[&pallet]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(forced[0]["status"], "replaced");
    assert_eq!(forced[0]["unit"], "cm");
    assert_eq!(forced[0]["name"], "euro_pallet", "same name");
    let length = forced[0]["length"].as_f64().expect("length");
    assert!((length - 0.012).abs() < 1e-4, "{length}");
    assert!(stderr(&o).contains("re-imported"), "{}", stderr(&o));
}

#[test]
fn a_unit_overriding_the_files_own_is_warned() {
    let dir = tempfile::tempdir().expect("dir");
    let cube = common::data("models/step/occt-cube.step");
    let (objects, o) = import(dir.path(), &["--unit", "cm"], &[&cube]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(objects[0]["unit"], "cm");
    let e = stderr(&o);
    assert!(
        e.contains("occt-cube.step")
            && e.contains("declares its unit as 0.001 m")
            && e.contains("overrides it"),
        "{e}"
    );
    // Without --unit, the file's millimetres are taken without a word.
    let dir = tempfile::tempdir().expect("dir");
    let (_, o) = import(dir.path(), &[], &[&cube]);
    assert!(!stderr(&o).contains("overrides"), "{}", stderr(&o));
}

#[test]
fn an_absurd_size_warns_that_the_unit_is_probably_wrong() {
    let dir = tempfile::tempdir().expect("dir");
    let pallet = common::data("models/gazebo/euro_pallet.stl");
    let (_, o) = import(dir.path(), &["--unit", "mm"], &[&pallet]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("euro_pallet.stl") && e.contains("unit is probably wrong"),
        "{e}"
    );
    // A 210 m "pallet": one triangle drawn in millimetres, read as metres.
    let big = dir.path().join("big.stl");
    std::fs::write(
        &big,
        "solid big\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 210 0 0\nvertex 0 150 10\nendloop\nendfacet\nendsolid big\n",
    )
    .expect("write");
    let (_, o) = import(dir.path(), &[], &[&big]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("210") && e.contains("unit is probably wrong"),
        "{e}"
    );
    // A machine-sized model is not warned about.
    let (_, o) = import(dir.path(), &[], &[&common::data("models/ariac/agv.stl")]);
    assert!(!stderr(&o).contains("probably wrong"), "{}", stderr(&o));
}

#[test]
fn remove_accepts_the_id_that_import_prints() {
    let dir = tempfile::tempdir().expect("dir");
    let pallet = common::data("models/gazebo/euro_pallet.stl");
    let (objects, o) = import(dir.path(), &[], &[&pallet]);
    assert!(o.status.success(), "{}", stderr(&o));
    let id = objects[0]["id"].as_i64().expect("id").to_string();
    let o = bin_in(dir.path())
        .args(["library", "remove", "--db", "lib.sqlite", &id])
        .output()
        .expect("remove");
    assert!(o.status.success(), "{}", stderr(&o));
    let removed: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(removed["outcome"], "removed");
    assert_eq!(removed["name"], "euro_pallet");
    let o = bin_in(dir.path())
        .args(["library", "remove", "--db", "lib.sqlite", &id])
        .output()
        .expect("remove");
    assert!(!o.status.success());
    assert!(stderr(&o).contains(&id), "{}", stderr(&o));
}
