//! The little SQL surface the catalogue's logic is written against, once for
//! both databases — the same design as the twin's store (`scan2twin-store`'s
//! `sql.rs`): a statement with positional arguments (`?1`, `?2`, … — the
//! PostgreSQL backend turns them into `$1`, `$2`, …), run inside a
//! transaction or on a connection ([`Conn`]), answering rows of [`Value`]s.
//!
//! It is the library's own small copy rather than the store's moved into a
//! shared crate: the catalogue needs two kinds the store's surface does not
//! have (floating-point metrics, byte strings) and a third, the *large blob*
//! ([`Conn::put_blob`]), that the PostgreSQL backend keeps in the shared folder
//! instead of the database; and the store's rows answer the store's error
//! type. Unifying the two into a layer-0 crate is a follow-up (docs/library.md).
//!
//! The SQL itself is the common subset of SQLite and PostgreSQL
//! (`ON CONFLICT … DO UPDATE`, `RETURNING`, `COALESCE`).

use std::path::PathBuf;

use crate::error::{Error, Result};

/// One argument or column value.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Value {
    Null,
    Int(i64),
    Real(f64),
    Text(String),
    Blob(Vec<u8>),
}

impl From<i64> for Value {
    fn from(v: i64) -> Self {
        Value::Int(v)
    }
}

impl From<u32> for Value {
    fn from(v: u32) -> Self {
        Value::Int(v.into())
    }
}

impl From<u8> for Value {
    fn from(v: u8) -> Self {
        Value::Int(v.into())
    }
}

impl From<f64> for Value {
    fn from(v: f64) -> Self {
        Value::Real(v)
    }
}

impl From<&str> for Value {
    fn from(v: &str) -> Self {
        Value::Text(v.to_string())
    }
}

impl From<String> for Value {
    fn from(v: String) -> Self {
        Value::Text(v)
    }
}

impl From<&String> for Value {
    fn from(v: &String) -> Self {
        Value::Text(v.clone())
    }
}

impl From<Vec<u8>> for Value {
    fn from(v: Vec<u8>) -> Self {
        Value::Blob(v)
    }
}

impl<T: Into<Value>> From<Option<T>> for Value {
    fn from(v: Option<T>) -> Self {
        v.map_or(Value::Null, Into::into)
    }
}

/// The arguments of a statement, `args![a, b, …]` (each `Into<Value>`).
macro_rules! args {
    ($($v:expr),* $(,)?) => { &[$($crate::sql::Value::from($v)),*] as &[$crate::sql::Value] };
}
pub(crate) use args;

/// A row's values, read by column index.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Row(pub(crate) Vec<Value>);

impl Row {
    fn at(&self, i: usize) -> Result<&Value> {
        self.0.get(i).ok_or_else(|| self.wrong(i, "a column"))
    }

    fn wrong(&self, i: usize, want: &str) -> Error {
        Error::Damaged {
            db: PathBuf::new(),
            detail: format!("column {i} is {:?}, not {want}", self.0.get(i)),
        }
    }

    pub(crate) fn int(&self, i: usize) -> Result<i64> {
        self.opt_int(i)?.ok_or_else(|| self.wrong(i, "an integer"))
    }

    pub(crate) fn opt_int(&self, i: usize) -> Result<Option<i64>> {
        match self.at(i)? {
            Value::Null => Ok(None),
            Value::Int(v) => Ok(Some(*v)),
            _ => Err(self.wrong(i, "an integer")),
        }
    }

    pub(crate) fn real(&self, i: usize) -> Result<f64> {
        self.opt_real(i)?.ok_or_else(|| self.wrong(i, "a number"))
    }

    /// A number; SQLite answers an integer for a `REAL` column holding a whole value.
    pub(crate) fn opt_real(&self, i: usize) -> Result<Option<f64>> {
        match self.at(i)? {
            Value::Null => Ok(None),
            Value::Real(v) => Ok(Some(*v)),
            Value::Int(v) => Ok(Some(*v as f64)),
            _ => Err(self.wrong(i, "a number")),
        }
    }

