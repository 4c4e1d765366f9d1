//! SQLite: opening a database file the way the twin's store and the model
//! library both need it — a busy timeout and write-ahead logging, set so that
//! several openers of one new file at once (the daemon's tasks, a CLI run
//! beside the daemon) all succeed — then the caller's PRAGMAs and its
//! migrations ([`SqliteSchema`], run by [`migrate`]); writing transactions
//! ([`write`]) and the SQL surface ([`SqliteConn`]) on rusqlite.

use std::path::Path;
use std::time::{Duration, Instant};

use rusqlite::types::{Assign, ValueRef};
use rusqlite::{Connection, ErrorCode, TransactionBehavior};

mod migrate;

pub use migrate::migrate;

use crate::{Conn, Error, Result, Row, Value};

/// How long an opener waits for another connection's lock.
pub const BUSY_TIMEOUT: Duration = Duration::from_secs(5);

/// What one database asks of its SQLite file beyond sharing.
#[derive(Debug)]
pub struct SqliteSchema {
    /// PRAGMAs set on every connection (foreign keys, synchronous).
    pub pragmas: &'static str,
    /// Each step brings `user_version` from its index to its index + 1.
    /// Steps are never edited, only added to: databases hold them.
    pub migrations: &'static [&'static str],
    /// The message logged (with the `version`) after each step, if any.
    pub migrated_log: Option<&'static str>,
}

/// Sets the busy timeout, then switches the file to WAL.
///
/// Switching the journal mode needs the file to itself and SQLite does not
/// wait for that (no busy handler runs), so a busy answer is retried here
/// until [`BUSY_TIMEOUT`].
pub fn open_for_sharing(conn: &Connection) -> rusqlite::Result<()> {
    conn.busy_timeout(BUSY_TIMEOUT)?;
    let start = Instant::now();
    loop {
        // The answer is the mode in effect ("memory" for in-memory databases).
        match conn.pragma_update_and_check(None, "journal_mode", "WAL", |r| r.get::<_, String>(0)) {
            Ok(_) => return Ok(()),
            Err(rusqlite::Error::SqliteFailure(f, _))
                if f.code == ErrorCode::DatabaseBusy && start.elapsed() < BUSY_TIMEOUT =>
            {
                std::thread::sleep(Duration::from_millis(5));
            }
            Err(e) => return Err(e),
        }
    }
}

/// Opens (creating it and its folder if needed) and migrates the file.
pub fn open(path: &Path, schema: &SqliteSchema) -> Result<Connection> {
    let location = path.display().to_string();
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| Error::CreateDir {
            location: location.clone(),
            dir: dir.to_path_buf(),
            source,
        })?;
    }
    let conn = Connection::open(path).map_err(|e| err(&location, e))?;
    prepare(conn, &location, schema)
}

/// An in-memory database (tests, one-shot runs).
pub fn open_in_memory(schema: &SqliteSchema) -> Result<Connection> {
    let conn = Connection::open_in_memory().map_err(|e| err(":memory:", e))?;
    prepare(conn, ":memory:", schema)
}

fn prepare(mut conn: Connection, location: &str, schema: &SqliteSchema) -> Result<Connection> {
    open_for_sharing(&conn).map_err(|e| err(location, e))?;
    conn.execute_batch(schema.pragmas)
        .map_err(|e| err(location, e))?;
    migrate(&mut conn, location, schema)?;
    Ok(conn)
}

/// A rusqlite error naming the file.
pub fn err(location: &str, source: rusqlite::Error) -> Error {
    Error::Sqlite {
        location: location.to_string(),
        source,
    }
}

/// `f` in one transaction that takes the write lock at its start (so a read
/// followed by a write never meets another writer in between).
pub fn write<T, E: From<Error>>(
    conn: &mut Connection,
    location: &str,
    f: impl FnOnce(&mut SqliteConn<'_>) -> std::result::Result<T, E>,
) -> std::result::Result<T, E> {
    let tx = conn
        .transaction_with_behavior(TransactionBehavior::Immediate)
        .map_err(|e| err(location, e))?;
    let out = f(&mut SqliteConn::new(&tx, location))?;
    tx.commit().map_err(|e| err(location, e))?;
    Ok(out)
}

/// A connection or a transaction (which derefs to one) as a [`Conn`].
pub struct SqliteConn<'a> {
    conn: &'a Connection,
    location: &'a str,
}

impl<'a> SqliteConn<'a> {
    pub fn new(conn: &'a Connection, location: &'a str) -> SqliteConn<'a> {
        SqliteConn { conn, location }
    }
}

impl rusqlite::ToSql for Value {
    fn to_sql(&self, a: Assign<'_>) -> rusqlite::Result<()> {
        let value = match self {
            Value::Null => ValueRef::Null,
            Value::Int(v) => ValueRef::Integer(*v),
            Value::Real(v) => ValueRef::Real(*v),
            Value::Text(v) | Value::Json(v) => ValueRef::Text(v.as_bytes()),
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
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCHEMA: SqliteSchema = SqliteSchema {
        pragmas: "PRAGMA foreign_keys = ON;",
        migrations: &["CREATE TABLE t (a INTEGER, b TEXT, c REAL, d BLOB);"],
        migrated_log: None,
    };

    #[test]
    fn values_go_in_and_come_back_as_they_were() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("new/folder/db.sqlite");
        let mut conn = open(&path, &SCHEMA).unwrap();
        let rows = write(&mut conn, "db", |c| -> Result<Vec<Row>> {
            let row = crate::args![7i64, "x", 0.5, vec![1u8, 2]];
            c.execute("INSERT INTO t (a, b, c, d) VALUES (?1, ?2, ?3, ?4)", row)?;
            c.query("SELECT a, b, c, d FROM t", &[])
        })
        .unwrap();
        let want = vec![
            Value::Int(7),
            Value::Text("x".into()),
            Value::Real(0.5),
            Value::Blob(vec![1, 2]),
        ];
        assert_eq!(rows, vec![Row(want)]);
        drop(conn);
        // Opened again: up to date, no step runs twice.
        open(&path, &SCHEMA).unwrap();
    }
}
