//! PostgreSQL: a connected, migrated client ([`PgClient`]; the synchronous
//! `postgres` client, built on tokio-postgres with a runtime of its own, so it
//! is called — like SQLite — from blocking threads, never on the async
//! runtime), what a database asks of it ([`PgSchema`]), its migrations
//! ([`migrate`]) and the SQL surface on it ([`PgConn`]).
//!
//! Writing transactions first take a transaction-scoped advisory lock (the
//! schema's `write_lock`): PostgreSQL then serialises one database's writers
//! the way SQLite's write lock does, so `MAX + 1` ids and check-then-write
//! steps stay right with several processes on one database.

use postgres::NoTls;

mod conn;
mod migrate;

pub use conn::PgConn;
pub use migrate::migrate;

use crate::{Conn, Error, PgUrl, Result};

/// What one database asks of its PostgreSQL connections.
#[derive(Debug)]
pub struct PgSchema {
    /// A schema (namespace) of its own for its tables, made at connect and
    /// put first on the connection's `search_path`; `None`: the default one.
    pub namespace: Option<&'static str>,
    /// The table whose one row is the schema's version.
    pub version_table: &'static str,
    /// The advisory lock key every writing transaction (and migration) holds.
    pub write_lock: i64,
    /// Each step brings the version from its index to its index + 1. Steps are
    /// never edited, only added to: databases hold them.
    pub migrations: &'static [&'static str],
    /// The message logged (with the `version`) after migrating, if any.
    pub migrated_log: Option<&'static str>,
}

/// A PostgreSQL error naming the database.
pub fn pg_err(location: &str, source: postgres::Error) -> Error {
    Error::Postgres {
        location: location.to_string(),
        source,
    }
}

/// A connected, migrated client; it connects again when the server closed
/// the connection (a restart, an idle timeout), so one lost connection does
/// not fail every later call.
pub struct PgClient {
    /// `None` only while it is being dropped.
    client: Option<postgres::Client>,
    url: PgUrl,
    schema: &'static PgSchema,
}

/// Connects and brings the schema up to date.
pub fn connect(url: &PgUrl, schema: &'static PgSchema) -> Result<PgClient> {
    let mut client = connect_client(url, schema)?;
    migrate(&mut client, url.shown(), schema)?;
    Ok(PgClient {
        client: Some(client),
        url: url.clone(),
        schema,
    })
}

/// A new connection, in the schema's namespace if it has one.
fn connect_client(url: &PgUrl, schema: &PgSchema) -> Result<postgres::Client> {
    let e = |source| pg_err(url.shown(), source);
    let mut client = url.config().connect(NoTls).map_err(e)?;
    if let Some(namespace) = schema.namespace {
        client
            .batch_execute(&format!(
                "CREATE SCHEMA IF NOT EXISTS {namespace}; SET search_path TO {namespace}"
            ))
            .map_err(e)?;
    }
    Ok(client)
}

impl Drop for PgClient {
    /// The client closes its connection by blocking on its own runtime, which
    /// tokio refuses inside async code (the daemon drops its handles there):
    /// so it is closed on a thread of its own.
    fn drop(&mut self) {
        if let Some(client) = self.client.take() {
            let _ = std::thread::spawn(move || drop(client)).join();
        }
    }
}

impl PgClient {
    /// The URL with its password masked.
    pub fn location(&self) -> &str {
        self.url.shown()
    }

    /// The connection (made again if the server closed it) and the location.
    fn parts(&mut self) -> Result<(&mut postgres::Client, &str)> {
        if self.client.as_ref().is_some_and(|c| c.is_closed()) {
            tracing::warn!(
                database = self.url.shown(),
                "the database closed the connection: connecting again"
            );
            self.client = Some(connect_client(&self.url, self.schema)?);
        }
        let location = self.url.shown();
        let client = self.client.as_mut().ok_or_else(|| Error::Config {
            location: location.to_string(),
            detail: "the connection is closed".into(),
        })?;
        Ok((client, location))
    }

    /// `f` on the client itself, each statement committed on its own.
    pub fn on_client<T, E: From<Error>>(
        &mut self,
        f: impl FnOnce(&mut postgres::Client, &str) -> std::result::Result<T, E>,
    ) -> std::result::Result<T, E> {
        let (client, location) = self.parts()?;
        f(client, location)
    }

