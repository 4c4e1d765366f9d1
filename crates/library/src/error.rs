//! The library's error type: every variant names the database (the SQLite
//! file, or the PostgreSQL URL with its password masked) or the model file it
//! is about and says what is wrong.

use std::path::PathBuf;

use scan2twin_sql::error_chain;

/// Everything that can go wrong in the model library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// SQLite refused: the file is not a database, is locked, a query failed.
    #[error("model library {}: {source}", db.display())]
    Database {
        db: PathBuf,
        source: rusqlite::Error,
    },
    /// PostgreSQL refused: the server is unreachable, a query failed.
    #[error("model library {}: {}", db.display(), error_chain(source))]
    Postgres {
        db: PathBuf,
        source: postgres::Error,
    },
    /// A `[library]` URL, password or handle that cannot be used.
    #[error("model library {location}: {detail}")]
    Config { location: String, detail: String },
    /// A stored value that cannot be read back (a wrong column type, a
    /// missing file of the shared folder).
    #[error("model library {}: stored data is damaged: {detail}", db.display())]
    Damaged { db: PathBuf, detail: String },
    /// The catalogue was written by a newer scan2twin.
    #[error("model library {}: schema version {found} is newer than this build understands (up to {supported}); use a newer scan2twin", db.display())]
    SchemaTooNew {
        db: PathBuf,
        found: i64,
        supported: i64,
    },
    /// The library's directory could not be created.
    #[error("model library {}: cannot create its directory: {source}", db.display())]
    CreateDir { db: PathBuf, source: std::io::Error },
    /// A model file could not be read (missing, unknown format, corrupt).
    #[error(transparent)]
    Read(#[from] scan2twin_geom::io::Error),
    /// A file or folder given to import could not be listed or hashed.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The file was read but its geometry cannot be catalogued (no vertices, NaN).
    #[error("{}: {detail}", path.display())]
    BadModel { path: PathBuf, detail: String },
    /// No model with that name (or id) in the catalogue.
    #[error("model library {}: no model {model}", db.display())]
    NotFound { db: PathBuf, model: String },
    /// A library filter that is not valid JSON of the documented shape, or has bad values.
    #[error("library filter: {0}")]
    Filter(String),
    /// A tag that is empty or only whitespace.
    #[error("invalid tag {0:?}: tags must not be empty")]
    BadTag(String),
    /// An attribute with a bad key or value (`key=value` syntax, `colour` not `#RRGGBB`).
    #[error("invalid attribute: {0}")]
    BadAttribute(String),
    /// A sidecar import file (`NAME.toml`, `_import.toml`) that does not parse.
    #[error("{}: {detail}", path.display())]
    BadSidecar { path: PathBuf, detail: String },
    /// A model still placed in the current layout cannot be removed.
    #[error("model {model:?} is used by the current layout (facilities {}); it cannot be removed", facilities.join(", "))]
    InUse {
        model: String,
        facilities: Vec<String>,
    },
    /// A model that cannot be converted to the asked format (a point-cloud model to STL).
    #[error("model {model:?}: {detail}")]
    Convert { model: String, detail: String },
    /// Samples at a spacing the catalogue does not hold for that model.
    #[error("model library {}: model {model:?} has no samples at {spacing_m} m (stored spacings: {stored})", db.display())]
    NoSamples {
        db: PathBuf,
        model: String,
        spacing_m: f64,
        stored: String,
    },
    /// A stored sample blob whose length does not match its point count.
    #[error("model library {}: samples of model {model:?} at {spacing_m} m are corrupt: {detail}", db.display())]
    CorruptSamples {
        db: PathBuf,
        model: String,
        spacing_m: f64,
        detail: String,
    },
}

impl From<scan2twin_sql::Error> for Error {
    /// The shared plumbing's error in the library's words.
    fn from(e: scan2twin_sql::Error) -> Self {
        use scan2twin_sql::Error as Sql;
        match e {
            Sql::Sqlite { location, source } => Error::Database {
                db: location.into(),
                source,
            },
            Sql::Postgres { location, source } => Error::Postgres {
                db: location.into(),
                source,
            },
            Sql::Config { location, detail } => Error::Config { location, detail },
            Sql::Damaged { location, detail } => Error::Damaged {
                db: location.into(),
                detail,
            },
            Sql::SchemaTooNew {
                location,
                found,
                known,
            } => Error::SchemaTooNew {
                db: location.into(),
                found,
                supported: known,
            },
            Sql::CreateDir {
                location, source, ..
            } => Error::CreateDir {
                db: location.into(),
                source,
            },
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;
