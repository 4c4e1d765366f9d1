//! The SQLite backend: opening `twin.sqlite` for sharing (WAL, busy timeout,
//! full sync, foreign keys), its migrations ([`schema`]), and the
//! store's SQL surface ([`Conn`]) on rusqlite.

use std::path::Path;

use rusqlite::types::{Assign, ValueRef};
use rusqlite::{Connection, TransactionBehavior};

mod schema;

use super::sql::{Conn, Row, Value};
use super::{Error, Result};

/// Opens (creating it and its folder if needed) and migrates the file.
pub(super) fn open(path: &Path) -> Result<Connection> {
    let location = path.display().to_string();
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::Config {
            location: location.clone(),
            detail: format!("cannot create its folder {}: {e}", dir.display()),
        })?;
    }
    let conn = Connection::open(path).map_err(|e| err(&location, e))?;
    prepare(conn, &location)
}

/// An in-memory database, for tests.
pub(super) fn open_in_memory() -> Result<Connection> {
    let conn = Connection::open_in_memory().map_err(|e| err(":memory:", e))?;
    prepare(conn, ":memory:")
}

fn prepare(mut conn: Connection, location: &str) -> Result<Connection> {
    scan2twin_sqlite::open_for_sharing(&conn).map_err(|e| err(location, e))?;
    conn.execute_batch("PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON;")
        .map_err(|e| err(location, e))?;
    schema::migrate(&mut conn, location)?;
    Ok(conn)
}

pub(super) fn err(location: &str, source: rusqlite::Error) -> Error {
    Error::Sqlite {
        location: location.to_string(),
        source,
    }
}

/// `f` in one transaction that takes the write lock at its start (so a read
/// followed by a write never meets another writer in between).
pub(super) fn write<T>(
    conn: &mut Connection,
    location: &str,
    f: impl FnOnce(&mut dyn Conn) -> Result<T>,
) -> Result<T> {
    let tx = conn
        .transaction_with_behavior(TransactionBehavior::Immediate)
        .map_err(|e| err(location, e))?;
    let out = f(&mut SqliteConn::new(&tx, location))?;
    tx.commit().map_err(|e| err(location, e))?;
    Ok(out)
}

/// A connection or a transaction (which derefs to one) as the store's [`Conn`].
pub(super) struct SqliteConn<'a> {
    conn: &'a Connection,
    location: &'a str,
}

impl<'a> SqliteConn<'a> {
    pub(super) fn new(conn: &'a Connection, location: &'a str) -> SqliteConn<'a> {
        SqliteConn { conn, location }
    }
}

impl rusqlite::ToSql for Value {
    fn to_sql(&self, a: Assign<'_>) -> rusqlite::Result<()> {
        let value = match self {
            Value::Null => ValueRef::Null,
            Value::Int(v) => ValueRef::Integer(*v),
            Value::Text(v) | Value::Json(v) => ValueRef::Text(v.as_bytes()),
        };
        value.to_sql(a)
    }
}

fn value_of(v: ValueRef<'_>) -> rusqlite::Result<Value> {
    Ok(match v {
        ValueRef::Null => Value::Null,
        ValueRef::Integer(i) => Value::Int(i),
        ValueRef::Text(t) => Value::Text(
            std::str::from_utf8(t)
                .map_err(|e| rusqlite::Error::Utf8Error(0, e))?
                .to_string(),
        ),
        other => {
            return Err(rusqlite::Error::InvalidColumnType(
                0,
                "the store keeps integers and text only".into(),
                other.data_type(),
            ))
        }
    })
}

impl Conn for SqliteConn<'_> {
    fn execute(&mut self, sql: &str, args: &[Value]) -> Result<u64> {
        let mut stmt = self
            .conn
            .prepare_cached(sql)
            .map_err(|e| err(self.location, e))?;
        let n = stmt
            .execute(rusqlite::params_from_iter(args))
            .map_err(|e| err(self.location, e))?;
        Ok(n as u64)
    }

    fn query(&mut self, sql: &str, args: &[Value]) -> Result<Vec<Row>> {
        let e = |source| err(self.location, source);
        let mut stmt = self.conn.prepare_cached(sql).map_err(e)?;
        let width = stmt.column_count();
        let mut rows = stmt.query(rusqlite::params_from_iter(args)).map_err(e)?;
        let mut out = Vec::new();
        while let Some(row) = rows.next().map_err(e)? {
            let values = (0..width)
                .map(|i| row.get_ref(i).and_then(value_of))
                .collect::<rusqlite::Result<Vec<Value>>>()
                .map_err(e)?;
            out.push(Row(values));
        }
        Ok(out)
    }

    fn location(&self) -> &str {
        self.location
    }
}
