//! The catalogue's own tests: SQLite's file settings, and — on both backends
//! (`on_both!`) — listing, tags, removal, the version counter, and two
//! handles on one database.

use std::path::Path;

use super::*;
use crate::testing::both::{on_both, Db};
use crate::ImportSettings;
use rusqlite::Connection;
use scan2twin_geom::mesh::primitives::corner_box as box_mesh;
use scan2twin_geom::mesh::{ModelFile, ModelShape};

fn coarse() -> LibraryParams {
    LibraryParams {
        samples: SampleParams {
            spacings_m: vec![0.1],
            ..Default::default()
        },
    }
}

fn add(lib: &mut Library, dir: &Path, name: &str, size: [f32; 3], tags: &[&str]) -> ModelRecord {
    let file = dir.join(format!("{name}.stl"));
    std::fs::write(&file, name.as_bytes()).unwrap();
    let model = ModelFile {
        shape: ModelShape::Mesh(box_mesh(size)),
        format: "test".into(),
        unit_m: 1.0,
        up: UpAxis::Z,
    };
    let settings = ImportSettings {
        tags: tags.iter().map(|t| t.to_string()).collect(),
        ..Default::default()
    };
    lib.import_model(&file, model, &settings).unwrap().model
}

fn count(lib: &Library, sql: &str, id: i64) -> i64 {
    lib.read(|c| Ok(c.query_one(sql, args![id])?))
        .unwrap()
        .int(0)
        .unwrap()
}

#[test]
fn file_catalogue_is_migrated_once_in_wal_mode_and_persists() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("nested/lib.sqlite");
    {
        let mut lib = Library::open_with(&db, coarse()).unwrap();
        add(&mut lib, dir.path(), "press", [2.0, 1.0, 1.5], &["machine"]);
    }
    let lib = Library::open_with(&db, coarse()).unwrap();
    let pragma = |name: &str| -> String {
        lib.with_sqlite(|c| {
            c.pragma_query_value(None, name, |r| r.get::<_, rusqlite::types::Value>(0))
                .map(|v| format!("{v:?}"))
                .unwrap()
        })
    };
    assert_eq!(
        pragma("user_version"),
        format!("Integer({})", crate::migrations::latest_version())
    );
    assert_eq!(pragma("journal_mode"), "Text(\"wal\")");
    assert_eq!(pragma("foreign_keys"), "Integer(1)");
    let m = lib.get("press").unwrap();
    assert_eq!(m.tags, ["machine"]);
    assert!(!m.created.is_empty());
    let stored = count(&lib, "SELECT count FROM samples WHERE model_id = ?1", m.id);
    assert_eq!(
        lib.samples("press", 0.1).unwrap().points.len() as i64,
        stored
    );
}

#[test]
fn newer_schema_and_non_databases_are_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("future.sqlite");
    {
        let conn = Connection::open(&db).unwrap();
        conn.pragma_update(None, "user_version", 99).unwrap();
    }
    let err = Library::open(&db).err().unwrap().to_string();
    assert!(
        err.contains("future.sqlite") && err.contains("schema version 99"),
        "{err}"
    );
    let junk = dir.path().join("junk.sqlite");
    std::fs::write(&junk, vec![b'x'; 4096]).unwrap();
    let err = Library::open(&junk).err().unwrap().to_string();
    assert!(
        err.contains("junk.sqlite") && err.contains("not a database"),
        "{err}"
    );
}

on_both!(
    tag_untag_remove_and_list_order,
    every_change_moves_the_version_and_caches_do_not,
    an_import_through_one_handle_is_seen_by_another,
);

