//! The store's test suite, run on both backends: every test is a function of
//! a [`Db`], and [`on_both!`] makes two tests of it, `NAME::sqlite` (a fresh
//! file) and `NAME::postgres` (a fresh database on the server
//! `SCAN2TWIN_TEST_PG_URL` names, see [`crate::testing`]). Without that
//! variable the PostgreSQL variant prints "skipped: SCAN2TWIN_TEST_PG_URL not
//! set" (past the harness's capture) and returns; under CI it fails instead,
//! since CI always starts a server (`scripts/postgres run -- …`).

use super::NewVersion;
use super::*;
use crate::testing::TestDatabase;
use scan2twin_geom::layout::{Change, ChangeKind, Layout, Placement, Pose, Status};

mod concurrency;
mod delivery_leases;
mod fixture;
mod job_leases;
mod leases;
mod plans;
mod sites;

/// One backend's fresh store for a test.
pub(super) struct Db {
    url: StoreUrl,
    _dir: Option<tempfile::TempDir>,
    _pg: Option<TestDatabase>,
    /// The test's name, for the databases `fresh` makes.
    name: String,
}

impl Db {
    pub(super) fn sqlite(name: &str) -> Db {
        let dir = tempfile::tempdir().unwrap();
        Db {
            url: StoreUrl::Sqlite(dir.path().join("twin.sqlite")),
            _dir: Some(dir),
            _pg: None,
            name: name.into(),
        }
    }

    /// `None` (the skip line printed) without a test server.
    pub(super) fn postgres(name: &str) -> Option<Db> {
        let pg = TestDatabase::create(name).unwrap()?;
        Some(Db {
            url: pg.url().clone(),
            _pg: Some(pg),
            _dir: None,
            name: name.into(),
        })
    }

    /// Another new, empty store on the same backend (`None`: no test server).
    pub(super) fn fresh(&self, tag: &str) -> Option<Db> {
        let name = format!("{}_{tag}", self.name);
        match self.url {
            StoreUrl::Sqlite(_) => Some(Db::sqlite(&name)),
            StoreUrl::Postgres(_) => Db::postgres(&name),
        }
    }

    /// A handle on this test's store (each call a new connection).
    pub(super) fn open(&self) -> Store {
        Store::open_url(&self.url).unwrap()
    }
}

/// `NAME::sqlite` and `NAME::postgres`, each calling `NAME(&Db)`.
macro_rules! on_both {
    ($($name:ident),* $(,)?) => {$(
        mod $name {
            #[test]
            fn sqlite() {
                super::$name(&super::Db::sqlite(stringify!($name)));
            }
            #[test]
            fn postgres() {
                if let Some(db) = super::Db::postgres(concat!(stringify!($name), "::postgres")) {
                    super::$name(&db);
                }
            }
        }
    )*};
}
pub(super) use on_both;

on_both!(
    the_queue_hands_out_scans_in_arrival_order_once,
    a_committed_scan_is_a_version_with_history_changes_and_events,
    three_openers_of_a_new_store_all_get_it,
    a_damaged_scan_row_is_an_error_naming_the_row_and_value,
    a_stale_edit_is_refused_and_a_scan_keeps_the_edits_made_while_it_ran,
    a_layout_reads_back_bit_for_bit,
    a_newer_schema_is_refused_by_name,
);

fn layout(facilities: &[(&str, f64)]) -> Layout {
    Layout {
        placements: facilities
            .iter()
            .map(|(id, x)| {
                let pose = Pose::from_rows(&[
                    [1.0, 0.0, 0.0, *x],
                    [0.0, 1.0, 0.0, 0.0],
                    [0.0, 0.0, 1.0, 0.0],
                    [0.0, 0.0, 0.0, 1.0],
                ]);
                Placement::new(
                    id.to_string(),
                    "conveyor".into(),
                    Status::Placed,
                    &pose,
                    [2.0, 1.0, 1.0],
                )
            })
            .collect(),
        ..Default::default()
    }
}

/// A scan's version of `l`: no changes, no note, by no one.
fn scan_version(l: &Layout) -> NewVersion<'_> {
    NewVersion {
        layout: l,
        changes: &[],
        kind: "scan",
        note: None,
        by: None,
    }
}

