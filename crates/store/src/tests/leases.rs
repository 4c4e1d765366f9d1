//! Leases (`lease.rs`): workers racing for one queue never share a scan, a
//! site's scans go one at a time in arrival order, an expired lease is taken
//! again, a renewed one is not, and a worker that lost its lease writes nothing.

use std::collections::BTreeSet;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use super::{layout, no_webhooks, on_both, scan_version, Db};
use crate::{Error, ScanStatus, Store};

/// A queued scan of `site`.
fn queued(store: &mut Store, site: &str, name: &str) -> String {
    let row = store
        .site(site)
        .insert_scan(name, "inbox", 1, |id| id.into())
        .unwrap();
    store.mark_queued(&row.id).unwrap();
    row.id
}

/// Four workers on their own connections race for 12 scans of 4 sites:
/// each scan is claimed exactly once, once per attempt, never two of one site
/// at a time, and each site's scans in their arrival order.
fn racing_workers_never_share_a_scan_and_keep_each_sites_order(db: &Db) {
    let mut store = db.open();
    let sites = ["a", "b", "c", "d"];
    let mut expected = Vec::new();
    for round in 0..3 {
        for site in sites {
            expected.push(queued(&mut store, site, &format!("{site}{round}.ply")));
        }
    }
    let in_flight = Mutex::new(BTreeSet::<String>::new());
    let claims = Mutex::new(Vec::<(String, String, String)>::new());
    std::thread::scope(|scope| {
        for w in 0..4 {
            let mut mine = db.open();
            let (in_flight, claims) = (&in_flight, &claims);
            scope.spawn(move || {
                let worker = format!("host:1:{w}");
                let deadline = Instant::now() + Duration::from_secs(30);
                while claims.lock().unwrap().len() < 12 {
                    assert!(
                        Instant::now() < deadline,
                        "the workers never drained the queue"
                    );
                    let Some(row) = mine.claim_lease(&worker, 30.0).unwrap() else {
                        std::thread::sleep(Duration::from_millis(2));
                        continue;
                    };
                    assert_eq!(row.attempts, 1, "{} claimed twice", row.id);
                    assert_eq!(row.worker.as_deref(), Some(worker.as_str()));
                    let fresh = in_flight.lock().unwrap().insert(row.site.clone());
                    assert!(fresh, "two scans of site {} at once", row.site);
                    claims
                        .lock()
                        .unwrap()
                        .push((row.site.clone(), row.id.clone(), worker.clone()));
                    std::thread::sleep(Duration::from_millis(3));
                    in_flight.lock().unwrap().remove(&row.site);
                    assert!(mine.fail_leased(&row.id, &worker, "seen", "gone").unwrap());
                }
            });
        }
    });
    let claims = claims.into_inner().unwrap();
    let mut ids: Vec<&str> = claims.iter().map(|(_, id, _)| id.as_str()).collect();
    ids.sort();
    assert_eq!(ids, expected, "every scan claimed exactly once");
    for site in sites {
        let order: Vec<&str> = claims
            .iter()
            .filter(|(s, _, _)| s == site)
            .map(|(_, id, _)| id.as_str())
            .collect();
        let mut sorted = order.clone();
        sorted.sort();
        assert_eq!(order, sorted, "site {site}'s scans out of arrival order");
    }
    let workers: BTreeSet<&str> = claims.iter().map(|(_, _, w)| w.as_str()).collect();
    assert!(workers.len() > 1, "one worker took everything: {workers:?}");
    assert!(store.leases().unwrap().is_empty());
}

/// w1's lease on `x1` expires and w2 takes it (a second attempt); w1's renewed
/// lease on `y1` holds, and with it `y2` waits; w1, having lost `x1`, can
/// neither renew, release, fail nor commit it.
fn an_expired_lease_is_claimed_again_and_a_renewed_one_is_not(db: &Db) {
    let mut store = db.open();
    let x1 = queued(&mut store, "x", "x1.ply");
    let y1 = queued(&mut store, "y", "y1.ply");
    let y2 = queued(&mut store, "y", "y2.ply");
    let (w1, w2) = ("host:1:0", "host:2:0");
    assert_eq!(store.claim_lease(w1, 0.3).unwrap().unwrap().id, x1);
    assert_eq!(store.claim_lease(w1, 0.3).unwrap().unwrap().id, y1);
    assert_eq!(
        store.claim_lease(w2, 30.0).unwrap(),
        None,
        "y2 waits for y1"
    );
    assert!(store.renew_lease(&y1, w1, 30.0).unwrap());
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(
        store.requeue_interrupted().unwrap(),
        0,
        "leases are left to expire"
    );
    let again = store.claim_lease(w2, 30.0).unwrap().unwrap();
    assert_eq!((again.id.as_str(), again.attempts), (x1.as_str(), 2));
    assert_eq!(again.worker.as_deref(), Some(w2));
    assert_eq!(
        store.claim_lease(w2, 30.0).unwrap(),
        None,
        "y1's lease was renewed"
    );

    assert!(!store.renew_lease(&x1, w1, 30.0).unwrap());
    assert!(!store.release_lease(&x1, w1, Some("late")).unwrap());
    assert!(!store.fail_leased(&x1, w1, "late", "gone").unwrap());
    let l = layout(&[("F-0001", 1.0)]);
    let new = scan_version(&l);
    let timings = serde_json::json!({});
    let lost = store
        .site("x")
        .commit_leased_scan(w1, &x1, &timings, None, new, &no_webhooks)
        .unwrap_err();
    assert!(
        matches!(&lost, Error::LeaseLost { now, .. } if now == "processing by host:2:0"),
        "{lost}"
    );
    assert!(
        store.site("x").versions().unwrap().is_empty(),
        "nothing written"
    );
    store
        .site("x")
        .commit_leased_scan(w2, &x1, &timings, None, new, &no_webhooks)
        .unwrap();
    let done = store.scan_by_id(&x1).unwrap();
    assert_eq!(
        (done.status, done.worker.as_deref()),
        (ScanStatus::Done, Some(w2))
    );

    let held: Vec<(String, String)> = store
        .leases()
        .unwrap()
        .into_iter()
        .map(|l| (l.scan, l.worker))
        .collect();
    assert_eq!(held, [(y1.clone(), w1.to_string())]);
    // Handed back with a passing problem: y1 again (before y2), its error kept.
    assert!(store.release_lease(&y1, w1, Some("no library")).unwrap());
    let back = store.claim_lease(w2, 30.0).unwrap().unwrap();
    assert_eq!((back.id.as_str(), back.attempts), (y1.as_str(), 2));
    assert_eq!(back.error.as_deref(), Some("no library"));
    assert!(store
        .fail_leased(&y1, w2, "unreadable", "q/y1.ply")
        .unwrap());
    assert_eq!(store.claim_lease(w1, 30.0).unwrap().unwrap().id, y2);
}

on_both!(
    racing_workers_never_share_a_scan_and_keep_each_sites_order,
    an_expired_lease_is_claimed_again_and_a_renewed_one_is_not,
);
