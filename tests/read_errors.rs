//! Reader messages as a person meets them (issue 15, "doubled or misleading
//! messages"): the real binary's `info FILE` on broken files exits 3 and says
//! once, plainly, what is wrong — not a buffer error, not the wrong cause.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

fn info(dir: &Path, file: &Path) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_scan2twin"))
        .current_dir(dir)
        .arg("info")
        .arg(file)
        .output()
        .expect("run scan2twin")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn scan(rel: &str) -> PathBuf {
    common::data(&format!("scans/{rel}"))
}

/// A copy of a shared file, changed by `edit`, in a fresh folder.
fn damaged(rel: &str, name: &str, edit: impl FnOnce(&mut Vec<u8>)) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("dir");
    let mut bytes = std::fs::read(scan(rel)).expect("read shared file");
    edit(&mut bytes);
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).expect("write copy");
    (dir, path)
}

#[test]
fn a_missing_file_is_said_once_by_the_reader() {
    let dir = tempfile::tempdir().expect("dir");
    let o = info(dir.path(), Path::new("nothere.las"));
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("nothere.las"), "{e}");
    assert_eq!(e.matches("No such file").count(), 1, "{e}");
    // The reader's error itself says it once, for every caller, not only the CLI.
    let err = scan2twin::io::read_cloud(&dir.path().join("nothere.las")).unwrap_err();
    let mut chain = err.to_string();
    let mut cause = std::error::Error::source(&err);
    while let Some(c) = cause {
        chain.push_str(&format!(": {c}"));
        cause = c.source();
    }
    assert_eq!(chain.matches("No such file").count(), 1, "{chain}");
}

#[test]
fn a_truncated_laz_says_truncated_not_bad_header() {
    let (dir, path) = damaged("las/32-1-472-150-76.laz", "cut.laz", |b| {
        b.truncate(b.len() / 2)
    });
    let o = info(dir.path(), &path);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("cut.laz") && e.contains("truncated"), "{e}");
    assert!(
        !e.contains("header …") && !e.contains("not a readable LAS/LAZ header"),
        "{e}"
    );
    assert!(!e.contains("failed to fill whole buffer"), "{e}");
}

#[test]
fn a_bad_crc_e57_says_corrupt_not_truncated() {
    let dir = tempfile::tempdir().expect("dir");
    let o = info(dir.path(), &scan("e57/bad-crc.e57"));
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("bad-crc.e57") && e.contains("CRC") && e.contains("corrupt"),
        "{e}"
    );
    assert!(!e.contains("truncated"), "{e}");
}

#[test]
fn a_wrong_las_signature_is_printed_as_text() {
    let (dir, path) = damaged("las/autzen.las", "hello.las", |b| {
        b[..4].copy_from_slice(b"hell")
    });
    let o = info(dir.path(), &path);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("\"hell\"") && e.contains("LASF"), "{e}");
    assert!(!e.contains("[104, 101, 108, 108]"), "{e}");
}
