//! The SQLite catalogue's schema, as an append-only list of migrations
//! (PostgreSQL's are `backend_pg::schema`).
//!
//! `PRAGMA user_version` holds how many steps a database has had; opening applies
//! the rest (`scan2twin_sql::sqlite::migrate`), each in its own transaction
//! together with the version bump, so a crash leaves the database at a step
//! boundary. Never edit a released step: append a new one.

/// Step `i` brings a database from version `i` to `i + 1`.
pub const MIGRATIONS: &[&str] = &[
    // 1: models, tags, registration samples.
    "CREATE TABLE models (
        id                INTEGER PRIMARY KEY,
        name              TEXT NOT NULL UNIQUE,
        path              TEXT NOT NULL,
        sha256            TEXT NOT NULL UNIQUE,
        format            TEXT NOT NULL,
        unit              TEXT NOT NULL,
        unit_m            REAL NOT NULL,
        up                TEXT NOT NULL,
        triangles         INTEGER NOT NULL,
        points            INTEGER NOT NULL,
        length_m          REAL NOT NULL,
        width_m           REAL NOT NULL,
        height_m          REAL NOT NULL,
        box_volume_m3     REAL NOT NULL,
        mesh_volume_m3    REAL,
        surface_area_m2   REAL,
        footprint_yaw_deg REAL NOT NULL,
        min_x REAL NOT NULL, min_y REAL NOT NULL, min_z REAL NOT NULL,
        max_x REAL NOT NULL, max_y REAL NOT NULL, max_z REAL NOT NULL,
        created           TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now'))
    );
    CREATE TABLE tags (
        model_id INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
        tag      TEXT NOT NULL,
        PRIMARY KEY (model_id, tag)
    );
    CREATE INDEX tags_by_tag ON tags(tag);
    CREATE TABLE samples (
        model_id   INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
        spacing_um INTEGER NOT NULL,
        count      INTEGER NOT NULL,
        points     BLOB NOT NULL,
        normals    BLOB,
        PRIMARY KEY (model_id, spacing_um)
    );",
    // 2: versions (a changed file under a name in use is a new version, the old
    // one retired but kept for history), planner attributes, thumbnails.
    "ALTER TABLE models ADD COLUMN version INTEGER NOT NULL DEFAULT 1;
    ALTER TABLE models ADD COLUMN retired INTEGER NOT NULL DEFAULT 0;
    ALTER TABLE models ADD COLUMN superseded_by TEXT;
    ALTER TABLE models ADD COLUMN family TEXT;
    CREATE TABLE attributes (
        model_id INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
        key      TEXT NOT NULL,
        value    TEXT NOT NULL,
        PRIMARY KEY (model_id, key)
    );
    CREATE INDEX attributes_by_value ON attributes(key, value);
    CREATE TABLE thumbnails (
        model_id INTEGER PRIMARY KEY REFERENCES models(id) ON DELETE CASCADE,
        png      BLOB NOT NULL
    );",
    // 3: what registration prepares per model (voxel pyramids, normals, FPFH),
    // computed once at import and read at every start: opaque to the library,
    // written and checked by `register::stored`. `format` and `params` say
    // what made the data; a row that does not match the code is rebuilt.
    "CREATE TABLE prepared (
        model_id   INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
        levels_key INTEGER NOT NULL,
        format     INTEGER NOT NULL,
        params     TEXT NOT NULL,
        data       BLOB NOT NULL,
        PRIMARY KEY (model_id, levels_key)
    );",
    // 4: a compact shape descriptor per model (`library::descriptor`), made at
    // import and read for every model when registration starts, so
    // preselection ranks a large library without reading samples. `format`
    // says what made it; one that does not match the code is recomputed.
    "CREATE TABLE descriptors (
        model_id INTEGER PRIMARY KEY REFERENCES models(id) ON DELETE CASCADE,
        format   INTEGER NOT NULL,
        data     BLOB NOT NULL
    );",
    // 5: the library's version (`catalogue::counter`), moved on by every
    // change to the models, so a worker's warm bank can tell it is stale by
    // reading one row. The PostgreSQL schema starts here (`backend_pg::schema`).
    "CREATE TABLE IF NOT EXISTS catalogue_state (
        id      INTEGER PRIMARY KEY CHECK (id = 1),
        version INTEGER NOT NULL
    );
    INSERT INTO catalogue_state (id, version) VALUES (1, 0) ON CONFLICT DO NOTHING;",
];

/// The schema version this build writes.
pub fn latest_version() -> i64 {
    MIGRATIONS.len() as i64
}

#[cfg(test)]
mod tests {
    use crate::Library;

    #[test]
    fn two_openers_of_a_new_catalogue_both_get_it() {
        for round in 0..20 {
            let dir = tempfile::tempdir().unwrap();
            let db = dir.path().join("library.sqlite");
            let openers: Vec<_> = (0..3)
                .map(|_| {
                    let db = db.clone();
                    std::thread::spawn(move || {
                        Library::open(&db).map(|lib| lib.list().map(|m| m.len()))
                    })
                })
                .collect();
            for o in openers {
                let listed = o.join().unwrap();
                assert!(
                    matches!(listed, Ok(Ok(0))),
                    "round {round}: {:?}",
                    listed
                        .map(|l| l.map_err(|e| e.to_string()))
                        .map_err(|e| e.to_string())
                );
            }
        }
    }
}
