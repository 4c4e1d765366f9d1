//! The SQLite backend, the default (`<data_dir>/library.sqlite`): opening the
//! catalogue file for sharing (WAL, busy timeout, foreign keys), its
//! migrations ([`crate::migrations`], `PRAGMA user_version`), and the
//! catalogue's SQL surface ([`Conn`]) on rusqlite. Large blobs (samples,
//! preparations) are `BLOB` columns of the file, as they always were.

use std::path::Path;

use rusqlite::types::{Assign, ValueRef};
use rusqlite::{Connection, TransactionBehavior};

use crate::error::{Error, Result};
use crate::migrations::{self, MigrateError};
use crate::sql::{Conn, Row, Value};

/// Opens (creating it and its folder if needed) and migrates the file.
pub(crate) fn open(db: &Path) -> Result<Connection> {
    if let Some(dir) = db.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| Error::CreateDir {
            db: db.to_path_buf(),
            source,
        })?;
    }
    let conn = Connection::open(db).map_err(|e| err(&db.display().to_string(), e))?;
    prepare(conn, db)
}

/// A catalogue in memory only (tests, one-shot runs).
pub(crate) fn open_in_memory() -> Result<Connection> {
    let conn = Connection::open_in_memory().map_err(|e| err(":memory:", e))?;
    prepare(conn, Path::new(":memory:"))
}

fn prepare(mut conn: Connection, db: &Path) -> Result<Connection> {
    let location = db.display().to_string();
    scan2twin_sqlite::open_for_sharing(&conn).map_err(|e| err(&location, e))?;
    conn.pragma_update(None, "foreign_keys", true)
        .map_err(|e| err(&location, e))?;
    match migrations::migrate(&mut conn) {
        Ok(()) => Ok(conn),
        Err(MigrateError::Sql(source)) => Err(err(&location, source)),
        Err(MigrateError::TooNew { found }) => Err(Error::SchemaTooNew {
            db: db.to_path_buf(),
            found,
            supported: migrations::latest_version(),
        }),
    }
}

pub(crate) fn err(location: &str, source: rusqlite::Error) -> Error {
    Error::Database {
        db: location.into(),
        source,
    }
}

/// `f` in one transaction that takes the write lock at its start (so a read
/// followed by a write never meets another writer in between).
pub(crate) fn write<T>(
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

/// A connection or a transaction (which derefs to one) as the catalogue's [`Conn`].
pub(crate) struct SqliteConn<'a> {
    conn: &'a Connection,
    location: &'a str,
}

impl<'a> SqliteConn<'a> {
    pub(crate) fn new(conn: &'a Connection, location: &'a str) -> SqliteConn<'a> {
        SqliteConn { conn, location }
    }
}

impl rusqlite::ToSql for Value {
    fn to_sql(&self, a: Assign<'_>) -> rusqlite::Result<()> {
        let value = match self {
            Value::Null => ValueRef::Null,
            Value::Int(v) => ValueRef::Integer(*v),
            Value::Real(v) => ValueRef::Real(*v),
            Value::Text(v) => ValueRef::Text(v.as_bytes()),
            Value::Blob(v) => ValueRef::Blob(v),
        };
        value.to_sql(a)
    }
}

fn value_of(v: ValueRef<'_>) -> rusqlite::Result<Value> {
    Ok(match v {
        ValueRef::Null => Value::Null,
        ValueRef::Integer(i) => Value::Int(i),
        ValueRef::Real(r) => Value::Real(r),
        ValueRef::Text(t) => Value::Text(
            std::str::from_utf8(t)
                .map_err(|e| rusqlite::Error::Utf8Error(0, e))?
                .to_string(),
        ),
        ValueRef::Blob(b) => Value::Blob(b.to_vec()),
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

    fn put_blob(&mut self, data: &[u8]) -> Result<Value> {
        Ok(Value::Blob(data.to_vec()))
    }

    fn get_blob(&mut self, stored: &Value) -> Result<Vec<u8>> {
        match stored {
            Value::Blob(b) => Ok(b.clone()),
            other => Err((self as &mut dyn Conn).damaged(format!("{other:?} is not a blob"))),
        }
    }
}
