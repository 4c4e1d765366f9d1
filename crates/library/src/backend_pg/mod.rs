//! The PostgreSQL backend, for a fleet: one catalogue every worker shares.
//! Connecting (the synchronous `postgres` client — called, like SQLite, from
//! blocking threads, never on the async runtime), its migrations
//! ([`schema`]), the catalogue's SQL surface ([`Conn`]) on it, and its large
//! blobs as files of the shared folder ([`blobs`]).
//!
//! The catalogue's tables live in a schema of their own, `scan2twin_library`
//! (the connection's `search_path`), so the library may share one database
//! with the twin's store without a name of one meeting a name of the other.
//! Writing transactions first take a transaction-scoped advisory lock
//! ([`WRITE_LOCK`]), so writers are serialised the way SQLite's write lock
//! serialises them: a free name stays free until it is taken, and a blob file
//! is never removed while another writer is adding a row that names it.

use std::error::Error as StdError;
use std::path::PathBuf;

use postgres::types::{FromSql, IsNull, ToSql, Type};
use postgres::{GenericClient, NoTls};

pub(crate) mod blobs;
mod schema;

use crate::error::{Error, Result};
use crate::location::PgLibrary;
use crate::sql::{dollar_placeholders, Conn, Row, Value};
use blobs::Blobs;

/// The advisory lock key every writing transaction holds ("s2tlibra"); not
/// the store's, so the store's writers and the library's do not wait on each other.
pub(crate) const WRITE_LOCK: i64 = 0x7332_746c_6962_7261;

/// The schema (namespace) holding the catalogue's tables.
pub(crate) const NAMESPACE: &str = "scan2twin_library";

type BoxError = Box<dyn StdError + Sync + Send>;

pub(crate) fn pg_err(location: &str, source: postgres::Error) -> Error {
    Error::Postgres {
        db: PathBuf::from(location),
        source,
    }
}

/// A connected, migrated client; it connects again when the server closed
/// the connection, so one lost connection does not fail every later call.
pub(crate) struct PgClient {
    /// `None` only while it is being dropped.
    client: Option<postgres::Client>,
    url: PgLibrary,
    blobs: Blobs,
}

/// Connects (into [`NAMESPACE`]) and brings the schema up to date.
/// The shared folder must exist first: a missing one is most often a share
/// that is not mounted, and blobs written to a folder of this machine's own
/// would be missing on every other worker.
pub(crate) fn connect(url: &PgLibrary) -> Result<PgClient> {
    if !url.files().is_dir() {
        return Err(Error::Config {
            location: url.shown().to_string(),
            detail: format!(
                "the shared folder `[library] files` {} does not exist or is not a folder: mount it (every worker mounts the same folder) or create it",
                url.files().display()
            ),
        });
    }
    let mut client = connect_client(url)?;
    schema::migrate(&mut client, url.shown())?;
    Ok(PgClient {
        client: Some(client),
        blobs: Blobs::new(url.files().to_path_buf()),
        url: url.clone(),
    })
}

fn connect_client(url: &PgLibrary) -> Result<postgres::Client> {
    let e = |source| pg_err(url.shown(), source);
    let mut client = url.config.connect(NoTls).map_err(e)?;
    client
        .batch_execute(&format!(
            "CREATE SCHEMA IF NOT EXISTS {NAMESPACE}; SET search_path TO {NAMESPACE}"
        ))
        .map_err(e)?;
    Ok(client)
}

impl Drop for PgClient {
    /// The client closes its connection by blocking on its own runtime, which
    /// tokio refuses inside async code: so it is closed on a thread of its own.
    fn drop(&mut self) {
        if let Some(client) = self.client.take() {
            let _ = std::thread::spawn(move || drop(client)).join();
        }
    }
}

impl PgClient {
    fn client(&mut self) -> Result<&mut postgres::Client> {
        if self.client.as_ref().is_some_and(|c| c.is_closed()) {
            tracing::warn!(
                library = self.url.shown(),
                "the database closed the connection: connecting again"
            );
            self.client = Some(connect_client(&self.url)?);
        }
        let location = self.url.shown().to_string();
        self.client.as_mut().ok_or_else(|| Error::Config {
            location,
            detail: "the connection is closed".into(),
        })
    }

    /// `f` with each statement committed on its own (reads).
    pub(crate) fn autocommit<T>(
        &mut self,
        f: impl FnOnce(&mut dyn Conn) -> Result<T>,
    ) -> Result<T> {
        let location = self.url.shown().to_string();
        let blobs = self.blobs.clone();
        let client = self.client()?;
        let mut conn = PgConn::new(client, &location, &blobs);
        let out = f(&mut conn)?;
        let released = std::mem::take(&mut conn.released);
        self.collect(released)?;
        Ok(out)
    }

    /// `f` in one transaction holding [`WRITE_LOCK`]; rolled back unless it
    /// returns `Ok`. Blob files its deleted rows named and no row names any
    /// more are removed after it committed.
    pub(crate) fn write<T>(&mut self, f: impl FnOnce(&mut dyn Conn) -> Result<T>) -> Result<T> {
        let location = self.url.shown().to_string();
        let blobs = self.blobs.clone();
        let (out, released) = locked(self.client()?, &location, |tx| {
            let mut conn = PgConn::new(tx, &location, &blobs);
            let out = f(&mut conn)?;
            Ok((out, std::mem::take(&mut conn.released)))
        })?;
        self.collect(released)?;
        Ok(out)
    }

