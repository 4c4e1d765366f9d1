//! The PostgreSQL backend: connecting (the synchronous `postgres` client, built
//! on tokio-postgres with a runtime of its own, so it is called — like SQLite —
//! from blocking threads, never on the async runtime), its migrations
//! ([`schema`]), and the store's SQL surface ([`Conn`]) on it.
//!
//! Writing transactions first take a transaction-scoped advisory lock
//! ([`WRITE_LOCK`]): PostgreSQL then serialises the store's writers the way
//! SQLite's write lock does, so `MAX + 1` ids, the staleness check of an edit
//! and the queue's claim stay right with several processes on one database.

use std::error::Error as StdError;

use bytes::{BufMut, BytesMut};
use postgres::types::{FromSql, IsNull, ToSql, Type};
use postgres::{GenericClient, NoTls};

mod schema;

use super::sql::{dollar_placeholders, Conn, Row, Value};
use super::url::PgUrl;
use super::{Error, Result};

/// The advisory lock key every writing transaction holds ("scan2twi").
pub(super) const WRITE_LOCK: i64 = 0x7363_616e_3274_7769;

type BoxError = Box<dyn StdError + Sync + Send>;

pub(super) fn pg_err(location: &str, source: postgres::Error) -> Error {
    Error::Postgres {
        location: location.to_string(),
        source,
    }
}

/// A connected, migrated client; it connects again when the server closed
/// the connection (a restart, an idle timeout), so one lost connection does
/// not fail every later call.
pub(super) struct PgClient {
    /// `None` only while it is being dropped.
    client: Option<postgres::Client>,
    url: PgUrl,
}

/// Connects and brings the schema up to date.
pub(super) fn connect(url: &PgUrl) -> Result<PgClient> {
    let mut client = url
        .config
        .connect(NoTls)
        .map_err(|e| pg_err(url.shown(), e))?;
    schema::migrate(&mut client, url.shown())?;
    Ok(PgClient {
        client: Some(client),
        url: url.clone(),
    })
}

impl Drop for PgClient {
    /// The client closes its connection by blocking on its own runtime, which
    /// tokio refuses inside async code (the daemon drops its store there):
    /// so it is closed on a thread of its own.
    fn drop(&mut self) {
        if let Some(client) = self.client.take() {
            let _ = std::thread::spawn(move || drop(client)).join();
        }
    }
}

impl PgClient {
    fn client(&mut self, location: &str) -> Result<&mut postgres::Client> {
        if self.client.as_ref().is_some_and(|c| c.is_closed()) {
            tracing::warn!(
                store = location,
                "the database closed the connection: connecting again"
            );
            let client = self
                .url
                .config
                .connect(NoTls)
                .map_err(|e| pg_err(location, e))?;
            self.client = Some(client);
        }
        self.client.as_mut().ok_or_else(|| Error::Config {
            location: location.to_string(),
            detail: "the connection is closed".into(),
        })
    }

    /// `f` with each statement committed on its own.
    pub(super) fn autocommit<T>(
        &mut self,
        location: &str,
        f: impl FnOnce(&mut dyn Conn) -> Result<T>,
    ) -> Result<T> {
        let client = self.client(location)?;
        f(&mut PgConn { client, location })
    }

    /// `f` in one transaction holding [`WRITE_LOCK`]; rolled back unless it returns `Ok`.
    pub(super) fn write<T>(
        &mut self,
        location: &str,
        f: impl FnOnce(&mut dyn Conn) -> Result<T>,
    ) -> Result<T> {
        let e = |source| pg_err(location, source);
        let mut tx = self.client(location)?.transaction().map_err(e)?;
        tx.execute("SELECT pg_advisory_xact_lock($1)", &[&WRITE_LOCK])
            .map_err(e)?;
        let out = f(&mut PgConn {
            client: &mut tx,
            location,
        })?;
        tx.commit().map_err(e)?;
        Ok(out)
    }
}

/// A client or a transaction as the store's [`Conn`].
struct PgConn<'a, C: GenericClient> {
    client: &'a mut C,
    location: &'a str,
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

    fn skip_locked(&self) -> &'static str {
        " FOR UPDATE SKIP LOCKED"
    }
}

/// The one version byte of PostgreSQL's binary `jsonb` format.
const JSONB_VERSION: u8 = 1;

impl ToSql for Value {
    fn to_sql(&self, ty: &Type, out: &mut BytesMut) -> std::result::Result<IsNull, BoxError> {
        match self {
            Value::Null => Ok(IsNull::Yes),
            Value::Int(v) => match *ty {
                Type::INT8 => v.to_sql(ty, out),
                Type::INT4 => i32::try_from(*v)?.to_sql(ty, out),
                Type::INT2 => i16::try_from(*v)?.to_sql(ty, out),
                _ => Err(format!("an integer cannot be written as {ty}").into()),
            },
            Value::Json(text) if *ty == Type::JSONB => {
                out.put_u8(JSONB_VERSION);
                out.put_slice(text.as_bytes());
                Ok(IsNull::No)
            }
            Value::Text(text) | Value::Json(text)
                if *ty == Type::JSON || <&str as ToSql>::accepts(ty) =>
            {
                out.put_slice(text.as_bytes());
                Ok(IsNull::No)
            }
            Value::Text(_) | Value::Json(_) => {
                Err(format!("text cannot be written as {ty}").into())
            }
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
            Type::JSONB => match raw.split_first() {
                Some((&JSONB_VERSION, text)) => Value::Json(std::str::from_utf8(text)?.into()),
                _ => return Err("jsonb of an unknown version".into()),
            },
            Type::JSON => Value::Json(std::str::from_utf8(raw)?.into()),
            _ if <&str as FromSql>::accepts(ty) => Value::Text(<&str>::from_sql(ty, raw)?.into()),
            _ => return Err(format!("a {ty} column is not one the store reads").into()),
        })
    }

    fn from_sql_null(_: &Type) -> std::result::Result<Value, BoxError> {
        Ok(Value::Null)
    }

    fn accepts(_: &Type) -> bool {
        true
    }
}
