//! The SQL plumbing the twin's store (`scan2twin-store`) and the model library
//! (`scan2twin-library`) share, written once: each of them keeps its own
//! tables, migrations (the SQL), settings and error type, and hands this crate
//! only what differs — a [`DbKind`] (the config section and password variable
//! its messages name), a [`sqlite::SqliteSchema`] and a [`pg::PgSchema`] (its
//! migrations, version table, schema name, write lock).
//!
//! - [`url`]: a database URL (`sqlite://PATH`, `postgres://…`), its password
//!   from a file or a setting, and its password masked wherever it is shown.
//! - [`Value`], [`Row`], [`args!`] and [`Conn`]: the little SQL surface the
//!   two crates' logic is written against, once for both databases.
//! - [`sqlite`]: opening a SQLite file for sharing (busy timeout, WAL), its
//!   `user_version` migrations, [`Conn`] on rusqlite.
//! - [`pg`]: a PostgreSQL client that connects again when the server closed
//!   the connection, writers serialised by an advisory lock, the migration
//!   runner, [`Conn`] on the `postgres` client.
//! - [`testing`]: a fresh PostgreSQL database per test (`SCAN2TWIN_TEST_PG_URL`).
//!
//! It uses no other scan2twin crate (layer 0).

mod conn;
mod error;
pub mod pg;
pub mod sqlite;
pub mod testing;
pub mod url;
mod value;

pub use conn::{dollar_placeholders, Conn};
pub use error::{error_chain, Error, Result};
pub use url::{mask_password, DbKind, DbUrl, PgUrl};
pub use value::{Row, Value};