/// Commits scan `id` on `s` as a version of `l` made against `base` (no
/// timings, no changes); the version and its events.
fn commit(
    s: &mut SiteStore<'_>,
    id: &str,
    base: Option<i64>,
    l: &Layout,
) -> (i64, Vec<StoredEvent>) {
    s.commit_scan(
        id,
        &serde_json::json!({}),
        base,
        scan_version(l),
        &no_webhooks,
    )
    .unwrap()
}

/// The row of facility `id` among the site's facilities (panics when absent).
fn facility_row(s: &mut SiteStore<'_>, id: &str) -> FacilityRow {
    s.facilities()
        .unwrap()
        .into_iter()
        .find(|f| f.id == id)
        .unwrap()
}

fn no_webhooks(_: &str, _: Option<&Change>) -> Vec<String> {
    vec!["hook".into()]
}

fn the_queue_hands_out_scans_in_arrival_order_once(db: &Db) {
    let mut s_store = db.open();
    let mut s = s_store.site(DEFAULT_SITE);
    let a = s
        .insert_scan("a.ply", "inbox", 10, |id| format!("scans/{id}/a.ply"))
        .unwrap();
    let b = s
        .insert_scan("b.ply", "inbox", 10, |id| format!("scans/{id}/b.ply"))
        .unwrap();
    assert_eq!((a.id.as_str(), b.id.as_str()), ("S-000001", "S-000002"));
    assert_eq!(
        s.claim_next().unwrap(),
        None,
        "receiving scans are not queued yet"
    );
    s.mark_queued(&b.id).unwrap();
    s.mark_queued(&a.id).unwrap();
    assert_eq!(s.claim_next().unwrap().unwrap().id, "S-000001");
    assert_eq!(s.requeue_interrupted().unwrap(), 1);
    let again = s.claim_next().unwrap().unwrap();
    assert_eq!((again.id.as_str(), again.attempts), ("S-000001", 2));
    assert_eq!(s.claim_next().unwrap().unwrap().id, "S-000002");
    assert_eq!(s.claim_next().unwrap(), None);
}

fn a_committed_scan_is_a_version_with_history_changes_and_events(db: &Db) {
    let mut s_store = db.open();
    let mut s = s_store.site(DEFAULT_SITE);
    let scan = s
        .insert_scan("a.ply", "inbox", 10, |id| id.to_string())
        .unwrap();
    s.mark_queued(&scan.id).unwrap();
    s.claim_next().unwrap();
    let first = layout(&[("F-0001", 1.0), ("F-0002", 5.0)]);
    let (v1, events) = commit(&mut s, &scan.id, None, &first);
    assert_eq!((v1, events.len()), (1, 1));
    let second = layout(&[("F-0001", 2.0)]);
    let changes = vec![
        Change {
            kind: ChangeKind::Moved,
            facility: "F-0001".into(),
            model: "conveyor".into(),
            model_before: None,
            translation_m: Some(1.0),
            rotation_deg: Some(0.0),
            before: None,
            after: None,
        },
        Change {
            kind: ChangeKind::Removed,
            facility: "F-0002".into(),
            model: "conveyor".into(),
            model_before: None,
            translation_m: None,
            rotation_deg: None,
            before: None,
            after: None,
        },
    ];
    let scan2 = s
        .insert_scan("b.ply", "inbox", 10, |id| id.to_string())
        .unwrap();
    let (v2, events) = s
        .commit_scan(
            &scan2.id,
            &serde_json::json!({}),
            Some(v1),
            NewVersion {
                layout: &second,
                changes: &changes,
                kind: "scan",
                note: None,
                by: None,
            },
            &no_webhooks,
        )
        .unwrap();
    assert_eq!((v2, events.len()), (2, 3));
    assert_eq!(s.current_layout().unwrap().unwrap().1, second);
    assert_eq!(s.layout_of_scan(&scan.id).unwrap().unwrap().1, first);
    let history = s.facility_history("F-0001").unwrap().unwrap();
    assert_eq!(history.len(), 2);
    assert_eq!(s.facility_history("F-9999").unwrap(), None);
    let removed = facility_row(&mut s, "F-0002");
    assert_eq!(removed.removed_version, Some(2));
    assert_eq!(
        s.changes_since("1970-01-01T00:00:00.000Z").unwrap().len(),
        2
    );
    assert_eq!(s.counts().unwrap(), (2, 2, 2));
    assert_eq!(s.due_deliveries(100).unwrap().len(), 4);
    let body: serde_json::Value = serde_json::from_str(&events[1].body).unwrap();
    assert_eq!(body["type"], "change");
    assert_eq!(body["change"]["kind"], "moved");
    assert_eq!(body["scan"], "S-000002");
}

