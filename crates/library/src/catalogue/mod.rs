//! The SQLite catalogue: opening (WAL, foreign keys, migrations) and every SQL
//! statement the library runs. Import, filter and sampling call in here; no
//! other module speaks SQL. Reads are here (stored samples in `sample_rows`),
//! writes in `write`, tags in `tags`, what later steps prepared from a model
//! in `prepared`.

mod descriptors;
mod prepared;
mod sample_rows;
mod tags;
mod write;

pub(crate) use tags::normalise_tags;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rusqlite::{Connection, OptionalExtension, Row};

use super::error::{Error, Result};
use super::metadata::ModelMetrics;
use super::migrations::{self, MigrateError};
use super::record::ModelRecord;
use super::samples::{SampleParams, Samples};
use scan2twin_geom::cloud::Aabb;
use scan2twin_geom::units::UpAxis;

/// Where `library …` keeps its catalogue when no `--db` is given.
pub const DEFAULT_DB: &str = "var/library.sqlite";

/// Settings of a library handle. Defaults: see [`SampleParams`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LibraryParams {
    pub samples: SampleParams,
}

/// A model by library name or by catalogue id.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKey<'a> {
    Name(&'a str),
    Id(i64),
}

impl<'a> From<&'a str> for ModelKey<'a> {
    fn from(name: &'a str) -> Self {
        ModelKey::Name(name)
    }
}

impl<'a> From<&'a String> for ModelKey<'a> {
    fn from(name: &'a String) -> Self {
        ModelKey::Name(name)
    }
}

impl From<i64> for ModelKey<'_> {
    fn from(id: i64) -> Self {
        ModelKey::Id(id)
    }
}

impl std::fmt::Display for ModelKey<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ModelKey::Name(n) => write!(f, "{n:?}"),
            ModelKey::Id(id) => write!(f, "with id {id}"),
        }
    }
}

/// A handle on one catalogue file. Not `Sync`: open one per thread.
pub struct Library {
    pub(crate) conn: Connection,
    pub(crate) db: PathBuf,
    pub(crate) params: LibraryParams,
}

/// A new entry as import hands it to the catalogue.
pub(crate) struct NewModel<'a> {
    pub name_stem: &'a str,
    pub path: &'a str,
    pub sha256: &'a str,
    pub format: &'a str,
    pub unit: &'a str,
    pub unit_m: f64,
    pub up: UpAxis,
    pub metrics: &'a ModelMetrics,
    pub tags: &'a [String],
    pub attributes: &'a BTreeMap<String, String>,
    pub thumbnail_png: Option<&'a [u8]>,
    pub samples: &'a [Samples],
    /// Set when this is a new version of an existing model.
    pub version: Option<NewVersion>,
}

/// The version number and family (first version's name) of a new version.
pub(crate) struct NewVersion {
    pub number: u32,
    pub family: String,
}

const MODEL_COLUMNS: &str = "id, name, path, sha256, format, unit, unit_m, up, triangles, points, \
     length_m, width_m, height_m, box_volume_m3, mesh_volume_m3, surface_area_m2, footprint_yaw_deg, \
     min_x, min_y, min_z, max_x, max_y, max_z, created, version, retired, superseded_by";

impl Library {
    /// Opens (creating it and its directory if needed) the catalogue at `db`.
    pub fn open(db: &Path) -> Result<Library> {
        Library::open_with(db, LibraryParams::default())
    }

