//! End-to-end tests of the model library on the real models in `tests/data/models`.
//!
//! Tests named `needs_readers_…` read STL, COLLADA and STEP files through
//! `mesh::read_model`, so they fail until the format readers are merged; the
//! others run anywhere.
//!
//! Dedupe is by file content (SHA-256): each `.DAE` and the `.stl` converted from
//! it are the same geometry in different units and bytes, so they are two
//! models. Folders are walked in sorted byte order, so the `.DAE` (upper-case
//! extension sorts first) gets the plain stem and the `.stl` gets `stem-2`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::sync::OnceLock;

use scan2twin::library::{Filter, ImportSettings, ImportStatus, Library};

fn scratch_db(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("library-tests");
    std::fs::create_dir_all(&dir).unwrap();
    let db = dir.join(format!("{name}.sqlite"));
    for suffix in ["", "-wal", "-shm"] {
        let _ = std::fs::remove_file(format!("{}{suffix}", db.display()));
    }
    db
}

/// The whole models folder imported once into a catalogue shared by the tests
/// that only read it.
fn whole_library() -> &'static PathBuf {
    static DB: OnceLock<PathBuf> = OnceLock::new();
    DB.get_or_init(|| {
        let db = scratch_db("whole");
        let mut lib = Library::open(&db).unwrap();
        let outcomes = lib.import(
            &[common::data("models")],
            &ImportSettings::default(),
            |_| {},
        );
        let failures: Vec<String> = outcomes
            .iter()
            .filter_map(|o| o.result.as_ref().err().map(|e| e.to_string()))
            .collect();
        assert!(
            failures.is_empty(),
            "import failures:\n{}",
            failures.join("\n")
        );
        db
    })
}

#[test]
fn needs_readers_import_whole_models_folder() {
    let lib = Library::open(whole_library()).unwrap();
    let models = lib.list().unwrap();
    // Every model file under models/ (the URDFs are skipped), minus byte-identical files.
    assert_eq!(models.len(), 71);
    for m in &models {
        assert!(
            m.path.is_absolute() && m.path.is_file(),
            "{}: {}",
            m.name,
            m.path.display()
        );
        assert!(
            m.length_m >= m.width_m && m.width_m >= 0.0 && m.height_m > 0.0,
            "{}: {m:?}",
            m.name
        );
        assert!(
            !lib.sample_spacings_m(m.name.as_str()).unwrap().is_empty(),
            "{} has no samples",
            m.name
        );
    }
    // Two robots have a base_link.stl each: the second walked one gets -2.
    let base = lib.get("base_link").unwrap();
    let base2 = lib.get("base_link-2").unwrap();
    assert!(
        base.path.ends_with("kuka_kr16_2_links/base_link.stl"),
        "{}",
        base.path.display()
    );
    assert!(
        base2.path.ends_with("kuka_kr210l150_links/base_link.stl"),
        "{}",
        base2.path.display()
    );
    // Same geometry in cm (DAE) and m (STL): the same metadata.
    let (dae, stl) = (
        lib.get("ShelfD_01").unwrap(),
        lib.get("ShelfD_01-2").unwrap(),
    );
    assert_eq!(dae.unit, "cm");
    assert_eq!(stl.unit, "m");
    for (a, b) in [
        (dae.length_m, stl.length_m),
        (dae.width_m, stl.width_m),
        (dae.height_m, stl.height_m),
    ] {
        assert!((a - b).abs() < 1e-3, "{a} vs {b}");
    }
    let samples = lib.samples("ShelfD_01-2", 0.02).unwrap();
    assert!(samples.points.len() > 1000);
    assert_eq!(
        samples.normals.as_ref().map(Vec::len),
        Some(samples.points.len())
    );
}

