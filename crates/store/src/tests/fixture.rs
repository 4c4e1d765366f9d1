//! A twin.sqlite written by main at a0da4da (schema 2, before the store knew
//! PostgreSQL; crates/store/tests/data/README.md says how it was made) opens
//! with every row intact, and the store carries on where it stopped. Its
//! migration to sites (schema 4) gives every old row the site `default`; a
//! second site then starts beside it with nothing of the old site's.

use std::path::PathBuf;

use super::{commit, facility_row, layout, Store, DEFAULT_SITE};

fn fixture_copy() -> (tempfile::TempDir, PathBuf) {
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/twin-a0da4da.sqlite");
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("twin.sqlite");
    std::fs::copy(&src, &db).unwrap();
    (dir, db)
}

#[test]
fn a_store_written_by_a0da4da_opens_with_its_data() {
    let (_dir, db) = fixture_copy();
    let mut s_store = Store::open(&db).unwrap();
    let mut s = s_store.site(DEFAULT_SITE);
    let statuses: Vec<(String, String, i64)> = s
        .scans()
        .unwrap()
        .into_iter()
        .map(|r| (r.id, r.status.as_str().to_string(), r.attempts))
        .collect();
    let want = [
        ("S-000001", "done", 1),
        ("S-000002", "done", 1),
        ("S-000003", "failed", 1),
        ("S-000004", "queued", 0),
    ];
    let want: Vec<(String, String, i64)> = want
        .iter()
        .map(|(a, b, c)| (a.to_string(), b.to_string(), *c))
        .collect();
    assert_eq!(statuses, want);
    let first = s.scan("S-000001").unwrap();
    assert_eq!(first.timings.unwrap()["total"].as_f64(), Some(2.25));
    let failed = s.scan("S-000003").unwrap();
    assert_eq!(failed.path, "quarantine/broken.ply");
    assert_eq!(s.counts().unwrap(), (4, 3, 3));
    let versions = s.versions().unwrap();
    assert_eq!(versions[1].by.as_deref(), Some("planner-anna"));
    assert_eq!(
        versions[2].note.as_deref(),
        Some("rebased onto manual edits v2")
    );
    let (info, now) = s.current_layout().unwrap().unwrap();
    assert_eq!(info.version, 3);
    let p = &now.placements[0];
    assert_eq!(
        (p.facility.as_str(), p.name.as_deref(), p.confirmed),
        ("F-0001", Some("belt A"), true)
    );
    assert!((p.world_from_model[0][3] - 1.8).abs() < 1e-12);
    let gone = facility_row(&mut s, "F-0002");
    assert_eq!(gone.removed_version, Some(3));
    assert_eq!(s.facility_history("F-0001").unwrap().unwrap().len(), 3);
    assert_eq!(s.changes_since("0000").unwrap().len(), 3);
    assert_eq!(s.audit_since("0000").unwrap().len(), 2);
    assert_eq!(s.last_event_seq().unwrap(), 7);
    let deliveries = s.delivery_counts().unwrap();
    let deliveries: Vec<(&str, i64)> = deliveries.iter().map(|(k, n)| (k.as_str(), *n)).collect();
    assert_eq!(deliveries, [("dead", 1), ("delivered", 1), ("pending", 3)]);
    assert_eq!(s.model_use("press").unwrap().versions, 2);
    // Sites (schema 4): every row of the old store is the default site's.
    assert_eq!(s_store.stored_sites().unwrap(), [DEFAULT_SITE]);
    let mut s = s_store.site(DEFAULT_SITE);
    assert!(s.scans().unwrap().iter().all(|r| r.site == DEFAULT_SITE));
    let events = s.events_after(0, 100).unwrap();
    assert_eq!(events.len(), 7);
    assert!(events.iter().all(|e| e.site == DEFAULT_SITE));
    assert_eq!(s.facilities().unwrap().len(), 2);
    assert!(s_store.site("pilsen").current_layout().unwrap().is_none());
    assert!(s_store.site("pilsen").facilities().unwrap().is_empty());
    // Leases (schemas 5 and 6): the old outbox's pending deliveries are sent
    // under a receiver's lease like new ones; no job is held.
    let pending = s_store.due_deliveries(100).unwrap();
    assert_eq!(pending.len(), 3, "{pending:?}");
    let hook = pending[0].webhook.clone();
    let taken = s_store
        .claim_deliveries(&hook, "host:1:webhooks", 30.0, 100)
        .unwrap()
        .unwrap();
    assert_eq!(taken[0], pending[0]);
    assert!(s_store
        .mark_delivered_leased(taken[0].event.seq, &hook, "host:1:webhooks", 30.0)
        .unwrap());
    assert!(s_store.job_leases().unwrap().is_empty());
}

#[test]
fn the_a0da4da_store_carries_on_where_it_stopped() {
    let (_dir, db) = fixture_copy();
    let mut s_store = Store::open(&db).unwrap();
    let mut s = s_store.site(DEFAULT_SITE);
    let next = s.claim_next().unwrap().unwrap();
    assert_eq!(next.id, "S-000004");
    let l = layout(&[("F-0001", 1.9)]);
    let (version, events) = commit(&mut s, &next.id, Some(3), &l);
    assert_eq!((version, events[0].id.as_str()), (4, "E-00000008"));
    let added = s
        .insert_scan("new.ply", "inbox", 1, |id| id.into())
        .unwrap();
    assert_eq!(added.id, "S-000005");
    let (entry, _) = s
        .record_audit(
            Some("x"),
            "scan_upload",
            &added.id,
            &serde_json::json!({}),
            &[],
        )
        .unwrap();
    assert_eq!(entry.seq, 3);
    drop(s_store);
    // Reopened, nothing is migrated again and the new rows are there.
    let mut s_store = Store::open(&db).unwrap();
    let mut s = s_store.site(DEFAULT_SITE);
    assert_eq!(s.counts().unwrap(), (5, 4, 3));
    // Another site starts empty beside the old one: its facility ids begin again.
    let mut other = s_store.site("pilsen");
    let scan = other
        .insert_scan("p.ply", "inbox", 1, |id| id.into())
        .unwrap();
    assert_eq!(
        (scan.id.as_str(), scan.site.as_str()),
        ("S-000006", "pilsen")
    );
    other.mark_queued(&scan.id).unwrap();
    other.claim_next().unwrap().unwrap();
    let l = layout(&[("F-0001", 0.5)]);
    let (version, _) = commit(&mut other, &scan.id, None, &l);
    assert_eq!(version, 5);
    assert_eq!(other.facilities().unwrap().len(), 1);
    let (v, _) = s_store
        .site(DEFAULT_SITE)
        .current_layout()
        .unwrap()
        .unwrap();
    assert_eq!(v.version, 4, "the default site's layout is untouched");
}
