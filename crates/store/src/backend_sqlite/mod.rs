//! The SQLite backend: `twin.sqlite` opened for sharing (WAL, busy timeout)
//! with full sync and foreign keys, and its migrations ([`schema`]). The
//! opening, the migration runner and the SQL surface on rusqlite are
//! `scan2twin_sql::sqlite`'s.

use std::path::Path;

use rusqlite::Connection;
use scan2twin_sql::sqlite::{self, SqliteSchema};

mod schema;

use super::Result;

/// What the store asks of its file.
const SCHEMA: SqliteSchema = SqliteSchema {
    pragmas: "PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON;",
    migrations: schema::MIGRATIONS,
    migrated_log: None,
};

/// Opens (creating it and its folder if needed) and migrates the file.
pub(super) fn open(path: &Path) -> Result<Connection> {
    Ok(sqlite::open(path, &SCHEMA)?)
}

/// An in-memory database, for tests.
pub(super) fn open_in_memory() -> Result<Connection> {
    Ok(sqlite::open_in_memory(&SCHEMA)?)
}