fn tag_untag_remove_and_list_order(db: &Db) {
    let mut lib = db.open(coarse());
    let b = add(&mut lib, db.dir(), "b_lathe", [2.0, 1.0, 1.5], &[]);
    add(&mut lib, db.dir(), "a_mill", [1.0, 1.0, 1.0], &["cnc"]);
    let names: Vec<String> = lib.list().unwrap().into_iter().map(|m| m.name).collect();
    assert_eq!(names, ["a_mill", "b_lathe"]);
    let tagged = lib
        .tag("b_lathe", &["turning".into(), "cnc".into(), "cnc".into()])
        .unwrap();
    assert_eq!(tagged.tags, ["cnc", "turning"]);
    assert_eq!(
        lib.untag("b_lathe", &["turning".into(), "absent".into()])
            .unwrap()
            .tags,
        ["cnc"]
    );
    let removed = lib.remove(ModelKey::Id(b.id)).unwrap();
    assert_eq!(removed.name, "b_lathe");
    for table in ["samples", "tags", "models"] {
        let column = if table == "models" { "id" } else { "model_id" };
        let sql = format!("SELECT count(*) FROM {table} WHERE {column} = ?1");
        assert_eq!(count(&lib, &sql, b.id), 0, "{table}");
    }
    let err = lib.get("b_lathe").unwrap_err().to_string();
    let shown = lib.db_path().display().to_string();
    assert!(
        err.contains(&shown) && err.contains("no model \"b_lathe\""),
        "{err}"
    );
    assert!(matches!(lib.remove("b_lathe"), Err(Error::NotFound { .. })));
    assert!(matches!(
        lib.tag("a_mill", &[" ".into()]),
        Err(Error::BadTag(_))
    ));
    if db.is_postgres() {
        // The removed model's sample files left the shared folder; the kept one's stayed.
        let blobs = walk_files(&db.dir().join("files/blobs"));
        assert_eq!(blobs, 2, "a_mill's points and normals");
    }
}

fn walk_files(dir: &Path) -> usize {
    std::fs::read_dir(dir).map_or(0, |entries| {
        entries
            .flatten()
            .map(|e| match e.file_type() {
                Ok(t) if t.is_dir() => walk_files(&e.path()),
                Ok(_) => 1,
                Err(_) => 0,
            })
            .sum()
    })
}

fn every_change_moves_the_version_and_caches_do_not(db: &Db) {
    let mut lib = db.open(coarse());
    assert_eq!(lib.version().unwrap(), 0);
    add(&mut lib, db.dir(), "press", [2.0, 1.0, 1.5], &[]);
    let imported = lib.version().unwrap();
    assert!(imported > 0);
    let row = scan2twin_geom::model::PreparedRow {
        format: 1,
        params: "p".into(),
        data: b"prepared".to_vec(),
    };
    lib.store_prepared_data("press", 0, &row).unwrap();
    assert_eq!(lib.version().unwrap(), imported, "a cache is no change");
    lib.tag("press", &["machine".into()]).unwrap();
    let tagged = lib.version().unwrap();
    assert!(tagged > imported);
    lib.set_attributes(
        "press",
        &[("layer".to_string(), Some("A".to_string()))].into(),
    )
    .unwrap();
    let attributed = lib.version().unwrap();
    assert!(attributed > tagged);
    let press = db.open(coarse()).get("press").unwrap();
    assert_eq!(press.attributes.get("layer").map(String::as_str), Some("A"));
    assert_eq!(press.tags, ["machine"]);
    lib.remove("press").unwrap();
    assert!(lib.version().unwrap() > attributed);
}

fn an_import_through_one_handle_is_seen_by_another(db: &Db) {
    let mut first = db.open(coarse());
    let second = db.open(coarse());
    let before = second.version().unwrap();
    assert!(second.list().unwrap().is_empty());
    add(&mut first, db.dir(), "rack", [3.9, 1.1, 2.5], &["storage"]);
    assert_ne!(
        second.version().unwrap(),
        before,
        "the other handle sees the version move"
    );
    let seen = second.get("rack").unwrap();
    assert_eq!(seen.tags, ["storage"]);
    assert_eq!(
        second.samples("rack", 0.1).unwrap(),
        first.samples("rack", 0.1).unwrap()
    );
}
