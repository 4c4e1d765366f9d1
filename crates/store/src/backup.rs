//! Online copies of SQLite files (`scan2twin backup`): SQLite's backup API
//! copies every page of a database in one step under one read transaction,
//! so the copy is the database as one moment saw it, while the daemon keeps
//! writing (write-ahead logging lets readers and the writer run together).
//! The copy is checked (`PRAGMA quick_check`) and made a standalone file
//! (rollback journal, no `-wal` beside it).
//!
//! PostgreSQL stores are copied with PostgreSQL's own tools (`pg_dump`), not
//! here. Also: path prefixes rewritten in one column of a restored file, for a
//! restore into another data folder.

use std::path::Path;
use std::time::{Duration, Instant};

use rusqlite::backup::{Backup, StepResult};
use rusqlite::{Connection, OpenFlags};

use crate::{Error, Result};

/// How long a copy waits while another connection holds a lock it needs.
const BUSY_WAIT: Duration = Duration::from_secs(30);

/// Copies the SQLite database at `src` (in use or not) to the new file `dst`;
/// returns the copy's size in bytes. `dst` must not exist.
pub fn snapshot_sqlite(src: &Path, dst: &Path) -> Result<u64> {
    let here = |p: &Path| p.display().to_string();
    let fail = |p: &Path| {
        let location = here(p);
        move |source| Error::from(scan2twin_sql::sqlite::err(&location, source))
    };
    if dst.exists() {
        return Err(Error::config(
            here(dst),
            "exists already; a backup never overwrites a file".into(),
        ));
    }
    let flags = OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_NO_MUTEX;
    let from = Connection::open_with_flags(src, flags).map_err(fail(src))?;
    from.busy_timeout(scan2twin_sql::sqlite::BUSY_TIMEOUT)
        .map_err(fail(src))?;
    let mut to = Connection::open(dst).map_err(fail(dst))?;
    copy_pages(&from, &mut to).map_err(fail(src))?;
    let check: String = to
        .query_row("PRAGMA quick_check", [], |r| r.get(0))
        .map_err(fail(dst))?;
    if check != "ok" {
        return Err(Error::damaged(
            here(dst),
            format!("the copy fails its check: {check}"),
        ));
    }
    to.pragma_update_and_check(None, "journal_mode", "DELETE", |r| r.get::<_, String>(0))
        .map_err(fail(dst))?;
    drop(to);
    std::fs::metadata(dst)
        .map(|m| m.len())
        .map_err(|e| Error::config(here(dst), e.to_string()))
}

/// Every page in one step; a lock another connection holds is waited out.
fn copy_pages(from: &Connection, to: &mut Connection) -> rusqlite::Result<()> {
    let backup = Backup::new(from, to)?;
    let start = Instant::now();
    loop {
        match backup.step(-1)? {
            StepResult::Done => return Ok(()),
            StepResult::More => {}
            StepResult::Busy | StepResult::Locked if start.elapsed() < BUSY_WAIT => {
                std::thread::sleep(Duration::from_millis(50));
            }
            _ => {
                return Err(rusqlite::Error::SqliteFailure(
                    rusqlite::ffi::Error::new(rusqlite::ffi::SQLITE_BUSY),
                    Some(format!(
                        "another connection held the database for {} s",
                        BUSY_WAIT.as_secs()
                    )),
                ))
            }
        }
    }
}

/// In the SQLite file `db`, rewrites `column` of `table` where it starts with
/// `old` to start with `new` instead; returns the rows changed. For paths a
/// restored database recorded under its old data folder. `table` and
/// `column` are the caller's constants, never input.
pub fn rewrite_prefix(db: &Path, table: &str, column: &str, old: &str, new: &str) -> Result<usize> {
    let fail = |source| {
        Error::from(scan2twin_sql::sqlite::err(
            &db.display().to_string(),
            source,
        ))
    };
    if old.is_empty() || old == new {
        return Ok(0);
    }
    let conn = Connection::open_with_flags(db, OpenFlags::SQLITE_OPEN_READ_WRITE).map_err(fail)?;
    let sql = format!(
        "UPDATE {table} SET {column} = ?2 || substr({column}, length(?1) + 1) \
         WHERE substr({column}, 1, length(?1)) = ?1"
    );
    conn.execute(&sql, [old, new]).map_err(fail)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_copy_taken_while_another_connection_writes_holds_a_committed_state() {
        let dir = tempfile::tempdir().unwrap();
        let src = dir.path().join("twin.sqlite");
        let writer = Connection::open(&src).unwrap();
        scan2twin_sql::sqlite::open_for_sharing(&writer).unwrap();
        writer
            .execute_batch("CREATE TABLE t (n INTEGER); INSERT INTO t VALUES (1), (2);")
            .unwrap();
        // An open write transaction is not in the copy; the committed rows are.
        writer
            .execute_batch("BEGIN IMMEDIATE; INSERT INTO t VALUES (3);")
            .unwrap();
        let dst = dir.path().join("copy.sqlite");
        let bytes = snapshot_sqlite(&src, &dst).unwrap();
        writer.execute_batch("COMMIT;").unwrap();
        assert!(bytes > 0);
        assert!(!dir.path().join("copy.sqlite-wal").exists());
        let copy = Connection::open(&dst).unwrap();
        let n: i64 = copy
            .query_row("SELECT count(*) FROM t", [], |r| r.get(0))
            .unwrap();
        assert_eq!(n, 2);
        let err = snapshot_sqlite(&src, &dst).unwrap_err().to_string();
        assert!(err.contains("never overwrites"), "{err}");
    }

    #[test]
    fn prefixes_are_rewritten_only_where_they_lead() {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("lib.sqlite");
        let conn = Connection::open(&db).unwrap();
        conn.execute_batch(
            "CREATE TABLE models (path TEXT); INSERT INTO models VALUES ('/old/models/a.stl'), ('/elsewhere/old/models/b.stl');",
        )
        .unwrap();
        drop(conn);
        assert_eq!(
            rewrite_prefix(&db, "models", "path", "/old/models", "/new/m").unwrap(),
            1
        );
        let conn = Connection::open(&db).unwrap();
        let paths: Vec<String> = conn
            .prepare("SELECT path FROM models ORDER BY path")
            .unwrap()
            .query_map([], |r| r.get(0))
            .unwrap()
            .map(|r| r.unwrap())
            .collect();
        assert_eq!(paths, ["/elsewhere/old/models/b.stl", "/new/m/a.stl"]);
    }
}
