//! Planned layouts on both backends: stored with their header, listed, read
//! back exactly (floats bit for bit, also through PostgreSQL's `jsonb`),
//! removed, and ids never handed out twice.

use serde::{Deserialize, Serialize};

use super::{on_both, Db};
use crate::{NewPlan, Store, DEFAULT_SITE};

/// A stand-in for the export crate's plan: the store keeps any JSON type.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Planned {
    facilities: Vec<(Option<String>, String, [f64; 3])>,
}

fn planned(k: usize) -> Planned {
    Planned {
        facilities: (0..k)
            .map(|i| {
                let id = (i % 2 == 0).then(|| format!("F-{:04}", i + 1));
                // Values with no short decimal form, to catch any respelling.
                let x = 0.1 + 0.2 * i as f64 + 1e-17;
                (id, format!("model_{i}"), [x, -x / 3.0, 1.0 / 7.0])
            })
            .collect(),
    }
}

fn new_plan<'a>(name: &'a str, by: Option<&'a str>, facilities: i64) -> NewPlan<'a> {
    NewPlan {
        name,
        format: "vistable",
        unit: "mm",
        file_name: "hall-a.xlsx",
        bytes: 4096,
        sha256: "ab12",
        facilities,
        by,
    }
}

fn a_plan_is_stored_listed_read_back_exactly_and_removed(db: &Db) {
    let mut s_store = db.open();
    let mut s = s_store.site(DEFAULT_SITE);
    assert!(s.plans().unwrap().is_empty());
    let first = s
        .insert_plan(
            &new_plan("hall A 2026", Some("planner-anna"), 3),
            &planned(3),
        )
        .unwrap();
    let second = s
        .insert_plan(&new_plan("hall A 2027", None, 5), &planned(5))
        .unwrap();
    assert!(second.id > first.id, "{first:?} {second:?}");
    assert_eq!(first.name, "hall A 2026");
    assert_eq!(first.by.as_deref(), Some("planner-anna"));
    assert_eq!(
        (first.format.as_str(), first.unit.as_str(), first.bytes),
        ("vistable", "mm", 4096)
    );
    assert!(crate::normalise_time(&first.uploaded_at).is_some());
    // Another handle (a new connection) sees the same.
    let mut other_store = db.open();
    let mut other = other_store.site(DEFAULT_SITE);
    assert_eq!(other.plans().unwrap(), vec![first.clone(), second.clone()]);
    let (info, back): (_, Planned) = other.plan(second.id).unwrap().unwrap();
    assert_eq!(info, second);
    assert_eq!(back, planned(5), "the plan reads back bit for bit");
    assert!(other.plan::<Planned>(second.id + 100).unwrap().is_none());
    assert_eq!(s.delete_plan(first.id).unwrap(), Some(first.clone()));
    assert_eq!(s.delete_plan(first.id).unwrap(), None);
    assert_eq!(s.plans().unwrap(), vec![second.clone()]);
    // A removed plan's id is not handed out again.
    let third = s
        .insert_plan(&new_plan("again", None, 1), &planned(1))
        .unwrap();
    assert!(third.id > second.id, "{third:?}");
}

/// A stored plan that is not the JSON the caller asks for is an error naming
/// the plan, never a default.
fn a_plan_that_does_not_read_as_the_type_is_an_error_naming_it(db: &Db) {
    let mut s_store = db.open();
    let mut s = s_store.site(DEFAULT_SITE);
    let info = s
        .insert_plan(&new_plan("odd", None, 0), &serde_json::json!({"other": 1}))
        .unwrap();
    let err = s.plan::<Planned>(info.id).unwrap_err().to_string();
    assert!(
        err.contains(&format!("plan {}", info.id)) && err.contains("facilities"),
        "{err}"
    );
    drop(s_store);
    // And the store still opens (the migration ran once).
    Store::open_url(&db.url).unwrap();
}

on_both!(
    a_plan_is_stored_listed_read_back_exactly_and_removed,
    a_plan_that_does_not_read_as_the_type_is_an_error_naming_it,
);
