//! The SQLite migration runner: a database's steps ([`SqliteSchema`]) applied
//! in order, the version being SQLite's `user_version`. Each step runs in an
//! IMMEDIATE transaction that reads the version again once it holds the write
//! lock, so two processes (or threads) opening a new file at once never both
//! create its tables; a file already up to date takes no write lock, so a
//! read-only file opens.

use rusqlite::{Connection, TransactionBehavior};

use super::{err, SqliteSchema};
use crate::{Error, Result};

/// Brings the file to the newest version `schema` knows; a file written by a
/// newer scan2twin is refused ([`Error::SchemaTooNew`]).
pub fn migrate(conn: &mut Connection, location: &str, schema: &SqliteSchema) -> Result<()> {
    steps(conn, schema).map_err(|e| match e {
        Step::Sqlite(source) => err(location, source),
        Step::TooNew { found, known } => Error::SchemaTooNew {
            location: location.to_string(),
            found,
            known,
        },
    })
}

/// Why a step failed.
enum Step {
    Sqlite(rusqlite::Error),
    TooNew { found: i64, known: i64 },
}

impl From<rusqlite::Error> for Step {
    fn from(e: rusqlite::Error) -> Self {
        Step::Sqlite(e)
    }
}

fn steps(conn: &mut Connection, schema: &SqliteSchema) -> std::result::Result<(), Step> {
    let known = schema.migrations.len() as i64;
    let current: i64 = conn.pragma_query_value(None, "user_version", |r| r.get(0))?;
    if current == known {
        return Ok(());
    }
    loop {
        let tx = conn.transaction_with_behavior(TransactionBehavior::Immediate)?;
        let found: i64 = tx.pragma_query_value(None, "user_version", |r| r.get(0))?;
        if found > known {
            return Err(Step::TooNew { found, known });
        }
        let Some(sql) = schema.migrations.get(found.max(0) as usize) else {
            return Ok(());
        };
        tx.execute_batch(sql)?;
        tx.pragma_update(None, "user_version", found.max(0) + 1)?;
        tx.commit()?;
        if let Some(message) = schema.migrated_log {
            tracing::info!(version = found.max(0) + 1, "{message}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_newer_file_is_refused_naming_both_versions() {
        let schema = SqliteSchema {
            pragmas: "",
            migrations: &["CREATE TABLE a (x INTEGER);"],
            migrated_log: None,
        };
        let mut conn = Connection::open_in_memory().unwrap();
        conn.pragma_update(None, "user_version", 9).unwrap();
        let err = migrate(&mut conn, "f.sqlite", &schema)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("f.sqlite") && err.contains("9") && err.contains("(1)"),
            "{err}"
        );
    }
}
