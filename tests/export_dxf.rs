//! Issue 34, DXF: the floor plan export read by ezdxf
//! (tests/export_check/check_dxf.py): its audit finds no error and nothing to
//! repair, millimetres are declared, every INSERT stands at its facility's
//! position and rotation within 1 mm / 0.01° and inserts its model's block, the
//! labels and the hall, structure and label layers are there. Same layout, same bytes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
#[path = "planning/fixture.rs"]
mod fixture;

use common::cli::scratch;

#[test]
fn ezdxf_audits_the_dxf_export_and_finds_every_insert_in_place() {
    let dir = scratch("export-dxf");
    let hall = fixture::hall(&dir);
    let out = dir.join("hall.dxf");
    fixture::export(&hall, "dxf", &out, &[]);
    let said = fixture::python_check("check_dxf.py", &[hall.layout.as_os_str(), out.as_os_str()]);
    assert!(said.contains("audit: 0 errors"), "{said}");
    let again = dir.join("again.dxf");
    fixture::export(&hall, "dxf", &again, &[]);
    assert_eq!(
        std::fs::read(&again).ok(),
        std::fs::read(&out).ok(),
        "same layout, same bytes"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
