//! The little SQL surface the store's logic is written against, once for both
//! databases: `scan2twin_sql`'s [`Conn`] (a connection or a transaction),
//! [`Row`], [`Value`] and `args!`. The SQL itself is the common subset of
//! SQLite and PostgreSQL; what a row holds is integers, text and JSON
//! ([`Value::Json`]: `jsonb` in PostgreSQL, `TEXT` in SQLite).

pub(crate) use scan2twin_sql::{args, Conn, Row, Value};