    /// [`Library::open`] with explicit settings.
    pub fn open_with(db: &Path, params: LibraryParams) -> Result<Library> {
        if let Some(dir) = db.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| Error::CreateDir {
                db: db.to_path_buf(),
                source,
            })?;
        }
        let conn = Connection::open(db).map_err(|source| Error::Database {
            db: db.to_path_buf(),
            source,
        })?;
        Library::setup(conn, db.to_path_buf(), params)
    }

    /// A catalogue that lives in memory only (tests, one-shot runs).
    pub fn open_in_memory(params: LibraryParams) -> Result<Library> {
        let db = PathBuf::from(":memory:");
        let conn = Connection::open_in_memory().map_err(|source| Error::Database {
            db: db.clone(),
            source,
        })?;
        Library::setup(conn, db, params)
    }

    fn setup(mut conn: Connection, db: PathBuf, params: LibraryParams) -> Result<Library> {
        let sql = |source| Error::Database {
            db: db.clone(),
            source,
        };
        scan2twin_sqlite::open_for_sharing(&conn).map_err(sql)?;
        conn.pragma_update(None, "foreign_keys", true)
            .map_err(sql)?;
        match migrations::migrate(&mut conn) {
            Ok(()) => {}
            Err(MigrateError::Sql(source)) => return Err(Error::Database { db, source }),
            Err(MigrateError::TooNew { found }) => {
                return Err(Error::SchemaTooNew {
                    db,
                    found,
                    supported: migrations::latest_version(),
                })
            }
        }
        Ok(Library { conn, db, params })
    }

    /// The catalogue file (`:memory:` for an in-memory one).
    pub fn db_path(&self) -> &Path {
        &self.db
    }

    pub fn params(&self) -> &LibraryParams {
        &self.params
    }

    /// `Ok` when a statement keyed by model `name` wrote a row; a model of that
    /// name that does not exist wrote none.
    pub(crate) fn wrote_for(&self, written: usize, name: &str) -> Result<()> {
        if written == 0 {
            return Err(Error::NotFound {
                db: self.db.clone(),
                model: format!("{name:?}"),
            });
        }
        Ok(())
    }

    /// Runs `f` in one transaction and commits it; any SQL failure is an
    /// [`Error::Database`] naming the catalogue.
    pub(crate) fn in_transaction<T>(
        &mut self,
        f: impl FnOnce(&rusqlite::Transaction<'_>) -> rusqlite::Result<T>,
    ) -> Result<T> {
        let db = self.db.clone();
        let sql = |source| Error::Database {
            db: db.clone(),
            source,
        };
        let tx = self.conn.transaction().map_err(sql)?;
        let out = f(&tx).map_err(sql)?;
        tx.commit().map_err(sql)?;
        Ok(out)
    }

    pub(crate) fn sql_err(&self, source: rusqlite::Error) -> Error {
        Error::Database {
            db: self.db.clone(),
            source,
        }
    }

    fn not_found(&self, key: ModelKey<'_>) -> Error {
        Error::NotFound {
            db: self.db.clone(),
            model: key.to_string(),
        }
    }

    /// Every model in service (not retired), ordered by name: the registration
    /// candidates, what `library list` and the filter see.
    pub fn list(&self) -> Result<Vec<ModelRecord>> {
        self.list_where("WHERE retired = 0")
    }

    /// Every model, retired versions included, ordered by name.
    pub fn list_all(&self) -> Result<Vec<ModelRecord>> {
        self.list_where("")
    }

    fn list_where(&self, clause: &str) -> Result<Vec<ModelRecord>> {
        let sql = format!("SELECT {MODEL_COLUMNS} FROM models {clause} ORDER BY name");
        let mut models = self.query_models(&sql, [])?;
        let mut tags = self.all_tags()?;
        let mut attributes = self.all_attributes()?;
        for m in &mut models {
            m.tags = tags.remove(&m.id).unwrap_or_default();
            m.attributes = attributes.remove(&m.id).unwrap_or_default();
        }
        Ok(models)
    }

    /// One model by name or id.
    pub fn get<'a>(&self, key: impl Into<ModelKey<'a>>) -> Result<ModelRecord> {
        let key = key.into();
        self.find(key)?.ok_or_else(|| self.not_found(key))
    }

    /// One model by name or id, `None` when there is none.
    pub fn find(&self, key: ModelKey<'_>) -> Result<Option<ModelRecord>> {
        let found = match key {
            ModelKey::Name(name) => {
                let sql = format!("SELECT {MODEL_COLUMNS} FROM models WHERE name = ?1");
                self.query_models(&sql, [name])?
            }
            ModelKey::Id(id) => {
                let sql = format!("SELECT {MODEL_COLUMNS} FROM models WHERE id = ?1");
                self.query_models(&sql, [id])?
            }
        };
        let Some(mut model) = found.into_iter().next() else {
            return Ok(None);
        };
        model.tags = self.tags_of(model.id)?;
        model.attributes = self.attributes_of(model.id)?;
        Ok(Some(model))
    }

    /// The model whose file has this SHA-256, if catalogued.
    pub fn find_by_sha256(&self, sha256: &str) -> Result<Option<ModelRecord>> {
        let id: Option<i64> = self
            .conn
            .query_row("SELECT id FROM models WHERE sha256 = ?1", [sha256], |r| {
                r.get(0)
            })
            .optional()
            .map_err(|e| self.sql_err(e))?;
        match id {
            Some(id) => self.find(ModelKey::Id(id)),
            None => Ok(None),
        }
    }

    fn query_models<P: rusqlite::Params>(&self, sql: &str, params: P) -> Result<Vec<ModelRecord>> {
        let mut stmt = self.conn.prepare(sql).map_err(|e| self.sql_err(e))?;
        let rows = stmt
            .query_map(params, model_from_row)
            .map_err(|e| self.sql_err(e))?;
        rows.map(|r| r.map_err(|e| self.sql_err(e))).collect()
    }
}

