//! The PostgreSQL backend: what the store asks of its connections
//! ([`SCHEMA`]: its migrations ([`schema`]), the `scan2twin_schema` version
//! table, the tables in the default schema) and the advisory lock its writers
//! hold ([`WRITE_LOCK`]): PostgreSQL then serialises the store's writers the
//! way SQLite's write lock does, so `MAX + 1` ids, the staleness check of an
//! edit and the queue's claim stay right with several processes on one
//! database. Connecting again, the runner and the SQL surface are
//! `scan2twin_sql::pg`'s.

use scan2twin_sql::pg::PgSchema;

mod schema;

/// The advisory lock key every writing transaction holds ("scan2twi").
const WRITE_LOCK: i64 = 0x7363_616e_3274_7769;

/// What the store asks of its PostgreSQL database.
pub(super) static SCHEMA: PgSchema = PgSchema {
    namespace: None,
    version_table: "scan2twin_schema",
    write_lock: WRITE_LOCK,
    migrations: schema::MIGRATIONS,
    migrated_log: None,
};