#[test]
fn times_in_any_offset_normalise_to_utc_milliseconds() {
    assert_eq!(
        normalise_time("2026-12-16T15:00:00+02:00").as_deref(),
        Some("2026-12-16T13:00:00.000Z")
    );
    assert_eq!(normalise_time("yesterday"), None);
    assert_eq!(now_rfc3339().len(), 24);
}

/// Three processes opening a new store at once all get it (its migrations
/// run once): a new SQLite file, or a new PostgreSQL database.
fn three_openers_of_a_new_store_all_get_it(db: &Db) {
    let rounds = if matches!(db.url, StoreUrl::Sqlite(_)) {
        20
    } else {
        5
    };
    for round in 0..rounds {
        let fresh = db.fresh(&format!("openers_{round}"));
        let Some(fresh) = fresh else { return };
        let openers: Vec<_> = (0..3)
            .map(|_| {
                let url = fresh.url.clone();
                std::thread::spawn(move || {
                    Store::open_url(&url).map(|_| ()).map_err(|e| e.to_string())
                })
            })
            .collect();
        for o in openers {
            let opened = o.join().unwrap();
            assert!(opened.is_ok(), "round {round}: {opened:?}");
        }
    }
}

fn a_damaged_scan_row_is_an_error_naming_the_row_and_value(db: &Db) {
    let mut s_store = db.open();
    let mut s = s_store.site(DEFAULT_SITE);
    let a = s
        .insert_scan("a.ply", "inbox", 10, |id| format!("scans/{id}/a.ply"))
        .unwrap();
    s.execute_raw(
        "UPDATE scans SET status = 'weird' WHERE id = ?1",
        &[a.id.as_str()],
    )
    .unwrap();
    let err = s.scan(&a.id).unwrap_err().to_string();
    assert!(err.contains(&a.id) && err.contains("weird"), "{err}");
    let damage = s.execute_raw(
        "UPDATE scans SET status = 'done', timings = 'not json' WHERE id = ?1",
        &[a.id.as_str()],
    );
    if s.backend_name() == "postgres" {
        // jsonb refuses what is not JSON: the damage cannot be stored at all.
        let err = damage.unwrap_err().to_string();
        assert!(err.contains("json"), "{err}");
        return;
    }
    damage.unwrap();
    let err = s.scan(&a.id).unwrap_err().to_string();
    assert!(err.contains("timings") && err.contains("not json"), "{err}");
}

