//! Cold = warm (issue 14): what the model bank prepares per model is stored
//! beside the catalogue by `library import` and read back by a bank opened
//! later, not built again; a stored preparation made by another format
//! version or other parameters is built again and replaced.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::process::Command;

use scan2twin::library::{ImportSettings, Library, PreparedRow};
use scan2twin::register::bank::{Levels, ModelBank, PreparationCounts};
use scan2twin::register::stored::FORMAT_VERSION;

const MODELS: [&str; 2] = ["ariac/parts_bin.stl", "gazebo/dumpster.stl"];

fn bank(db: &Path) -> ModelBank {
    scan2twin::twin::bank_from_library(Library::open(db).unwrap()).unwrap()
}

/// Model `name` prepared at the levels of its own size, with how the bank got it.
fn prepare(db: &Path, name: &str) -> (PreparationCounts, Vec<Vec<[f32; 3]>>, usize) {
    let b = bank(db);
    let i = b.entries().iter().position(|e| e.name == name).unwrap();
    let levels = Levels::for_size(b.entries()[i].diagonal_m());
    let p = b.prepared(i, levels).unwrap();
    let points = p.pyramid.levels.iter().map(|l| l.points.clone()).collect();
    (b.preparation_counts(), points, p.features.len())
}

fn counts(loaded: usize, computed: usize, stale: usize) -> PreparationCounts {
    PreparationCounts {
        loaded,
        computed,
        stale,
    }
}

#[test]
fn a_second_open_reads_what_import_stored_and_a_format_change_rebuilds_it() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lib.sqlite");
    let files: Vec<_> = MODELS
        .iter()
        .map(|m| common::data(&format!("models/{m}")))
        .collect();
    let mut lib = Library::open(&db).unwrap();
    assert!(lib
        .import(&files, &ImportSettings::default(), |_| {})
        .iter()
        .all(|o| o.result.is_ok()));
    drop(lib);

    // What `library import` runs: both models built and stored once,
    // Each at its own levels and one step coarser and finer.
    let first = bank(&db);
    let jobs: usize = first
        .entries()
        .iter()
        .map(|e| Levels::stored_for_size(e.diagonal_m()).len())
        .sum();
    assert!(jobs >= 4, "{jobs}");
    assert_eq!(first.store_preparations(), 2);
    assert_eq!(first.preparation_counts(), counts(0, jobs, 0));
    let again = bank(&db);
    assert_eq!(again.store_preparations(), 2);
    assert_eq!(
        again.preparation_counts(),
        counts(0, 0, 0),
        "checked, not built"
    );

    // A later bank reads the stored preparation: nothing is built.
    let (c, stored_points, n_features) = prepare(&db, "dumpster");
    assert_eq!(c, counts(1, 0, 0));
    assert!(n_features > 100);

    // Another format version (or other parameters) in the store: built again,
    // the same data as before, and stored in the current format.
    let lib = Library::open(&db).unwrap();
    let key = Levels::for_size(bank(&db).entries()[0].diagonal_m()).key;
    let name = bank(&db).entries()[0].name.clone();
    let row = lib.prepared_data(&name, key).unwrap().unwrap();
    assert_eq!(row.format, FORMAT_VERSION);
    let old = PreparedRow {
        format: FORMAT_VERSION + 1,
        ..row.clone()
    };
    lib.store_prepared_data(&name, key, &old).unwrap();
    let (c, _, _) = prepare(&db, &name);
    assert_eq!(c, counts(0, 1, 1));
    assert_eq!(lib.prepared_data(&name, key).unwrap(), Some(row.clone()));
    let (c, _, _) = prepare(&db, &name);
    assert_eq!(c, counts(1, 0, 0));

    let other = PreparedRow {
        params: format!("{} changed", row.params),
        ..row.clone()
    };
    lib.store_prepared_data(&name, key, &other).unwrap();
    let b = bank(&db);
    assert_eq!(b.store_preparations(), 2);
    assert_eq!(b.preparation_counts(), counts(0, 1, 1));
    assert_eq!(lib.prepared_data(&name, key).unwrap(), Some(row));

    // Unreadable bytes under the current stamp: said, built again, replaced.
    let broken = PreparedRow {
        data: b"S2TP".to_vec(),
        ..lib
            .prepared_data("dumpster", key_of(&db, "dumpster"))
            .unwrap()
            .unwrap()
    };
    lib.store_prepared_data("dumpster", key_of(&db, "dumpster"), &broken)
        .unwrap();
    let (c, points, _) = prepare(&db, "dumpster");
    assert_eq!(c, counts(0, 1, 1));
    assert_eq!(points, stored_points, "rebuilt data equals the stored data");
}

fn key_of(db: &Path, name: &str) -> u8 {
    let b = bank(db);
    let e = b.entries().iter().find(|e| e.name == name).unwrap();
    Levels::for_size(e.diagonal_m()).key
}

#[test]
fn library_import_through_the_binary_stores_every_models_preparation() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lib.sqlite");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_scan2twin"));
    cmd.args(["library", "import", "--db"]).arg(&db);
    for m in MODELS {
        cmd.arg(common::data(&format!("models/{m}")));
    }
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lib = Library::open(&db).unwrap();
    for m in lib.list().unwrap() {
        let key = key_of(&db, &m.name);
        let row = lib.prepared_data(&m.name, key).unwrap();
        assert!(
            row.is_some_and(|r| r.format == FORMAT_VERSION),
            "{} has no current preparation",
            m.name
        );
    }
    let (c, _, _) = prepare(&db, "parts_bin");
    assert_eq!(c, counts(1, 0, 0));
}
