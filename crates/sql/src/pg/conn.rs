//! [`PgConn`]: a PostgreSQL client or transaction as a [`Conn`], and how a
//! [`Value`] is written to and read from PostgreSQL's types (`BIGINT` and the
//! smaller integers, `BOOLEAN` read as 0/1, `DOUBLE PRECISION`, text,
//! `json`/`jsonb`, `BYTEA`).

use std::error::Error as StdError;

use bytes::{BufMut, BytesMut};
use postgres::types::{FromSql, IsNull, ToSql, Type};
use postgres::GenericClient;

use super::pg_err;
use crate::{dollar_placeholders, Conn, Result, Row, Value};

type BoxError = Box<dyn StdError + Sync + Send>;

/// A client or a transaction as a [`Conn`].
pub struct PgConn<'a, C: GenericClient> {
    client: &'a mut C,
    location: &'a str,
}

impl<'a, C: GenericClient> PgConn<'a, C> {
    pub fn new(client: &'a mut C, location: &'a str) -> Self {
        PgConn { client, location }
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
                Type::FLOAT8 => (*v as f64).to_sql(ty, out),
                _ => Err(format!("an integer cannot be written as {ty}").into()),
            },
            Value::Real(v) => match *ty {
                Type::FLOAT8 => v.to_sql(ty, out),
                Type::FLOAT4 => (*v as f32).to_sql(ty, out),
                _ => Err(format!("a number cannot be written as {ty}").into()),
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
            Type::JSONB => match raw.split_first() {
                Some((&JSONB_VERSION, text)) => Value::Json(std::str::from_utf8(text)?.into()),
                _ => return Err("jsonb of an unknown version".into()),
            },
            Type::JSON => Value::Json(std::str::from_utf8(raw)?.into()),
            _ if <&str as FromSql>::accepts(ty) => Value::Text(<&str>::from_sql(ty, raw)?.into()),
            _ => return Err(format!("a {ty} column is not one scan2twin reads").into()),
        })
    }

    fn from_sql_null(_: &Type) -> std::result::Result<Value, BoxError> {
        Ok(Value::Null)
    }

    fn accepts(_: &Type) -> bool {
        true
    }
}
