//! What only one daemon of a fleet does: a job (`jobs.rs`) is held by one of
//! several racing daemons, renewed by its holder and taken by another once
//! its lease ended; a site's `overdue` (`silence.rs`) is recorded once
//! however many daemons find the site silent at the same moment.

use std::sync::Barrier;
use std::time::Duration;

use super::{on_both, Db};
use crate::{format_time, Store};

/// `f(handle, index)` on four handles of their own at once; the answers by index.
fn at_once<T: Send>(db: &Db, f: impl Fn(&mut Store, usize) -> T + Sync) -> Vec<T> {
    let barrier = Barrier::new(4);
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..4)
            .map(|k| {
                let mut store = db.open();
                let (barrier, f) = (&barrier, &f);
                scope.spawn(move || {
                    barrier.wait();
                    f(&mut store, k)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

/// Four daemons claim a site's schedule at the same moment: one gets it and
/// keeps it while it renews; another site's job is independent; released, it
/// goes to the next claimer; an ended lease goes to another daemon.
fn one_of_racing_daemons_holds_a_job_until_its_lease_ends(db: &Db) {
    let got = at_once(db, |s, k| {
        s.claim_job("schedule", "a", &format!("d{k}:jobs"), 30.0)
            .unwrap()
    });
    assert_eq!(got.iter().filter(|g| **g).count(), 1, "one holder: {got:?}");
    let holder = format!("d{}:jobs", got.iter().position(|g| *g).unwrap());
    let other = if holder == "d0:jobs" {
        "d1:jobs"
    } else {
        "d0:jobs"
    };
    let mut store = db.open();
    assert!(
        store.claim_job("schedule", "a", &holder, 30.0).unwrap(),
        "renewed"
    );
    assert!(!store.claim_job("schedule", "a", other, 30.0).unwrap());
    assert!(
        store.claim_job("schedule", "b", other, 30.0).unwrap(),
        "another site"
    );
    assert!(
        store.claim_job("retention", "a", other, 30.0).unwrap(),
        "another job"
    );
    let leases: Vec<(String, String, String)> = store
        .job_leases()
        .unwrap()
        .into_iter()
        .map(|l| (l.job, l.site, l.worker))
        .collect();
    let want = [
        ("retention", "a", other),
        ("schedule", "a", holder.as_str()),
        ("schedule", "b", other),
    ];
    let want: Vec<(String, String, String)> = want
        .iter()
        .map(|(j, s, w)| (j.to_string(), s.to_string(), w.to_string()))
        .collect();
    assert_eq!(leases, want);
    assert!(!store.release_job("schedule", "a", other).unwrap());
    assert!(store.release_job("schedule", "a", &holder).unwrap());
    assert!(
        store.claim_job("schedule", "a", other, 1.0).unwrap(),
        "free again"
    );
    assert!(!store.claim_job("schedule", "a", &holder, 30.0).unwrap());
    std::thread::sleep(Duration::from_millis(1300));
    assert!(
        store.claim_job("schedule", "a", &holder, 30.0).unwrap(),
        "the lease ended"
    );
    assert!(!store.claim_job("schedule", "a", other, 30.0).unwrap());
}

/// A site without scans, silent since 10 s: four daemons find it overdue at
/// once and one `overdue` is recorded; at once again, none (it was just
/// said); a scan arriving ends the silence; after another `after` of
/// silence, one more.
fn a_sites_overdue_is_recorded_once_however_many_daemons_check(db: &Db) {
    let floor = format_time(time::OffsetDateTime::now_utc() - time::Duration::seconds(10));
    let check = |after_secs: f64| {
        let floor = floor.clone();
        move |s: &mut Store, _: usize| {
            let (event, silence) = s
                .site("a")
                .record_overdue_if_silent(after_secs, &floor, &[])
                .unwrap();
            assert!(silence.is_overdue(), "{silence:?}");
            event.map(|e| e.id)
        }
    };
    let first: Vec<String> = at_once(db, check(1.0)).into_iter().flatten().collect();
    assert_eq!(first.len(), 1, "one overdue: {first:?}");
    let again: Vec<String> = at_once(db, check(1.0)).into_iter().flatten().collect();
    assert!(again.is_empty(), "said already: {again:?}");
    let mut store = db.open();
    assert!(
        store.site("b").silence().unwrap().last_overdue.is_none(),
        "per site"
    );
    let scan = store
        .site("a")
        .insert_scan("a.ply", "inbox", 1, |id| id.into())
        .unwrap();
    let (none, silence) = store
        .site("a")
        .record_overdue_if_silent(1.0, &floor, &[])
        .unwrap();
    assert!(none.is_none() && !silence.is_overdue(), "{silence:?}");
    assert_eq!(silence.since(&floor), scan.received_at);
    std::thread::sleep(Duration::from_millis(1300));
    let later: Vec<String> = at_once(db, check(1.0)).into_iter().flatten().collect();
    assert_eq!(
        later.len(),
        1,
        "one more after a further silence: {later:?}"
    );
    let overdue: Vec<String> = store
        .site("a")
        .events_after(0, 100)
        .unwrap()
        .into_iter()
        .filter(|e| e.kind == "overdue")
        .map(|e| e.id)
        .collect();
    assert_eq!(overdue, [first[0].clone(), later[0].clone()]);
}

on_both!(
    one_of_racing_daemons_holds_a_job_until_its_lease_ends,
    a_sites_overdue_is_recorded_once_however_many_daemons_check,
);
