//! [`Conn`]: a connection, or a transaction on one, where the store's and the
//! library's SQL runs — a statement with positional arguments (`?1`, `?2`, …;
//! the PostgreSQL backend turns them into `$1`, `$2`, …) answering rows of
//! [`Value`]s. Each backend ([`crate::sqlite`], [`crate::pg`]) implements it
//! on its driver, so the logic above is written once for both. The SQL itself
//! is the common subset of SQLite and PostgreSQL (`ON CONFLICT … DO UPDATE`,
//! `RETURNING`, `COALESCE`, `TRUE`).

use crate::{Error, Result, Row, Value};

/// A connection, or a transaction on one.
pub trait Conn {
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

    /// The first row, if any.
    fn query_opt(&mut self, sql: &str, args: &[Value]) -> Result<Option<Row>> {
        Ok(self.query(sql, args)?.into_iter().next())
    }

    /// The one row a query always answers (an aggregate, `RETURNING`).
    fn query_one(&mut self, sql: &str, args: &[Value]) -> Result<Row> {
        self.query_opt(sql, args)?
            .ok_or_else(|| self.damaged(format!("no row from {sql}")))
    }

    /// The first column of every row a query answers, as text (a list of
    /// names, tags, sites).
    fn query_texts(&mut self, sql: &str, args: &[Value]) -> Result<Vec<String>> {
        self.query(sql, args)?.iter().map(|r| r.text(0)).collect()
    }

    /// A stored value that cannot be read back.
    fn damaged(&self, detail: String) -> Error {
        Error::Damaged {
            location: self.location().to_string(),
            detail,
        }
    }
}

/// `sql` with SQLite's `?N` placeholders written as PostgreSQL's `$N`
/// (scan2twin's statements hold no `?` in literals).
pub fn dollar_placeholders(sql: &str) -> String {
    sql.replace('?', "$")
}

#[cfg(test)]
mod tests {
    #[test]
    fn placeholders_become_dollars() {
        assert_eq!(
            super::dollar_placeholders("SELECT a FROM t WHERE b = ?1 AND c > ?12"),
            "SELECT a FROM t WHERE b = $1 AND c > $12"
        );
    }
}
