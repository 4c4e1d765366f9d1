//! The model library shared by processes (docs/library.md): a worker's warm
//! bank in this process, and `scan2twin library import` run as another
//! process on the same library — the fleet's PostgreSQL library with its
//! shared folder, and the SQLite file, both named by `[library]` through the
//! environment (`SCAN2TWIN_LIBRARY_URL`, `SCAN2TWIN_LIBRARY_FILES`). The
//! other process's import reaches the bank at its next poll of the library's
//! version, and not before.
//!
//! The PostgreSQL variant needs `SCAN2TWIN_TEST_PG_URL` (`scripts/postgres run
//! -- cargo test --test library_fleet`); without it it prints "skipped".

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use scan2twin::library::testing::TestDatabase;
use scan2twin::library::{ImportSettings, LibraryLocation};
use scan2twin::mesh::{parametric, stl_write::write_stl, Mesh};
use scan2twin::{Twin, TwinParams};

use common::cli::{bin, run};

fn model_file(dir: &Path, name: &str, mesh: &Mesh) -> PathBuf {
    let file = dir.join(format!("{name}.stl"));
    write_stl(&file, mesh).unwrap();
    file
}

fn bank_names(twin: &Twin) -> Vec<String> {
    let mut names: Vec<String> = twin
        .bank()
        .entries()
        .iter()
        .map(|e| e.name.clone())
        .collect();
    names.sort();
    names
}

/// `import` is `scan2twin library import` with `[library]` set for the
/// library under test.
fn another_process_import_reaches_the_bank(
    location: &LibraryLocation,
    import: &mut Command,
    dir: &Path,
) {
    let mut lib = location.open().unwrap();
    let rack = model_file(dir, "rack", &parametric::rack());
    for o in lib.import(&[rack], &ImportSettings::default(), |_| {}) {
        o.result.unwrap();
    }
    drop(lib);
    let mut twin = Twin::open(location, TwinParams::default()).unwrap();
    assert_eq!(bank_names(&twin), ["rack"]);
    assert!(!twin.refresh_library().unwrap(), "nothing changed yet");

    let bench = model_file(dir, "bench", &parametric::workbench());
    let printed = run(import.arg(&bench));
    let imported: serde_json::Value =
        serde_json::from_str(printed.lines().next().unwrap()).unwrap();
    assert_eq!(imported["status"], "imported", "{printed}");
    assert_eq!(
        bank_names(&twin),
        ["rack"],
        "the bank changes only when it polls"
    );

    assert!(
        twin.refresh_library().unwrap(),
        "the other process's import is seen"
    );
    assert_eq!(bank_names(&twin), ["bench", "rack"]);
    assert!(!twin.refresh_library().unwrap(), "and taken once");
}

#[test]
fn another_process_import_reaches_the_bank_sqlite() {
    let dir = common::cli::scratch("fleet-sqlite");
    let db = dir.join("var/library.sqlite");
    let location = LibraryLocation::Sqlite(db.clone());
    let mut import = bin();
    import
        .current_dir(&dir)
        .env(
            "SCAN2TWIN_LIBRARY_URL",
            format!("sqlite://{}", db.display()),
        )
        .args(["-q", "library", "import"]);
    another_process_import_reaches_the_bank(&location, &mut import, &dir);
}

#[test]
fn another_process_import_reaches_the_bank_postgres() {
    let dir = common::cli::scratch("fleet-postgres");
    let files = dir.join("shared");
    let test = "another_process_import_reaches_the_bank_postgres";
    let Some(pg) = TestDatabase::create(test, files.clone()).unwrap() else {
        return;
    };
    let mut import = bin();
    import
        .current_dir(&dir)
        .env("SCAN2TWIN_LIBRARY_URL", pg.url_text())
        .env("SCAN2TWIN_LIBRARY_FILES", &files)
        .args(["-q", "library", "import"]);
    another_process_import_reaches_the_bank(pg.location(), &mut import, &dir);
    // The child's samples went to the shared folder, not into a SQLite file.
    assert!(files.join("blobs").is_dir());
    assert!(!dir.join("var/library.sqlite").exists());
}

#[test]
fn a_missing_shared_folder_is_refused_naming_it() {
    let dir = common::cli::scratch("fleet-no-share");
    let files = dir.join("not-mounted");
    let test = "a_missing_shared_folder_is_refused_naming_it";
    let Some(pg) = TestDatabase::create(test, files.clone()).unwrap() else {
        return;
    };
    std::fs::remove_dir(&files).unwrap();
    let out = bin()
        .current_dir(&dir)
        .env("SCAN2TWIN_LIBRARY_URL", pg.url_text())
        .env("SCAN2TWIN_LIBRARY_FILES", &files)
        .args(["library", "list", "--json"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("not-mounted")
            && err.contains("shared folder")
            && err.contains("does not exist"),
        "{err}"
    );
}