    /// Removes the blob files among `released` that no row names, each
    /// checked and removed under the write lock (so a writer adding a row
    /// that names the same content either came first, and the file stays, or
    /// comes after, and writes it again).
    fn collect(&mut self, released: Vec<Value>) -> Result<()> {
        if released.is_empty() {
            return Ok(());
        }
        let location = self.url.shown().to_string();
        let blobs = self.blobs.clone();
        locked(self.client()?, &location, |tx| {
            let mut conn = PgConn::new(tx, &location, &blobs);
            blobs.remove_unnamed(&mut conn, &released)
        })
    }
}

/// `f` in one transaction holding [`WRITE_LOCK`].
fn locked<T>(
    client: &mut postgres::Client,
    location: &str,
    f: impl FnOnce(&mut postgres::Transaction<'_>) -> Result<T>,
) -> Result<T> {
    let e = |source| pg_err(location, source);
    let mut tx = client.transaction().map_err(e)?;
    tx.execute("SELECT pg_advisory_xact_lock($1)", &[&WRITE_LOCK])
        .map_err(e)?;
    let out = f(&mut tx)?;
    tx.commit().map_err(e)?;
    Ok(out)
}

/// A client or a transaction as the catalogue's [`Conn`].
pub(crate) struct PgConn<'a, C: GenericClient> {
    client: &'a mut C,
    location: &'a str,
    blobs: &'a Blobs,
    released: Vec<Value>,
}

impl<'a, C: GenericClient> PgConn<'a, C> {
    fn new(client: &'a mut C, location: &'a str, blobs: &'a Blobs) -> Self {
        PgConn {
            client,
            location,
            blobs,
            released: Vec::new(),
        }
    }
}

impl<C: GenericClient> Conn for PgConn<'_, C> {
    fn execute(&mut self, sql: &str, args: &[Value]) -> Result<u64> {
        let params: Vec<&(dyn ToSql + Sync)> = args.iter().map(|a| a as _).collect();
        self.client
            .execute(dollar_placeholders(sql).as_str(), &params)
            .map_err(|e| pg_err(self.location, e))
    }

    fn query(&mut self, sql: &str, args: &[Value]) -> Result<Vec<Row>> {
        let params: Vec<&(dyn ToSql + Sync)> = args.iter().map(|a| a as _).collect();
        let e = |source| pg_err(self.location, source);
        let rows = self
            .client
            .query(dollar_placeholders(sql).as_str(), &params)
            .map_err(e)?;
        rows.iter()
            .map(|row| {
                (0..row.len())
                    .map(|i| row.try_get::<_, Value>(i))
                    .collect::<std::result::Result<Vec<Value>, _>>()
                    .map(Row)
                    .map_err(e)
            })
            .collect()
    }

    fn location(&self) -> &str {
        self.location
    }

    fn put_blob(&mut self, data: &[u8]) -> Result<Value> {
        self.blobs.put(data).map(Value::Text)
    }

    fn get_blob(&mut self, stored: &Value) -> Result<Vec<u8>> {
        match stored {
            Value::Text(key) => self.blobs.get(key),
            other => Err((self as &mut dyn Conn).damaged(format!(
                "{other:?} is not a reference to a file of the shared folder"
            ))),
        }
    }

    fn release_blobs(&mut self, stored: Vec<Value>) {
        self.released.extend(stored);
    }
}

impl ToSql for Value {
    fn to_sql(
        &self,
        ty: &Type,
        out: &mut bytes::BytesMut,
    ) -> std::result::Result<IsNull, BoxError> {
        match self {
            Value::Null => Ok(IsNull::Yes),
            Value::Int(v) => match *ty {
                Type::INT8 => v.to_sql(ty, out),
                Type::INT4 => i32::try_from(*v)?.to_sql(ty, out),
                Type::INT2 => i16::try_from(*v)?.to_sql(ty, out),
                Type::FLOAT8 => (*v as f64).to_sql(ty, out),
                _ => Err(format!("an integer cannot be written as {ty}").into()),
            },
            Value::Real(v) => match *ty {
                Type::FLOAT8 => v.to_sql(ty, out),
                Type::FLOAT4 => (*v as f32).to_sql(ty, out),
                _ => Err(format!("a number cannot be written as {ty}").into()),
            },
            Value::Text(text) if <&str as ToSql>::accepts(ty) => text.as_str().to_sql(ty, out),
            Value::Text(_) => Err(format!("text cannot be written as {ty}").into()),
            Value::Blob(b) if *ty == Type::BYTEA => b.as_slice().to_sql(ty, out),
            Value::Blob(_) => Err(format!("bytes cannot be written as {ty}").into()),
        }
    }

    fn accepts(_: &Type) -> bool {
        true
    }

    postgres::types::to_sql_checked!();
}

impl<'a> FromSql<'a> for Value {
    fn from_sql(ty: &Type, raw: &'a [u8]) -> std::result::Result<Value, BoxError> {
        Ok(match *ty {
            Type::INT8 => Value::Int(i64::from_sql(ty, raw)?),
            Type::INT4 => Value::Int(i32::from_sql(ty, raw)?.into()),
            Type::INT2 => Value::Int(i16::from_sql(ty, raw)?.into()),
            Type::BOOL => Value::Int(bool::from_sql(ty, raw)?.into()),
            Type::FLOAT8 => Value::Real(f64::from_sql(ty, raw)?),
            Type::FLOAT4 => Value::Real(f32::from_sql(ty, raw)?.into()),
            Type::BYTEA => Value::Blob(raw.to_vec()),
            _ if <&str as FromSql>::accepts(ty) => Value::Text(<&str>::from_sql(ty, raw)?.into()),
            _ => return Err(format!("a {ty} column is not one the library reads").into()),
        })
    }

    fn from_sql_null(_: &Type) -> std::result::Result<Value, BoxError> {
        Ok(Value::Null)
    }

    fn accepts(_: &Type) -> bool {
        true
    }
}