/// Issue 31: an edit built on a stale version is refused; a scan processed
/// against version 1 while a person named and confirmed a facility in version 2
/// keeps both; who did it is in the version, the change and the audit trail.
fn a_stale_edit_is_refused_and_a_scan_keeps_the_edits_made_while_it_ran(db: &Db) {
    let mut s_store = db.open();
    let mut s = s_store.site(DEFAULT_SITE);
    let scan = s
        .insert_scan("a.ply", "inbox", 10, |id| id.to_string())
        .unwrap();
    let first = layout(&[("F-0001", 1.0), ("F-0002", 5.0)]);
    let (v1, _) = commit(&mut s, &scan.id, None, &first);
    let mut edited = first.clone();
    edited.placements[0].name = Some("press-A".into());
    edited.placements[0].confirmed = true;
    let change = Change {
        kind: ChangeKind::Manual,
        facility: "F-0001".into(),
        model: "conveyor".into(),
        model_before: None,
        translation_m: Some(0.0),
        rotation_deg: Some(0.0),
        before: None,
        after: None,
    };
    let manual = NewVersion {
        layout: &edited,
        changes: std::slice::from_ref(&change),
        kind: "manual",
        note: None,
        by: Some("planner-anna"),
    };
    let (v2, events) = s
        .commit_manual(manual, Some(v1), "facility_edit", &no_webhooks)
        .unwrap();
    assert!(
        events[0].body.contains("\"by\":\"planner-anna\""),
        "{}",
        events[0].body
    );
    let stale = s.commit_manual(manual, Some(v1), "facility_edit", &no_webhooks);
    assert!(
        matches!(
            stale,
            Err(crate::Error::Stale {
                expected: 1,
                current: Some(2)
            })
        ),
        "{stale:?}"
    );
    // The scan started on v1 and saw F-0001 moved and F-0002 gone.
    let scan2 = s
        .insert_scan("b.ply", "inbox", 10, |id| id.to_string())
        .unwrap();
    let second = layout(&[("F-0001", 2.0)]);
    let (v3, _) = commit(&mut s, &scan2.id, Some(v1), &second);
    let (info, now) = s.current_layout().unwrap().unwrap();
    assert_eq!((v2, v3, info.version), (2, 3, 3));
    let p = &now.placements[0];
    assert_eq!((p.name.as_deref(), p.confirmed), (Some("press-A"), true));
    assert!(
        (p.world_from_model[0][3] - 2.0).abs() < 1e-12,
        "the scan's pose"
    );
    assert_eq!(info.note.as_deref(), Some("rebased onto manual edits v2"));
    let history = s.facility_history("F-0001").unwrap().unwrap();
    assert_eq!(history[1].version.by.as_deref(), Some("planner-anna"));
    let changes = s.changes_since("0000").unwrap();
    assert_eq!(changes[0].by.as_deref(), Some("planner-anna"));
    let audit = s.audit_since("0000").unwrap();
    assert_eq!(audit.len(), 1);
    assert_eq!(
        (
            audit[0].action.as_str(),
            audit[0].target.as_str(),
            audit[0].by.as_deref()
        ),
        ("facility_edit", "F-0001", Some("planner-anna"))
    );
}

/// Poses and figures that JSON could round badly (thirds, tiny and huge
/// numbers, negative zero's sign aside) read back exactly: PostgreSQL's jsonb
/// respells numbers, and nothing may move by a bit.
fn a_layout_reads_back_bit_for_bit(db: &Db) {
    let mut s_store = db.open();
    let mut s = s_store.site(DEFAULT_SITE);
    let scan = s
        .insert_scan("a.ply", "inbox", 10, |id| id.to_string())
        .unwrap();
    let mut l = layout(&[("F-0001", 1.0 / 3.0), ("F-0002", 612_345.678_901_234_5)]);
    l.placements[0].world_from_model[0][1] = 1e-13 * std::f64::consts::PI;
    l.placements[0].rmse_m = 0.1 + 0.2;
    l.placements[1].world_from_model[1][3] = 5_432_109.876_543_21;
    l.placements[1].fitness = 2.0f64.sqrt() / 7.0;
    l.placements[1].world_from_model[2][3] = -1.234_567_890_123_456_7e-7;
    s.commit_scan(
        &scan.id,
        &serde_json::json!({"total": 1.0 / 7.0}),
        None,
        scan_version(&l),
        &no_webhooks,
    )
    .unwrap();
    let (_, back) = s.current_layout().unwrap().unwrap();
    assert_eq!(back, l);
    let history = s.facility_history("F-0002").unwrap().unwrap();
    assert_eq!(history[0].placement, l.placements[1]);
    let timings = s.scan(&scan.id).unwrap().timings.unwrap();
    assert_eq!(timings["total"].as_f64(), Some(1.0 / 7.0));
}

/// A store whose schema a newer scan2twin wrote is refused, naming both versions.
fn a_newer_schema_is_refused_by_name(db: &Db) {
    let mut s_store = db.open();
    let mut s = s_store.site(DEFAULT_SITE);
    match s.backend_name() {
        "sqlite" => s.execute_raw("PRAGMA user_version = 99", &[]),
        _ => s.execute_raw("UPDATE scan2twin_schema SET version = 99", &[]),
    }
    .unwrap();
    drop(s_store);
    let err = Store::open_url(&db.url).unwrap_err().to_string();
    assert!(
        err.contains("schema version 99") && err.contains("upgrade"),
        "{err}"
    );
}
