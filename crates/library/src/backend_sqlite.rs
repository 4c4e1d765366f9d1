//! The SQLite backend, the default (`<data_dir>/library.sqlite`): the
//! catalogue file opened for sharing (WAL, busy timeout) with foreign keys,
//! its migrations ([`crate::migrations`], `PRAGMA user_version`), and large
//! blobs (samples, preparations) as `BLOB` columns of the file, as they always
//! were. The opening, the runner and the SQL surface on rusqlite are
//! `scan2twin_sql::sqlite`'s.

use std::path::Path;

use rusqlite::Connection;
use scan2twin_sql::sqlite::{self, SqliteConn, SqliteSchema};
use scan2twin_sql::Conn as _;

use crate::error::Result;
use crate::migrations::MIGRATIONS;
use crate::sql::{Conn, Value};

/// What the catalogue asks of its file.
const SCHEMA: SqliteSchema = SqliteSchema {
    pragmas: "PRAGMA foreign_keys = ON;",
    migrations: MIGRATIONS,
    migrated_log: Some("model library schema migrated"),
};

/// Opens (creating it and its folder if needed) and migrates the file.
pub(crate) fn open(db: &Path) -> Result<Connection> {
    Ok(sqlite::open(db, &SCHEMA)?)
}

/// A catalogue in memory only (tests, one-shot runs).
pub(crate) fn open_in_memory() -> Result<Connection> {
    Ok(sqlite::open_in_memory(&SCHEMA)?)
}

/// `f` in one transaction that takes the write lock at its start.
pub(crate) fn write<T>(
    conn: &mut Connection,
    location: &str,
    f: impl FnOnce(&mut dyn Conn) -> Result<T>,
) -> Result<T> {
    sqlite::write(conn, location, |c| f(c))
}

/// Large blobs are the bytes themselves.
impl Conn for SqliteConn<'_> {
    fn put_blob(&mut self, data: &[u8]) -> Result<Value> {
        Ok(Value::Blob(data.to_vec()))
    }

    fn get_blob(&mut self, stored: &Value) -> Result<Vec<u8>> {
        match stored {
            Value::Blob(b) => Ok(b.clone()),
            other => Err(self.damaged(format!("{other:?} is not a blob")).into()),
        }
    }
}
