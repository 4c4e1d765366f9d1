//! Two sites in one store: each site's versions, facilities, changes, events,
//! audit rows, plans and queue are its own, while ids stay unique across them.

use super::{commit, layout, no_webhooks, on_both, scan_version, Db};
use crate::{NewPlan, Store};

const A: &str = "augsburg-hall-3";
const B: &str = "pilsen";

/// A scan of `site`, queued.
fn queued(store: &mut Store, site: &str, name: &str) -> String {
    let row = store
        .site(site)
        .insert_scan(name, "inbox", 1, |id| id.into())
        .unwrap();
    assert_eq!(row.site, site);
    store.mark_queued(&row.id).unwrap();
    row.id
}

fn two_sites_keep_their_versions_events_and_queues_apart(db: &Db) {
    let mut store = db.open();
    let a1 = queued(&mut store, A, "a1.ply");
    let b1 = queued(&mut store, B, "b1.ply");
    let a2 = queued(&mut store, A, "a2.ply");
    // Queues: each site hands out only its own scans, in its arrival order.
    assert_eq!(store.site(A).queue_depth().unwrap(), 2);
    assert_eq!(store.site(B).queue_depth().unwrap(), 1);
    assert_eq!(store.total_queue_depth().unwrap(), 3);
    let ids = |rows: Vec<crate::ScanRow>| rows.into_iter().map(|r| r.id).collect::<Vec<_>>();
    assert_eq!(
        ids(store.site(A).scans().unwrap()),
        [a1.clone(), a2.clone()]
    );
    assert_eq!(
        ids(store.site(B).scans().unwrap()),
        std::slice::from_ref(&b1)
    );
    assert!(
        store.site(B).scan(&a1).is_err(),
        "another site's scan is not found"
    );
    assert_eq!(store.site(B).claim_next().unwrap().unwrap().id, b1);
    assert_eq!(store.site(B).claim_next().unwrap(), None);
    let any = store.claim_any().unwrap().unwrap();
    assert_eq!((any.id.as_str(), any.site.as_str()), (a1.as_str(), A));

    // Versions and facilities: the same facility id at both sites, each its own.
    let at_a = layout(&[("F-0001", 1.0), ("F-0002", 4.0)]);
    let at_b = layout(&[("F-0001", 9.0)]);
    let (va, events_a) = commit(&mut store.site(A), &a1, None, &at_a);
    let (vb, events_b) = commit(&mut store.site(B), &b1, None, &at_b);
    assert!(vb > va, "version numbers are one sequence for every site");
    let err = store
        .site(B)
        .commit_scan(
            &a2,
            &serde_json::json!({}),
            None,
            scan_version(&at_b),
            &no_webhooks,
        )
        .unwrap_err();
    assert!(err.to_string().contains("site pilsen"), "{err}");
    let (info, now) = store.site(A).current_layout().unwrap().unwrap();
    assert_eq!((info.version, now.placements.len()), (va, 2));
    let (info, now) = store.site(B).current_layout().unwrap().unwrap();
    assert_eq!((info.version, now.placements.len()), (vb, 1));
    assert!((now.placements[0].world_from_model[0][3] - 9.0).abs() < 1e-12);
    assert_eq!(store.site(A).versions().unwrap().len(), 1);
    assert!(store.site(A).layout_version(vb).unwrap().is_none());
    assert_eq!(store.site(A).facilities().unwrap().len(), 2);
    assert_eq!(store.site(B).facilities().unwrap().len(), 1);
    let history = store.site(B).facility_history("F-0001").unwrap().unwrap();
    assert_eq!(history.len(), 1, "only site B's F-0001");
    assert!(store.site("elsewhere").current_layout().unwrap().is_none());

    // Events: the site in the row and in the body; each site's own stream.
    for (events, site) in [(&events_a, A), (&events_b, B)] {
        let body: serde_json::Value = serde_json::from_str(&events[0].body).unwrap();
        assert_eq!(
            (events[0].site.as_str(), body["site"].as_str()),
            (site, Some(site))
        );
    }
    store.site(B).record_event("overdue", None, &[]).unwrap();
    let kinds =
        |events: Vec<crate::StoredEvent>| events.into_iter().map(|e| e.kind).collect::<Vec<_>>();
    assert_eq!(
        kinds(store.site(A).events_after(0, 100).unwrap()),
        ["scan_done"]
    );
    assert_eq!(
        kinds(store.site(B).events_after(0, 100).unwrap()),
        ["scan_done", "overdue"]
    );
    assert_eq!(store.all_events_after(0, 100).unwrap().len(), 3);
    assert!(store.site(A).last_event_of("overdue").unwrap().is_none());

    // Audit rows and plans.
    store
        .site(A)
        .record_audit(
            Some("anna"),
            "scan_upload",
            &a2,
            &serde_json::json!({}),
            &[],
        )
        .unwrap();
    assert_eq!(store.site(A).audit_since("0000").unwrap().len(), 1);
    assert!(store.site(B).audit_since("0000").unwrap().is_empty());
    let new = NewPlan {
        name: "hall B plan",
        format: "layout",
        unit: "m",
        file_name: "b.json",
        bytes: 2,
        sha256: "00",
        facilities: 0,
        by: None,
    };
    let plan = store
        .site(B)
        .insert_plan(&new, &serde_json::json!([]))
        .unwrap();
    assert_eq!(store.site(B).plans().unwrap().len(), 1);
    assert!(store.site(A).plans().unwrap().is_empty());
    assert!(store
        .site(A)
        .plan::<serde_json::Value>(plan.id)
        .unwrap()
        .is_none());
    assert_eq!(store.stored_sites().unwrap(), [A, B]);
}

on_both!(two_sites_keep_their_versions_events_and_queues_apart);
