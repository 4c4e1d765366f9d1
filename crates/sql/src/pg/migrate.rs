//! The PostgreSQL migration runner: a database's steps ([`PgSchema`]) applied
//! in order at connect, the version being the one row of its version table.
//! All steps run in one transaction holding the database's write lock, so two
//! processes connecting to a new database at once never both create its
//! tables (PostgreSQL's DDL is transactional).

use super::{pg_err, PgSchema};
use crate::{Error, Result};

/// Brings the schema up to date; a database written by a newer scan2twin is
/// refused ([`Error::SchemaTooNew`]).
pub fn migrate(client: &mut postgres::Client, location: &str, schema: &PgSchema) -> Result<()> {
    let e = |source| pg_err(location, source);
    let known = schema.migrations.len() as i64;
    let table = schema.version_table;
    let mut tx = client.transaction().map_err(e)?;
    tx.execute("SELECT pg_advisory_xact_lock($1)", &[&schema.write_lock])
        .map_err(e)?;
    tx.batch_execute(&format!(
        "CREATE TABLE IF NOT EXISTS {table} (version BIGINT NOT NULL)"
    ))
    .map_err(e)?;
    let found: Option<i64> = tx
        .query_opt(format!("SELECT version FROM {table}").as_str(), &[])
        .map_err(e)?
        .map(|r| r.try_get(0))
        .transpose()
        .map_err(e)?;
    let found = found.unwrap_or(0);
    if found > known {
        return Err(Error::SchemaTooNew {
            location: location.to_string(),
            found,
            known,
        });
    }
    if found == known {
        return Ok(()); // the transaction rolls back: nothing was changed
    }
    for sql in &schema.migrations[found.max(0) as usize..] {
        tx.batch_execute(sql).map_err(e)?;
    }
    tx.execute(format!("DELETE FROM {table}").as_str(), &[])
        .map_err(e)?;
    let insert = format!("INSERT INTO {table} (version) VALUES ($1)");
    tx.execute(insert.as_str(), &[&known]).map_err(e)?;
    tx.commit().map_err(e)?;
    if let Some(message) = schema.migrated_log {
        tracing::info!(database = location, version = known, "{message}");
    }
    Ok(())
}
