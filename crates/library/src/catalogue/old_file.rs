//! A library file written by an earlier release opens with its data: the
//! SQLite file `tests/data/library-bb26b9a.sqlite` (schema 4, written by
//! main's binary at bb26b9a, see its README) copied, opened, migrated to the
//! current schema (the library's version counter starting at 0), and every
//! model read back as it was stored — names, file hashes, tags,
//! attributes, samples, thumbnails, descriptors.

use std::path::Path;

use crate::{Library, ModelKey};

const WRITTEN_BY_MAIN: &str = "tests/data/library-bb26b9a.sqlite";

#[test]
fn a_library_written_by_main_opens_with_its_models_and_is_migrated() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("library.sqlite");
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join(WRITTEN_BY_MAIN);
    std::fs::copy(&fixture, &db).unwrap();
    let before: i64 = rusqlite::Connection::open(&db)
        .unwrap()
        .pragma_query_value(None, "user_version", |r| r.get(0))
        .unwrap();
    assert_eq!(
        before, 4,
        "the fixture is of the schema before the version counter"
    );

    let lib = Library::open(&db).unwrap();
    let names: Vec<String> = lib.list().unwrap().into_iter().map(|m| m.name).collect();
    assert_eq!(names, ["press", "shelf"]);
    let press = lib.get("press").unwrap();
    assert_eq!(press.id, 1);
    assert!(press.sha256.starts_with("f9e6267b"), "{}", press.sha256);
    assert_eq!(press.tags, ["machine"]);
    assert_eq!(press.attributes.get("layer").map(String::as_str), Some("A"));
    assert!((press.length_m - 0.4).abs() < 1e-6 && (press.height_m - 0.3).abs() < 1e-6);
    assert_eq!(lib.get(ModelKey::Id(2)).unwrap().tags, ["storage"]);

    for name in ["press", "shelf"] {
        let spacings = lib.sample_spacings_m(name).unwrap();
        assert_eq!(spacings, [0.00625], "{name}");
        let samples = lib.samples(name, spacings[0]).unwrap();
        assert_eq!(samples.points.len(), 500, "{name}");
        assert_eq!(samples.normals.as_ref().map(Vec::len), Some(500), "{name}");
        let png = lib.thumbnail(name).unwrap().unwrap();
        assert!(png.starts_with(b"\x89PNG"), "{name}");
    }
    let descriptors = lib.descriptors().unwrap();
    assert_eq!(descriptors.len(), 2);
    assert!(
        descriptors.iter().all(|(_, d)| d.is_ok()),
        "{descriptors:?}"
    );

    assert_eq!(
        lib.version().unwrap(),
        0,
        "a migrated library starts at version 0"
    );
    let after: i64 = lib.with_sqlite(|c| {
        c.pragma_query_value(None, "user_version", |r| r.get(0))
            .unwrap()
    });
    assert_eq!(after, crate::migrations::latest_version());
}