    pub(crate) fn text(&self, i: usize) -> Result<String> {
        self.opt_text(i)?.ok_or_else(|| self.wrong(i, "text"))
    }

    pub(crate) fn opt_text(&self, i: usize) -> Result<Option<String>> {
        match self.at(i)? {
            Value::Null => Ok(None),
            Value::Text(v) => Ok(Some(v.clone())),
            _ => Err(self.wrong(i, "text")),
        }
    }

    /// Bytes of a `BLOB`/`BYTEA` column (a thumbnail, a descriptor).
    pub(crate) fn opt_blob(&self, i: usize) -> Result<Option<Vec<u8>>> {
        match self.at(i)? {
            Value::Null => Ok(None),
            Value::Blob(v) => Ok(Some(v.clone())),
            _ => Err(self.wrong(i, "bytes")),
        }
    }

    /// The raw value (a large blob's reference goes to [`Conn::get_blob`]).
    pub(crate) fn value(&self, i: usize) -> Result<&Value> {
        self.at(i)
    }
}

/// A connection, or a transaction on one: where the catalogue's SQL runs.
pub(crate) trait Conn {
    /// Runs a statement; the number of rows it changed.
    fn execute(&mut self, sql: &str, args: &[Value]) -> Result<u64>;
    /// Runs a query; every row it answers.
    fn query(&mut self, sql: &str, args: &[Value]) -> Result<Vec<Row>>;
    /// What errors name: the catalogue file, or the URL with its password masked.
    fn location(&self) -> &str;
    /// The value to store for a large blob (samples, preparations): the bytes
    /// themselves in SQLite, a reference to a file of the shared folder in
    /// PostgreSQL (written before this returns).
    fn put_blob(&mut self, data: &[u8]) -> Result<Value>;
    /// The bytes a stored large-blob value stands for.
    fn get_blob(&mut self, stored: &Value) -> Result<Vec<u8>>;
    /// Says that rows holding these large-blob values were deleted: the
    /// PostgreSQL backend removes the files no row names any more once the
    /// transaction has committed; SQLite has nothing to do.
    fn release_blobs(&mut self, _stored: Vec<Value>) {}
}

impl dyn Conn + '_ {
    /// The first row, if any.
    pub(crate) fn query_opt(&mut self, sql: &str, args: &[Value]) -> Result<Option<Row>> {
        Ok(self.query(sql, args)?.into_iter().next())
    }

    /// The one row a query always answers (an aggregate, `RETURNING`).
    pub(crate) fn query_one(&mut self, sql: &str, args: &[Value]) -> Result<Row> {
        self.query_opt(sql, args)?
            .ok_or_else(|| self.damaged(format!("no row from {sql}")))
    }

    /// A stored value that cannot be read back.
    pub(crate) fn damaged(&self, detail: impl std::fmt::Display) -> Error {
        Error::Damaged {
            db: PathBuf::from(self.location()),
            detail: detail.to_string(),
        }
    }
}

/// `sql` with SQLite's `?N` placeholders written as PostgreSQL's `$N`
/// (the catalogue's statements hold no `?` in literals).
pub(crate) fn dollar_placeholders(sql: &str) -> String {
    sql.replace('?', "$")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders_become_dollars_and_rows_read_typed() {
        assert_eq!(
            dollar_placeholders("SELECT a FROM t WHERE b = ?1 AND c > ?12"),
            "SELECT a FROM t WHERE b = $1 AND c > $12"
        );
        let row = Row(vec![Value::Int(3), Value::Null, Value::Real(0.5)]);
        assert_eq!(row.int(0).unwrap(), 3);
        assert_eq!(row.real(0).unwrap(), 3.0);
        assert_eq!(row.real(2).unwrap(), 0.5);
        assert_eq!(row.opt_text(1).unwrap(), None);
        let err = row.text(0).unwrap_err().to_string();
        assert!(err.contains("column 0") && err.contains("Int(3)"), "{err}");
        assert!(row.int(7).is_err());
    }
}
