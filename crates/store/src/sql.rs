//! The little SQL surface the store's logic is written against, once for both
//! databases: a statement with positional arguments (`?1`, `?2`, … — the
//! PostgreSQL backend turns them into `$1`, `$2`, …), run on a connection or
//! inside a transaction ([`Conn`]), answering rows of [`Value`]s.
//!
//! Each backend (`backend_sqlite`, `backend_pg`) implements [`Conn`] on its
//! driver; everything above (the queue, commits with their rebase, the outbox,
//! the audit trail) is shared, so the two cannot drift apart. The SQL itself is
//! the common subset of SQLite and PostgreSQL (`ON CONFLICT … DO UPDATE`,
//! `RETURNING`, `COALESCE`, `TRUE`).

use super::{Error, Result};

/// One argument or column value.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Value {
    Null,
    Int(i64),
    Text(String),
    /// JSON text: `jsonb` in PostgreSQL, `TEXT` in SQLite. Read back as the
    /// same JSON (PostgreSQL may reorder keys and respell numbers; serde reads
    /// both to the same values).
    Json(String),
}

impl From<i64> for Value {
    fn from(v: i64) -> Self {
        Value::Int(v)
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
        self.0.get(i).ok_or_else(|| Error::Damaged {
            location: String::new(),
            detail: format!("a row has no column {i}"),
        })
    }

    fn wrong(&self, i: usize, want: &str) -> Error {
        Error::Damaged {
            location: String::new(),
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

    pub(crate) fn text(&self, i: usize) -> Result<String> {
        self.opt_text(i)?.ok_or_else(|| self.wrong(i, "text"))
    }

    pub(crate) fn opt_text(&self, i: usize) -> Result<Option<String>> {
        match self.at(i)? {
            Value::Null => Ok(None),
            Value::Text(v) | Value::Json(v) => Ok(Some(v.clone())),
            _ => Err(self.wrong(i, "text")),
        }
    }
}

/// A connection, or a transaction on one: where the store's SQL runs.
pub(crate) trait Conn {
    /// Runs a statement; the number of rows it changed.
    fn execute(&mut self, sql: &str, args: &[Value]) -> Result<u64>;
    /// Runs a query; every row it answers.
    fn query(&mut self, sql: &str, args: &[Value]) -> Result<Vec<Row>>;
    /// What errors name: the database file, or the URL with its password masked.
    fn location(&self) -> &str;
    /// What ends a `SELECT` that picks a row to change so that a row another
    /// transaction holds is stepped over, not waited for: PostgreSQL's
    /// ` FOR UPDATE SKIP LOCKED`; nothing in SQLite, whose writing
    /// transaction already holds the whole database (`BEGIN IMMEDIATE`).
    fn skip_locked(&self) -> &'static str {
        ""
    }
}

impl dyn Conn + '_ {
    /// The first row, if any.
    pub(crate) fn query_opt(&mut self, sql: &str, args: &[Value]) -> Result<Option<Row>> {
        Ok(self.query(sql, args)?.into_iter().next())
    }

    /// The one row a query always answers (an aggregate).
    pub(crate) fn query_one(&mut self, sql: &str, args: &[Value]) -> Result<Row> {
        self.query_opt(sql, args)?
            .ok_or_else(|| self.damaged(format!("no row from {sql}")))
    }

    /// A stored value that cannot be read back.
    pub(crate) fn damaged(&self, detail: impl std::fmt::Display) -> Error {
        Error::Damaged {
            location: self.location().to_string(),
            detail: detail.to_string(),
        }
    }
}

/// `sql` with SQLite's `?N` placeholders written as PostgreSQL's `$N`
/// (the store's statements hold no `?` in literals).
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
        let row = Row(vec![Value::Int(3), Value::Null, Value::Json("{}".into())]);
        assert_eq!(row.int(0).unwrap(), 3);
        assert_eq!(row.opt_text(1).unwrap(), None);
        assert_eq!(row.text(2).unwrap(), "{}");
        let err = row.text(0).unwrap_err().to_string();
        assert!(err.contains("column 0") && err.contains("Int(3)"), "{err}");
        assert!(row.int(7).is_err());
    }
}
