//! Issue 33, backup and restore: `scan2twin backup DIR` while the real daemon
//! runs (SQLite's online backup), `scan2twin restore DIR` into a fresh data
//! folder, and a daemon started there serves the same layout, versions,
//! changes, facilities and history. A damaged backup, or a folder that holds a
//! twin already, is refused with the file named.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::ffi::OsStr;
use std::path::Path;
use std::process::{Command, Output};

use common::daemon::{drop_scan, Daemon};
use common::halls::fixture;
use serde_json::Value;

/// `scan2twin ARGS` with `data` as the data folder.
fn scan2twin(data: &Path, args: &[&OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_scan2twin"))
        .args(args)
        .env("SCAN2TWIN_DATA_DIR", data)
        .output()
        .expect("run scan2twin")
}

fn ok(out: Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Everything a restored twin must serve as the original did.
fn served(daemon: &Daemon) -> Vec<(String, u16, Value)> {
    let mut paths: Vec<String> = [
        "/layout",
        "/layout?at=S-000001",
        "/layout/versions",
        "/changes",
        "/facilities",
        "/models",
        "/audit",
    ]
    .map(String::from)
    .to_vec();
    let (_, facilities) = daemon.get("/facilities");
    for f in facilities.as_array().unwrap() {
        paths.push(format!("/facilities/{}/history", f["id"].as_str().unwrap()));
    }
    paths
        .into_iter()
        .map(|p| {
            let (status, body) = daemon.get(&p);
            (p, status, body)
        })
        .collect()
}

#[test]
fn a_backup_taken_while_the_daemon_runs_restores_the_same_twin() {
    let f = fixture();
    let (data, elsewhere) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    std::fs::copy(&f.library, data.path().join("library.sqlite")).unwrap();
    let mut daemon = Daemon::start(data.path(), &[]);
    for (k, scan) in f.scans[..2].iter().enumerate() {
        drop_scan(scan, &data.path().join("inbox"), &format!("hall-{k}.ply"));
        daemon.wait_for_scans(k + 1, 600);
    }
    let before = served(&daemon);
    assert!(
        before.iter().all(|(_, status, _)| *status == 200),
        "{before:?}"
    );
    assert!(before.len() > 7, "no facility: {before:?}");

    // Taken while the daemon runs.
    let dir = elsewhere.path().join("backup");
    let said = ok(scan2twin(
        data.path(),
        &["backup".as_ref(), dir.as_os_str()],
    ));
    assert!(said.starts_with("backup of "), "{said}");
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    let files: Vec<&str> = manifest["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["path"].as_str().unwrap())
        .collect();
    assert!(
        files.contains(&"twin.sqlite") && files.contains(&"library.sqlite"),
        "{files:?}"
    );
    assert!(
        !dir.join("twin.sqlite-wal").exists(),
        "the copy is one standalone file"
    );
    assert_eq!(
        served(&daemon),
        before,
        "the backup changed what the daemon serves"
    );
    assert_eq!(daemon.terminate(), Some(0));

    // Into a fresh folder; a daemon there serves the same twin.
    let fresh = elsewhere.path().join("restored");
    let said = ok(scan2twin(&fresh, &["restore".as_ref(), dir.as_os_str()]));
    assert!(said.starts_with("restored "), "{said}");
    let restored = Daemon::start(&fresh, &[]);
    assert_eq!(served(&restored), before);
    drop(restored);

    // Never over an existing twin.
    let again = scan2twin(&fresh, &["restore".as_ref(), dir.as_os_str()]);
    assert!(!again.status.success());
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(
        err.contains("twin.sqlite") && err.contains("exists already"),
        "{err}"
    );

    // A damaged copy is refused before anything is written, naming the file.
    let twin = dir.join("twin.sqlite");
    let mut bytes = std::fs::read(&twin).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 0xff;
    std::fs::write(&twin, bytes).unwrap();
    let third = elsewhere.path().join("third");
    let damaged = scan2twin(&third, &["restore".as_ref(), dir.as_os_str()]);
    assert_eq!(damaged.status.code(), Some(3));
    let err = String::from_utf8_lossy(&damaged.stderr);
    assert!(err.contains("twin.sqlite: damaged"), "{err}");
    assert!(!third.join("twin.sqlite").exists());

    // A backup never writes into a folder that holds something.
    let full = scan2twin(data.path(), &["backup".as_ref(), dir.as_os_str()]);
    assert!(!full.status.success());
    assert!(String::from_utf8_lossy(&full.stderr).contains("not empty"));

    // A PostgreSQL store is PostgreSQL's tools' to copy: refused, naming them.
    let pg = Command::new(env!("CARGO_BIN_EXE_scan2twin"))
        .args(["backup".as_ref(), elsewhere.path().join("pg").as_os_str()])
        .env("SCAN2TWIN_DATA_DIR", data.path())
        .env(
            "SCAN2TWIN_STORE_URL",
            "postgres://scan2twin@127.0.0.1:1/twin",
        )
        .output()
        .unwrap();
    assert_eq!(pg.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&pg.stderr).contains("pg_dump"));
}