#[test]
fn needs_readers_filter_length_3_92_finds_exactly_the_two_shelves_and_their_twins() {
    let lib = Library::open(whole_library()).unwrap();
    let filter = Filter::from_json(
        r#"{"filters": [{"criterion": "length", "value": 3.92, "tolerance": 0.02}]}"#,
    )
    .unwrap();
    let found = lib.filter(&filter).unwrap();
    let names: BTreeSet<&str> = found.iter().map(|m| m.model.name.as_str()).collect();
    assert_eq!(
        names,
        BTreeSet::from(["ShelfD_01", "ShelfD_01-2", "ShelfE_01", "ShelfE_01-2"])
    );
    let paths: BTreeSet<PathBuf> = found.iter().map(|m| m.model.path.clone()).collect();
    let expected: BTreeSet<PathBuf> = [
        "ShelfD_01.DAE",
        "ShelfD_01.stl",
        "ShelfE_01.DAE",
        "ShelfE_01.stl",
    ]
    .iter()
    .map(|f| {
        common::data(&format!("models/aws_warehouse/{f}"))
            .canonicalize()
            .unwrap()
    })
    .collect();
    assert_eq!(paths, expected);
    assert!(found.iter().all(|m| m.model.path.is_absolute()));
    // Closest first, then by name; the JSON carries the documented keys.
    assert!(found
        .windows(2)
        .all(|w| w[0].deviation <= w[1].deviation + 1e-9));
    let json = serde_json::to_value(&found).unwrap();
    assert!(json[0]["path"].as_str().unwrap().starts_with('/'));
    assert!(json[0]["length"].as_f64().unwrap() > 3.8);
}

#[test]
fn needs_readers_importing_twice_does_not_duplicate() {
    let db = scratch_db("twice");
    let folder = common::data("models/aws_warehouse");
    let mut lib = Library::open(&db).unwrap();
    let first = lib.import(
        std::slice::from_ref(&folder),
        &ImportSettings::default(),
        |_| {},
    );
    assert_eq!(first.len(), 16);
    assert!(
        first
            .iter()
            .all(|o| matches!(&o.result, Ok(d) if d.status == ImportStatus::Imported)),
        "{first:?}"
    );
    let before = lib.list().unwrap();
    let tags = ImportSettings {
        tags: vec!["warehouse".into()],
        ..Default::default()
    };
    let second = lib.import(&[folder], &tags, |_| {});
    assert!(
        second
            .iter()
            .all(|o| matches!(&o.result, Ok(d) if d.status == ImportStatus::AlreadyPresent)),
        "{second:?}"
    );
    let after = lib.list().unwrap();
    assert_eq!(after.len(), before.len());
    assert!(after.iter().all(|m| m.tags == ["warehouse"]));
    assert_eq!(
        after
            .iter()
            .map(|m| (&m.name, &m.sha256))
            .collect::<Vec<_>>(),
        before
            .iter()
            .map(|m| (&m.name, &m.sha256))
            .collect::<Vec<_>>()
    );
}

#[test]
fn needs_readers_one_bad_path_does_not_stop_the_rest() {
    let db = scratch_db("partial");
    let mut lib = Library::open(&db).unwrap();
    let paths = [
        common::data("models/robots/kuka_kr16_2_links/kr16_2.urdf"),
        common::data("models/does-not-exist.stl"),
        common::data("models/gazebo/cafe_table.stl"),
    ];
    let outcomes = lib.import(&paths, &ImportSettings::default(), |_| {});
    assert_eq!(outcomes.len(), 3);
    let urdf = outcomes[0].result.as_ref().unwrap_err().to_string();
    assert!(
        urdf.contains("kr16_2.urdf") && urdf.contains("unknown model extension"),
        "{urdf}"
    );
    let missing = outcomes[1].result.as_ref().unwrap_err().to_string();
    assert!(missing.contains("does-not-exist.stl"), "{missing}");
    let table = outcomes[2].result.as_ref().unwrap();
    assert_eq!(table.model.name, "cafe_table");
    assert!(
        (table.model.length_m - 0.914).abs() < 0.01 && (table.model.width_m - 0.914).abs() < 0.01
    );
}

#[test]
fn explicit_file_with_unknown_extension_is_an_error_naming_it() {
    let db = scratch_db("unknown");
    let mut lib = Library::open(&db).unwrap();
    let urdf = common::data("models/robots/kuka_kr16_2_links/kr16_2.urdf");
    let outcomes = lib.import(&[urdf], &ImportSettings::default(), |_| {});
    let err = outcomes[0].result.as_ref().unwrap_err().to_string();
    assert!(
        err.contains("kr16_2.urdf") && err.contains("unknown model extension"),
        "{err}"
    );
    assert!(lib.list().unwrap().is_empty());
}