    /// `f` in one transaction holding the write lock; rolled back unless it
    /// returns `Ok`.
    pub fn locked<T, E: From<Error>>(
        &mut self,
        f: impl FnOnce(&mut postgres::Transaction<'_>, &str) -> std::result::Result<T, E>,
    ) -> std::result::Result<T, E> {
        let lock = self.schema.write_lock;
        let (client, location) = self.parts()?;
        let e = |source| pg_err(location, source);
        let mut tx = client.transaction().map_err(e)?;
        tx.execute("SELECT pg_advisory_xact_lock($1)", &[&lock])
            .map_err(e)?;
        let out = f(&mut tx, location)?;
        tx.commit().map_err(e)?;
        Ok(out)
    }

    /// `f` with each statement committed on its own.
    pub fn autocommit<T, E: From<Error>>(
        &mut self,
        f: impl FnOnce(&mut dyn Conn) -> std::result::Result<T, E>,
    ) -> std::result::Result<T, E> {
        self.on_client(|client, location| f(&mut PgConn::new(client, location)))
    }

    /// `f` in one writing transaction ([`PgClient::locked`]).
    pub fn write<T, E: From<Error>>(
        &mut self,
        f: impl FnOnce(&mut dyn Conn) -> std::result::Result<T, E>,
    ) -> std::result::Result<T, E> {
        self.locked(|tx, location| f(&mut PgConn::new(tx, location)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::TestDatabase;
    use crate::{args, DbKind, Row, Value};

    const KIND: DbKind = DbKind {
        section: "sql-test",
        password_var: "UNUSED",
        application_name: "scan2twin-sql-test",
    };

    static SCHEMA: PgSchema = PgSchema {
        namespace: Some("s2t_sql_test"),
        version_table: "sql_test_schema",
        write_lock: 0x7332_7473_716c_7465,
        migrations: &[
            "CREATE TABLE t (i BIGINT, r DOUBLE PRECISION, s TEXT, j JSONB, b BYTEA, f BOOLEAN)",
            "ALTER TABLE t ADD COLUMN n INTEGER",
        ],
        migrated_log: None,
    };

    #[test]
    fn values_round_trip_and_a_newer_schema_is_refused() {
        let Some(db) = TestDatabase::create("pg::tests::postgres", &KIND, "s2t_sql_test").unwrap()
        else {
            return;
        };
        let mut client = connect(db.url(), &SCHEMA).unwrap();
        let rows = client
            .write(|c| -> Result<Vec<Row>> {
                let json = Value::Json(r#"{"a":1}"#.into());
                let sql =
                    "INSERT INTO t (i, r, s, j, b, f, n) VALUES (?1, ?2, ?3, ?4, ?5, TRUE, ?6)";
                c.execute(
                    sql,
                    &[
                        7i64.into(),
                        0.5.into(),
                        "x".into(),
                        json,
                        vec![1u8, 2].into(),
                        3i64.into(),
                    ],
                )?;
                c.query("SELECT i, r, s, j, b, f, n FROM t WHERE s = ?1", args!["x"])
            })
            .unwrap();
        let want = vec![
            Value::Int(7),
            Value::Real(0.5),
            Value::Text("x".into()),
            Value::Json(r#"{"a": 1}"#.into()),
            Value::Blob(vec![1, 2]),
            Value::Int(1),
            Value::Int(3),
        ];
        assert_eq!(rows, vec![Row(want)]);
        // Connecting again finds the schema up to date, in its namespace.
        let mut again = connect(db.url(), &SCHEMA).unwrap();
        let n = again.autocommit(|c| c.query_one("SELECT COUNT(*) FROM t", &[])?.int(0));
        assert_eq!(n.unwrap(), 1);
        again
            .write(|c| c.execute("UPDATE sql_test_schema SET version = 9", &[]))
            .unwrap();
        let err = connect(db.url(), &SCHEMA).err().unwrap().to_string();
        assert!(
            err.contains("schema version 9") && err.contains("(2)"),
            "{err}"
        );
    }
}
