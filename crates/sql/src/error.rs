//! What the shared plumbing reports. Each variant names the database (the
//! SQLite file, or the PostgreSQL URL with its password masked) as
//! `location`; the store and the library turn it into their own error type,
//! in their own words (`From<scan2twin_sql::Error>`).

use std::path::PathBuf;

/// What went wrong below the store's or the library's logic.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// SQLite refused: the file is not a database, is locked, a query failed.
    #[error("{location}: {source}")]
    Sqlite {
        location: String,
        source: rusqlite::Error,
    },
    /// PostgreSQL refused: the server is unreachable, a query failed.
    #[error("{location}: {}", error_chain(source))]
    Postgres {
        location: String,
        source: postgres::Error,
    },
    /// A URL, password or connection that cannot be used.
    #[error("{location}: {detail}")]
    Config { location: String, detail: String },
    /// A stored value that cannot be read back; `location` is empty where
    /// the code that found it does not know the database (a [`crate::Row`]).
    #[error("{location}: stored data is damaged: {detail}")]
    Damaged { location: String, detail: String },
    /// The database was written by a newer scan2twin.
    #[error("{location}: schema version {found} is newer than this scan2twin knows ({known}); upgrade scan2twin")]
    SchemaTooNew {
        location: String,
        found: i64,
        known: i64,
    },
    /// The folder of a new SQLite file could not be made.
    #[error("{location}: cannot create its folder {}: {source}", dir.display())]
    CreateDir {
        location: String,
        dir: PathBuf,
        source: std::io::Error,
    },
}

pub type Result<T> = std::result::Result<T, Error>;

/// An error and its causes, `a: b: c` (the PostgreSQL driver's own text says
/// only "db error").
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(&format!(": {c}"));
        cause = c.source();
    }
    text
}
