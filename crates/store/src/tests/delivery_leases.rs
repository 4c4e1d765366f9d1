//! Delivery leases (`deliveries.rs`): racing senders never hold one receiver
//! at once and mark each delivery once, in order; an ended lease is taken
//! over and the late sender writes nothing; a failed attempt keeps the
//! receiver paused for every sender until its retry comes due.

use std::collections::BTreeSet;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use super::{on_both, Db};
use crate::{format_time, Store};

const HOOKS: [&str; 2] = ["http://a.test/hook", "http://b.test/hook"];

/// `n` events of site `s`, each with a delivery to every receiver in `hooks`.
fn events(store: &mut Store, n: usize, hooks: &[&str]) -> Vec<i64> {
    let hooks: Vec<String> = hooks.iter().map(|h| h.to_string()).collect();
    (0..n)
        .map(|_| {
            store
                .site("s")
                .record_event("scan_done", None, &hooks)
                .unwrap()
                .seq
        })
        .collect()
}

/// Every delivery to `hook` as `(event seq, state, attempts, worker)`, by event.
fn rows(store: &mut Store, hook: &str) -> Vec<(i64, String, i64, Option<String>)> {
    let rows = store
        .with_conn(|c| {
            Ok(c.query(
                "SELECT event_seq, state, attempts, worker FROM deliveries WHERE webhook = ?1 ORDER BY event_seq",
                crate::sql::args![hook],
            )?)
        })
        .unwrap();
    rows.iter()
        .map(|r| {
            (
                r.int(0).unwrap(),
                r.text(1).unwrap(),
                r.int(2).unwrap(),
                r.opt_text(3).unwrap(),
            )
        })
        .collect()
}

/// Four senders on their own connections race to drain 2 receivers of 20
/// events each, handing a receiver back after each batch of 3: a receiver is
/// never held by two at once, every delivery is marked exactly once, and each
/// receiver gets its events in order whoever sends them.
fn racing_senders_never_share_a_receiver_and_mark_each_delivery_once(db: &Db) {
    let mut store = db.open();
    let seqs = events(&mut store, 20, &HOOKS);
    let in_flight = Mutex::new(BTreeSet::<&str>::new());
    let sent = Mutex::new(Vec::<(&str, i64, String)>::new());
    std::thread::scope(|scope| {
        for w in 0..4 {
            let mut mine = db.open();
            let (in_flight, sent) = (&in_flight, &sent);
            scope.spawn(move || {
                let worker = format!("host:{w}:webhooks");
                let deadline = Instant::now() + Duration::from_secs(30);
                while sent.lock().unwrap().len() < 40 {
                    assert!(
                        Instant::now() < deadline,
                        "the senders never drained the outbox"
                    );
                    for hook in HOOKS {
                        let Some(batch) = mine.claim_deliveries(hook, &worker, 30.0, 3).unwrap()
                        else {
                            continue;
                        };
                        if batch.is_empty() {
                            continue;
                        }
                        let fresh = in_flight.lock().unwrap().insert(hook);
                        assert!(fresh, "two senders hold {hook} at once");
                        for d in batch {
                            sent.lock()
                                .unwrap()
                                .push((hook, d.event.seq, worker.clone()));
                            std::thread::sleep(Duration::from_millis(1));
                            let seq = d.event.seq;
                            assert!(mine
                                .mark_delivered_leased(seq, hook, &worker, 30.0)
                                .unwrap());
                        }
                        // Hands the receiver back after each batch (as a
                        // stopping daemon does), so the others take turns.
                        in_flight.lock().unwrap().remove(hook);
                        assert!(mine.release_receiver(hook, &worker).unwrap());
                    }
                    std::thread::sleep(Duration::from_millis(2 + w as u64));
                }
            });
        }
    });
    let sent = sent.into_inner().unwrap();
    for hook in HOOKS {
        let order: Vec<i64> = sent
            .iter()
            .filter(|(h, _, _)| *h == hook)
            .map(|(_, seq, _)| *seq)
            .collect();
        assert_eq!(order, seqs, "{hook}: each event once, in order");
    }
    let senders: BTreeSet<&str> = sent.iter().map(|(_, _, w)| w.as_str()).collect();
    assert!(senders.len() > 1, "one sender took everything: {senders:?}");
    let counts = store.delivery_counts().unwrap();
    assert_eq!(counts, [("delivered".to_string(), 40)]);
    assert!(
        store.receiver_leases().unwrap().is_empty(),
        "idle receivers are held by no one"
    );
}

