//! The catalogue: a handle on one library ([`Library`], on SQLite or
//! PostgreSQL — `crate::backend`) and every SQL statement the library runs,
//! written once for both. Import, filter and sampling call in here; no other
//! module speaks SQL. Reads are here (stored samples in `sample_rows`), writes
//! in `write`, tags in `tags`, what later steps prepared from a model in
//! `prepared`, the library's version counter in `counter`.

mod counter;
mod descriptors;
mod prepared;
mod sample_rows;
mod tags;
mod write;

pub(crate) use tags::normalise_tags;

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::error::{Error, Result};
use super::metadata::ModelMetrics;
use super::record::ModelRecord;
use super::samples::{SampleParams, Samples};
use crate::backend::Backend;
use crate::location::LibraryLocation;
use crate::sql::{args, Conn, Row, Value};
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

/// A handle on one catalogue (a SQLite file or a PostgreSQL database). Not
/// `Sync`: open one per thread.
pub struct Library {
    /// Borrowed for one call at a time; a call never calls another inside it.
    backend: RefCell<Backend>,
    location: LibraryLocation,
    /// What errors name: the file, or the URL with its password masked.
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

impl LibraryLocation {
    /// A handle on this catalogue with the default [`LibraryParams`].
    pub fn open(&self) -> Result<Library> {
        Library::open_location(self, LibraryParams::default())
    }
}

impl Library {
    /// Opens (creating it and its directory if needed) the SQLite catalogue at `db`.
    pub fn open(db: &Path) -> Result<Library> {
        Library::open_with(db, LibraryParams::default())
    }

    /// [`Library::open`] with explicit settings.
    pub fn open_with(db: &Path, params: LibraryParams) -> Result<Library> {
        Library::open_location(&LibraryLocation::Sqlite(db.to_path_buf()), params)
    }

    /// Opens (creating and migrating it if needed) the catalogue `location`
    /// names: a SQLite file or a PostgreSQL database (`[library] url`).
    pub fn open_location(location: &LibraryLocation, params: LibraryParams) -> Result<Library> {
        let backend = Backend::open(location)?;
        Ok(Library::with_backend(backend, location.clone(), params))
    }

    /// A catalogue that lives in memory only (tests, one-shot runs).
    pub fn open_in_memory(params: LibraryParams) -> Result<Library> {
        let location = LibraryLocation::Sqlite(PathBuf::from(":memory:"));
        Ok(Library::with_backend(
            Backend::in_memory()?,
            location,
            params,
        ))
    }

    fn with_backend(backend: Backend, location: LibraryLocation, params: LibraryParams) -> Library {
        Library {
            backend: RefCell::new(backend),
            db: PathBuf::from(location.to_string()),
            location,
            params,
        }
    }

    /// The catalogue file (`:memory:` for an in-memory one; the URL, its
    /// password masked, for PostgreSQL).
    pub fn db_path(&self) -> &Path {
        &self.db
    }

    /// Where this catalogue is.
    pub fn location(&self) -> &LibraryLocation {
        &self.location
    }

    /// `sqlite` or `postgres`.
    pub fn backend_name(&self) -> &'static str {
        self.backend.borrow().name()
    }

    pub fn params(&self) -> &LibraryParams {
        &self.params
    }

    fn backend(&self) -> Result<std::cell::RefMut<'_, Backend>> {
        self.backend.try_borrow_mut().map_err(|_| Error::Config {
            location: self.db.display().to_string(),
            detail: "the library handle was called from inside one of its own calls".into(),
        })
    }

    /// `f` with each statement on its own (reads, and writes of one statement).
    pub(crate) fn read<T>(&self, f: impl FnOnce(&mut dyn Conn) -> Result<T>) -> Result<T> {
        let location = self.db.display().to_string();
        self.backend()?.read(&location, f)
    }

    /// `f` in one transaction holding the library's write lock.
    pub(crate) fn write<T>(&self, f: impl FnOnce(&mut dyn Conn) -> Result<T>) -> Result<T> {
        let location = self.db.display().to_string();
        self.backend()?.write(&location, f)
    }

    /// [`Library::write`] of a change to the catalogue's models (an import,
    /// a removal, tags, attributes): the library's version moves on with it,
    /// in the same transaction (`counter`).
    pub(crate) fn change<T>(&self, f: impl FnOnce(&mut dyn Conn) -> Result<T>) -> Result<T> {
        self.write(|c| {
            let out = f(c)?;
            counter::bump(c)?;
            Ok(out)
        })
    }

    /// `Ok` when a statement keyed by model `name` wrote a row; a model of that
    /// name that does not exist wrote none.
    pub(crate) fn wrote_for(&self, written: u64, name: &str) -> Result<()> {
        if written == 0 {
            return Err(Error::NotFound {
                db: self.db.clone(),
                model: format!("{name:?}"),
            });
        }
        Ok(())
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
        let mut models = self.query_models(&sql, &[])?;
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
                self.query_models(&sql, args![name])?
            }
            ModelKey::Id(id) => {
                let sql = format!("SELECT {MODEL_COLUMNS} FROM models WHERE id = ?1");
                self.query_models(&sql, args![id])?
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
        let row = self
            .read(|c| Ok(c.query_opt("SELECT id FROM models WHERE sha256 = ?1", args![sha256])?))?;
        match row {
            Some(row) => self.find(ModelKey::Id(row.int(0)?)),
            None => Ok(None),
        }
    }

    fn query_models(&self, sql: &str, args: &[Value]) -> Result<Vec<ModelRecord>> {
        let rows = self.read(|c| Ok(c.query(sql, args)?))?;
        rows.iter().map(|r| self.model_from_row(r)).collect()
    }

    fn model_from_row(&self, r: &Row) -> Result<ModelRecord> {
        let up = r.text(7)?;
        let up = up.parse::<UpAxis>().map_err(|e| Error::Damaged {
            db: self.db.clone(),
            detail: format!(
                "model {:?}: up axis {up:?}: {e}",
                r.opt_text(1).ok().flatten()
            ),
        })?;
        Ok(ModelRecord {
            id: r.int(0)?,
            name: r.text(1)?,
            path: PathBuf::from(r.text(2)?),
            sha256: r.text(3)?,
            format: r.text(4)?,
            unit: r.text(5)?,
            unit_m: r.real(6)?,
            up,
            tags: Vec::new(),
            triangles: r.int(8)?.max(0) as u64,
            points: r.int(9)?.max(0) as u64,
            length_m: r.real(10)?,
            width_m: r.real(11)?,
            height_m: r.real(12)?,
            box_volume_m3: r.real(13)?,
            mesh_volume_m3: r.opt_real(14)?,
            surface_area_m2: r.opt_real(15)?,
            footprint_yaw_deg: r.real(16)?,
            bounds: Aabb {
                min: [r.real(17)?, r.real(18)?, r.real(19)?],
                max: [r.real(20)?, r.real(21)?, r.real(22)?],
            },
            created: r.text(23)?,
            attributes: BTreeMap::new(),
            version: r.int(24)?.clamp(1, u32::MAX as i64) as u32,
            retired: r.int(25)? != 0,
            superseded_by: r.opt_text(26)?,
        })
    }

    /// The SQLite connection, for tests of SQLite's own settings.
    #[cfg(test)]
    pub(crate) fn with_sqlite<T>(&self, f: impl FnOnce(&rusqlite::Connection) -> T) -> T {
        match &*self.backend.borrow() {
            Backend::Sqlite(c) => f(c),
            Backend::Postgres(_) => panic!("not a SQLite library"),
        }
    }
}

#[cfg(test)]
mod old_file;
#[cfg(test)]
mod tests;
