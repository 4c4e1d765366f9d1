//! Several handles on one store at once (the daemon and a CLI run beside it,
//! or, on PostgreSQL, several processes): writers are serialised, so ids handed
//! out as `MAX + 1` never collide and the queue hands each scan out once.

use super::{on_both, Db};
use crate::DEFAULT_SITE;

/// Four handles insert 10 scans each at once, then four claim them all at once:
/// 40 distinct ids in one unbroken run, each claimed exactly once.
fn four_handles_writing_at_once_never_collide(db: &Db) {
    let inserted: Vec<Vec<String>> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..4)
            .map(|w| {
                let mut s_store = db.open();
                scope.spawn(move || {
                    let mut s = s_store.site(DEFAULT_SITE);
                    (0..10)
                        .map(|i| {
                            let row = s
                                .insert_scan(&format!("w{w}-{i}.ply"), "inbox", 1, |id| id.into())
                                .unwrap();
                            s.mark_queued(&row.id).unwrap();
                            row.id
                        })
                        .collect()
                })
            })
            .collect();
        workers.into_iter().map(|w| w.join().unwrap()).collect()
    });
    let mut ids: Vec<String> = inserted.into_iter().flatten().collect();
    ids.sort();
    let expected: Vec<String> = (1..=40).map(|n| format!("S-{n:06}")).collect();
    assert_eq!(ids, expected);
    let claimed: Vec<Vec<String>> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..4)
            .map(|_| {
                let mut s_store = db.open();
                scope.spawn(move || {
                    let mut s = s_store.site(DEFAULT_SITE);
                    let mut mine = Vec::new();
                    while let Some(row) = s.claim_next().unwrap() {
                        assert_eq!(row.attempts, 1, "{} claimed twice", row.id);
                        mine.push(row.id);
                    }
                    mine
                })
            })
            .collect();
        workers.into_iter().map(|w| w.join().unwrap()).collect()
    });
    let mut all: Vec<String> = claimed.into_iter().flatten().collect();
    all.sort();
    assert_eq!(all, expected, "every scan claimed exactly once");
    let mut s_store = db.open();
    let mut s = s_store.site(DEFAULT_SITE);
    assert_eq!(s.queue_depth().unwrap(), 40, "all processing");
    assert_eq!(s.requeue_interrupted().unwrap(), 40);
}

/// Events recorded from four handles at once: distinct, gap-free ids.
fn events_from_four_handles_get_distinct_ids(db: &Db) {
    std::thread::scope(|scope| {
        for _ in 0..4 {
            let mut s_store = db.open();
            scope.spawn(move || {
                let mut s = s_store.site(DEFAULT_SITE);
                for _ in 0..10 {
                    s.record_event("overdue", None, &["hook".to_string()])
                        .unwrap();
                }
            });
        }
    });
    let mut s_store = db.open();
    let mut s = s_store.site(DEFAULT_SITE);
    let events = s.events_after(0, 100).unwrap();
    let ids: Vec<&str> = events.iter().map(|e| e.id.as_str()).collect();
    let expected: Vec<String> = (1..=40).map(|n| format!("E-{n:08}")).collect();
    assert_eq!(ids, expected);
    assert_eq!(s.last_event_seq().unwrap(), 40);
    assert_eq!(s.due_deliveries(100).unwrap().len(), 40);
}

on_both!(
    four_handles_writing_at_once_never_collide,
    events_from_four_handles_get_distinct_ids,
);

/// PostgreSQL only (SQLite has no connection to lose): after the server ends
/// the store's connection, at most one call fails and the next connects again.
#[test]
fn a_connection_the_server_ended_is_made_again() {
    let Some(db) = Db::postgres("a_connection_the_server_ended_is_made_again") else {
        return;
    };
    let mut s_store = db.open();
    let mut s = s_store.site(DEFAULT_SITE);
    s.insert_scan("a.ply", "inbox", 1, |id| id.into()).unwrap();
    let mut other_store = db.open();
    let mut other = other_store.site(DEFAULT_SITE);
    let ended = other
        .execute_raw(
            "SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE datname = current_database() AND pid <> pg_backend_pid()",
            &[],
        )
        .unwrap();
    assert!(ended >= 1, "no connection ended");
    // pg_terminate_backend only signals: wait (bounded) until the backend is gone.
    let others = "SELECT pid FROM pg_stat_activity WHERE datname = current_database() AND pid <> pg_backend_pid()";
    for _ in 0..250 {
        if other.execute_raw(others, &[]).unwrap() == 0 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let _ = s.scans(); // may fail: the driver learns of the end here
    let scans = s.scans().unwrap();
    assert_eq!(scans.len(), 1);
}
