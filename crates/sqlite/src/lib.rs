//! What the twin's store and the model library both ask of SQLite when they
//! open a database file: a busy timeout and write-ahead logging, set so that
//! several openers of one new file at once (the daemon's tasks, a CLI run
//! beside the daemon) all succeed.

use std::time::{Duration, Instant};

use rusqlite::{Connection, ErrorCode};

/// How long an opener waits for another connection's lock.
pub const BUSY_TIMEOUT: Duration = Duration::from_secs(5);

/// Sets the busy timeout, then switches the file to WAL.
///
/// Switching the journal mode needs the file to itself and SQLite does not
/// wait for that (no busy handler runs), so a busy answer is retried here
/// until [`BUSY_TIMEOUT`].
pub fn open_for_sharing(conn: &Connection) -> rusqlite::Result<()> {
    conn.busy_timeout(BUSY_TIMEOUT)?;
    let start = Instant::now();
    loop {
        // The answer is the mode in effect ("memory" for in-memory databases).
        match conn.pragma_update_and_check(None, "journal_mode", "WAL", |r| r.get::<_, String>(0)) {
            Ok(_) => return Ok(()),
            Err(rusqlite::Error::SqliteFailure(f, _))
                if f.code == ErrorCode::DatabaseBusy && start.elapsed() < BUSY_TIMEOUT =>
            {
                std::thread::sleep(Duration::from_millis(5));
            }
            Err(e) => return Err(e),
        }
    }
}