/// w1's lease on a receiver ends mid-batch and w2 takes the receiver over,
/// sending what was still pending again; w1 can then neither mark nor renew.
fn an_ended_receiver_lease_is_taken_over_and_the_late_sender_writes_nothing(db: &Db) {
    let mut store = db.open();
    let hook = HOOKS[0];
    let seqs = events(&mut store, 3, &[hook]);
    let (w1, w2) = ("host:1:webhooks", "host:2:webhooks");
    let first = store.claim_deliveries(hook, w1, 1.0, 2).unwrap().unwrap();
    let taken: Vec<i64> = first.iter().map(|d| d.event.seq).collect();
    assert_eq!(taken, seqs[..2]);
    assert_eq!(
        store.claim_deliveries(hook, w2, 30.0, 10).unwrap(),
        None,
        "w1 holds it"
    );
    assert!(store.mark_delivered_leased(seqs[0], hook, w1, 1.0).unwrap());
    assert_eq!(
        store.claim_deliveries(hook, w2, 30.0, 10).unwrap(),
        None,
        "renewed by the mark"
    );
    std::thread::sleep(Duration::from_millis(1300));
    // w1 stopped (killed while sending the second): w2 takes over and sends it again.
    let again = store.claim_deliveries(hook, w2, 30.0, 10).unwrap().unwrap();
    let again: Vec<i64> = again.iter().map(|d| d.event.seq).collect();
    assert_eq!(again, seqs[1..]);
    assert!(!store
        .mark_delivered_leased(seqs[1], hook, w1, 30.0)
        .unwrap());
    assert!(!store
        .mark_failed_leased(seqs[1], hook, w1, "late", None, 30.0)
        .unwrap());
    assert!(!store.renew_receiver(hook, w1, 30.0).unwrap());
    assert!(!store.release_receiver(hook, w1).unwrap());
    let held = store.receiver_leases().unwrap();
    assert_eq!((held.len(), held[0].worker.as_str()), (1, w2));
    assert!(store.renew_receiver(hook, w2, 30.0).unwrap());
    for seq in &seqs[1..] {
        assert!(store.mark_delivered_leased(*seq, hook, w2, 30.0).unwrap());
    }
    assert!(
        !store
            .mark_delivered_leased(seqs[1], hook, w2, 30.0)
            .unwrap(),
        "marked once"
    );
    assert_eq!(
        store.claim_deliveries(hook, w2, 30.0, 10).unwrap(),
        Some(vec![])
    );
    assert!(store.receiver_leases().unwrap().is_empty());
    let want: Vec<(i64, String, i64, Option<String>)> = seqs
        .iter()
        .enumerate()
        .map(|(k, seq)| {
            let by = if k == 0 { w1 } else { w2 };
            (*seq, "delivered".to_string(), 1, Some(by.to_string()))
        })
        .collect();
    assert_eq!(
        rows(&mut store, hook),
        want,
        "each delivery marked once, by its holder"
    );
}

/// A failed attempt keeps the receiver's lease until the retry comes due, so
/// no other sender sends its later events meanwhile; then either may take
/// it, and the retry goes behind what came due in the meantime. A delivery
/// given up is `dead` and never claimed again.
fn a_failed_attempt_pauses_the_receiver_for_every_sender(db: &Db) {
    let mut store = db.open();
    let hook = HOOKS[1];
    let seqs = events(&mut store, 2, &[hook]);
    let (w1, w2) = ("host:1:webhooks", "host:2:webhooks");
    let batch = store.claim_deliveries(hook, w1, 30.0, 10).unwrap().unwrap();
    assert_eq!(batch.len(), 2);
    let retry_at =
        format_time(time::OffsetDateTime::now_utc() + time::Duration::milliseconds(1500));
    assert!(store
        .mark_failed_leased(seqs[0], hook, w1, "503", Some(&retry_at), 0.1)
        .unwrap());
    let held = store.receiver_leases().unwrap();
    assert!(held[0].until >= retry_at, "held until the retry: {held:?}");
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(
        store.claim_deliveries(hook, w2, 30.0, 10).unwrap(),
        None,
        "the receiver is paused for everyone"
    );
    std::thread::sleep(Duration::from_millis(1500));
    let next = store.claim_deliveries(hook, w2, 30.0, 10).unwrap().unwrap();
    let next: Vec<(i64, i64)> = next.iter().map(|d| (d.event.seq, d.attempts)).collect();
    assert_eq!(next, [(seqs[1], 0), (seqs[0], 1)]);
    assert!(store
        .mark_delivered_leased(seqs[1], hook, w2, 30.0)
        .unwrap());
    assert!(store
        .mark_failed_leased(seqs[0], hook, w2, "410", None, 30.0)
        .unwrap());
    assert_eq!(
        store.claim_deliveries(hook, w1, 30.0, 10).unwrap(),
        None,
        "w2 holds it"
    );
    // w2 finds nothing due and lets go; a dead delivery is never claimed again.
    assert_eq!(
        store.claim_deliveries(hook, w2, 30.0, 10).unwrap(),
        Some(vec![])
    );
    assert_eq!(
        store.claim_deliveries(hook, w1, 30.0, 10).unwrap(),
        Some(vec![])
    );
    let mut counts = store.delivery_counts().unwrap();
    counts.sort();
    assert_eq!(
        counts,
        [("dead".to_string(), 1), ("delivered".to_string(), 1)]
    );
    let states: Vec<(String, i64)> = rows(&mut store, hook)
        .into_iter()
        .map(|(_, state, attempts, _)| (state, attempts))
        .collect();
    assert_eq!(
        states,
        [("dead".to_string(), 2), ("delivered".to_string(), 1)]
    );
}

on_both!(
    racing_senders_never_share_a_receiver_and_mark_each_delivery_once,
    an_ended_receiver_lease_is_taken_over_and_the_late_sender_writes_nothing,
    a_failed_attempt_pauses_the_receiver_for_every_sender,
);
