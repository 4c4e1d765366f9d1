//! Issue 34, IFC 4: the export of a hall of real models read by IfcOpenShell
//! (tests/export_check/check_ifc.py): it validates against the IFC4 schema, one
//! element per facility of the class its model's `ifc_class` names, placed
//! within 1 mm / 0.01° of `world_from_model`, `Pset_Scan2twin` holding the
//! layout's values, geometry IfcOpenShell triangulates whose bounding box is the
//! model's extent within 1 % — in millimetres with the meshes decimated to 500
//! triangles, and in metres as they are. The same layout gives the same bytes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
#[path = "planning/fixture.rs"]
mod fixture;

use common::cli::{bin, run, scratch};

#[test]
fn ifcopenshell_validates_the_ifc_export_and_finds_every_facility_as_placed() {
    let dir = scratch("export-ifc");
    let hall = fixture::hall(&dir);
    run(bin()
        .args([
            "library",
            "set",
            "dumpster",
            "ifc_class=IfcFurnishingElement",
            "--db",
        ])
        .arg(&hall.library));
    let listed = run(bin()
        .args(["library", "list", "--json", "--db"])
        .arg(&hall.library));
    std::fs::write(&hall.models, listed).expect("models.json");
    for (unit, max_triangles) in [("mm", "500"), ("m", "20000")] {
        let out = dir.join(format!("hall-{unit}.ifc"));
        let env = [
            ("SCAN2TWIN_EXPORT_IFC_UNIT", unit),
            ("SCAN2TWIN_EXPORT_IFC_MAX_TRIANGLES", max_triangles),
        ];
        fixture::export(&hall, "ifc", &out, &env);
        let said = fixture::python_check(
            "check_ifc.py",
            &[
                hall.layout.as_os_str(),
                out.as_os_str(),
                hall.models.as_os_str(),
                unit.as_ref(),
                max_triangles.as_ref(),
            ],
        );
        assert!(said.contains("no errors"), "{said}");
        // The file's name is in its header: the same name elsewhere.
        let again = dir.join("again").join(format!("hall-{unit}.ifc"));
        fixture::export(&hall, "ifc", &again, &env);
        assert_eq!(
            std::fs::read(&again).ok(),
            std::fs::read(&out).ok(),
            "same layout, same bytes"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