fn model_from_row(r: &Row<'_>) -> rusqlite::Result<ModelRecord> {
    let up: String = r.get(7)?;
    let up = up.parse::<UpAxis>().map_err(|e| {
        rusqlite::Error::FromSqlConversionFailure(7, rusqlite::types::Type::Text, e.into())
    })?;
    let path: String = r.get(2)?;
    Ok(ModelRecord {
        id: r.get(0)?,
        name: r.get(1)?,
        path: PathBuf::from(path),
        sha256: r.get(3)?,
        format: r.get(4)?,
        unit: r.get(5)?,
        unit_m: r.get(6)?,
        up,
        tags: Vec::new(),
        triangles: r.get::<_, i64>(8)?.max(0) as u64,
        points: r.get::<_, i64>(9)?.max(0) as u64,
        length_m: r.get(10)?,
        width_m: r.get(11)?,
        height_m: r.get(12)?,
        box_volume_m3: r.get(13)?,
        mesh_volume_m3: r.get(14)?,
        surface_area_m2: r.get(15)?,
        footprint_yaw_deg: r.get(16)?,
        bounds: Aabb {
            min: [r.get(17)?, r.get(18)?, r.get(19)?],
            max: [r.get(20)?, r.get(21)?, r.get(22)?],
        },
        created: r.get(23)?,
        attributes: BTreeMap::new(),
        version: r.get::<_, i64>(24)?.clamp(1, u32::MAX as i64) as u32,
        retired: r.get::<_, i64>(25)? != 0,
        superseded_by: r.get(26)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::import::ImportSettings;
    use scan2twin_geom::mesh::primitives::corner_box as box_mesh;
    use scan2twin_geom::mesh::{ModelFile, ModelShape};

    fn scratch(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("scan2twin-cat-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn coarse() -> LibraryParams {
        LibraryParams {
            samples: SampleParams {
                spacings_m: vec![0.1],
                ..Default::default()
            },
        }
    }

    fn add(
        lib: &mut Library,
        dir: &Path,
        name: &str,
        size: [f32; 3],
        tags: &[&str],
    ) -> ModelRecord {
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

    #[test]
    fn file_catalogue_is_migrated_once_in_wal_mode_and_persists() {
        let dir = scratch("persist");
        let db = dir.join("nested/lib.sqlite");
        {
            let mut lib = Library::open_with(&db, coarse()).unwrap();
            add(&mut lib, &dir, "press", [2.0, 1.0, 1.5], &["machine"]);
        }
        let lib = Library::open_with(&db, coarse()).unwrap();
        let version: i64 = lib
            .conn
            .pragma_query_value(None, "user_version", |r| r.get(0))
            .unwrap();
        assert_eq!(version, migrations::latest_version());
        let mode: String = lib
            .conn
            .pragma_query_value(None, "journal_mode", |r| r.get(0))
            .unwrap();
        assert_eq!(mode, "wal");
        let fk: i64 = lib
            .conn
            .pragma_query_value(None, "foreign_keys", |r| r.get(0))
            .unwrap();
        assert_eq!(fk, 1);
        let m = lib.get("press").unwrap();
        assert_eq!(m.tags, ["machine"]);
        assert!(!m.created.is_empty());
        assert_eq!(lib.samples("press", 0.1).unwrap().points.len() as i64, {
            lib.conn
                .query_row(
                    "SELECT count FROM samples WHERE model_id = ?1",
                    [m.id],
                    |r| r.get::<_, i64>(0),
                )
                .unwrap()
        });
    }

    #[test]
    fn newer_schema_and_non_databases_are_refused_naming_the_file() {
        let dir = scratch("refuse");
        let db = dir.join("future.sqlite");
        {
            let conn = Connection::open(&db).unwrap();
            conn.pragma_update(None, "user_version", 99).unwrap();
        }
        let err = Library::open(&db).err().unwrap().to_string();
        assert!(
            err.contains("future.sqlite") && err.contains("schema version 99"),
            "{err}"
        );
        let junk = dir.join("junk.sqlite");
        std::fs::write(&junk, vec![b'x'; 4096]).unwrap();
        let err = Library::open(&junk).err().unwrap().to_string();
        assert!(
            err.contains("junk.sqlite") && err.contains("not a database"),
            "{err}"
        );
    }

    #[test]
    fn tag_untag_remove_and_list_order() {
        let dir = scratch("crud");
        let mut lib = Library::open_in_memory(coarse()).unwrap();
        let b = add(&mut lib, &dir, "b_lathe", [2.0, 1.0, 1.5], &[]);
        add(&mut lib, &dir, "a_mill", [1.0, 1.0, 1.0], &["cnc"]);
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
            let n: i64 = lib
                .conn
                .query_row(
                    &format!(
                        "SELECT count(*) FROM {table} WHERE {} = ?1",
                        if table == "models" { "id" } else { "model_id" }
                    ),
                    [b.id],
                    |r| r.get(0),
                )
                .unwrap();
            assert_eq!(n, 0, "{table}");
        }
        let err = lib.get("b_lathe").unwrap_err().to_string();
        assert!(
            err.contains(":memory:") && err.contains("no model \"b_lathe\""),
            "{err}"
        );
        assert!(matches!(lib.remove("b_lathe"), Err(Error::NotFound { .. })));
        assert!(matches!(
            lib.tag("a_mill", &[" ".into()]),
            Err(Error::BadTag(_))
        ));
    }
}
