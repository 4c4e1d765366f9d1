//! A chain of rescans through the CLI (`register --initial`), each layout
//! checked against the simulator's truth: a small hall of three real models
//! (tests/common/halls.rs), then two rescans of it that each move, turn, add
//! and remove machines, in both orders and each straight after the first scan.
//!
//! Two faults this caught, both in a hall with few machines: a rescan whose
//! only tracked machine had turned by 10° carried that turn onto the machines
//! found around it (local alignment trusted one facility alone), and the rest
//! of a claimed cluster was registered onto the claimed machine again and
//! added as its copy.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;

use common::cli::{bin, run};

/// Registers `scan` (after `initial`, when given) into `out`; the layout's placements.
fn register(
    library: &Path,
    scan: &Path,
    initial: Option<&Path>,
    out: &Path,
) -> Vec<serde_json::Value> {
    let mut cmd = bin();
    cmd.arg("-q")
        .arg("register")
        .arg(scan)
        .arg("--library")
        .arg(library);
    if let Some(initial) = initial {
        cmd.arg("--initial").arg(initial);
    }
    run(cmd.arg("--out").arg(out));
    let layout: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap();
    layout["placements"].as_array().cloned().unwrap_or_default()
}

/// `scan`'s layout holds exactly its truth's machines, each right.
fn assert_right(placements: &[serde_json::Value], scan: &Path) {
    let (missed, extra) = common::truth::wrong_in(placements, &scan.with_extension("gt.json"));
    assert!(
        missed.is_empty() && extra.is_empty(),
        "{}: wrong {missed:?}, not true {extra:?}",
        scan.display()
    );
}

#[test]
fn every_layout_of_a_chain_of_rescans_is_right() {
    let f = common::halls::fixture();
    let dir = tempfile::tempdir().unwrap();
    let layout = |name: &str| dir.path().join(format!("{name}.layout.json"));
    let (hall, r23, r24) = (&f.scans[0], &f.scans[1], &f.scans[2]);
    assert_right(&register(&f.library, hall, None, &layout("hall")), hall);
    for (scan, name) in [(r23, "a"), (r24, "b")] {
        let first = register(&f.library, scan, Some(&layout("hall")), &layout(name));
        assert_right(&first, scan);
    }
    // Each rescan after the other: a rescan is carried from the last layout.
    assert_right(
        &register(&f.library, r24, Some(&layout("a")), &layout("ab")),
        r24,
    );
    assert_right(
        &register(&f.library, r23, Some(&layout("b")), &layout("ba")),
        r23,
    );
}
