//! Writing layout versions: a processed scan ([`Store::commit_scan`]) and a
//! person's edit ([`Store::commit_manual`]), each in one transaction with its
//! placements, changes, events and audit rows.
//!
//! Optimistic concurrency (issue 31): an edit names the version it was built
//! on and is refused ([`Error::Stale`]) when another version was committed
//! since; a scan names the version it started from and, when people edited the
//! layout while it was processed, their edits are carried onto its result
//! ([`super::rebase`]) inside the same transaction, so neither side's work is
//! lost and nothing can slip between the check and the write.

use serde::Serialize;

use super::audit::insert_audit;
use super::events::{insert_event, insert_event_with, StoredEvent};
use super::layouts::layout_text_in;
use super::rebase::{rebase, Rebased, Touched};
use super::sql::{args, Conn, Value};
use super::{now_rfc3339, to_json, to_json_value, Error, Result, SiteStore};
use scan2twin_geom::layout::{Change, Layout};

/// Everything one new layout version writes.
#[derive(Debug, Clone, Copy)]
pub struct NewVersion<'a> {
    pub layout: &'a Layout,
    pub changes: &'a [Change],
    pub kind: &'a str,
    pub note: Option<&'a str>,
    /// The token's name behind a manual version (`None` for a scan).
    pub by: Option<&'a str>,
}

/// The webhooks (by URL) that want an event of a kind, with its change.
pub type WebhooksFor<'a> = &'a dyn Fn(&str, Option<&Change>) -> Vec<String>;

impl SiteStore<'_> {
    /// One processed scan of the site, all or nothing: the scan row `done` with its figures,
    /// the layout version, its placements and changes, and the events
    /// (`scan_done`, one `change` each, one `edit_dropped` per edit the scan
    /// could not keep) with their webhook deliveries. `base_version` is the
    /// version the scan was processed against: manual versions committed after
    /// it are rebased onto the scan's layout. Returns the new version and the
    /// events, for live subscribers.
    pub fn commit_scan(
        &mut self,
        scan_id: &str,
        timings: &serde_json::Value,
        base_version: Option<i64>,
        new: NewVersion<'_>,
        webhooks: WebhooksFor<'_>,
    ) -> Result<(i64, Vec<StoredEvent>)> {
        self.commit_scan_held(None, scan_id, timings, base_version, new, webhooks)
    }

    /// [`SiteStore::commit_scan`]; with `held_by`, refused with
    /// [`Error::LeaseLost`] (nothing written) unless that worker still holds
    /// the scan's lease — checked in the same transaction (`lease.rs`).
    pub(crate) fn commit_scan_held(
        &mut self,
        held_by: Option<&str>,
        scan_id: &str,
        timings: &serde_json::Value,
        base_version: Option<i64>,
        new: NewVersion<'_>,
        webhooks: WebhooksFor<'_>,
    ) -> Result<(i64, Vec<StoredEvent>)> {
        let site = self.site;
        self.store.write(|c| {
            if let Some(worker) = held_by {
                super::lease::check_held(c, scan_id, worker)?;
            }
            let rebased = rebase_since(c, site, base_version, new.layout)?;
            let note = rebased
                .as_ref()
                .map(|(_, r)| r.note())
                .filter(|n| !n.is_empty());
            let written = NewVersion {
                layout: rebased.as_ref().map_or(new.layout, |(l, _)| l),
                note: note.as_deref().or(new.note),
                ..new
            };
            let version = write_version(c, site, Some(scan_id), written)?;
            let updated = c.execute(
                "UPDATE scans SET status = 'done', error = NULL, points = ?2, sha256 = ?3, timings = ?4, version = ?5, finished_at = ?6 WHERE id = ?1 AND site = ?7",
                args![
                    scan_id,
                    new.layout.scan.points as i64,
                    new.layout.scan.sha256.as_str(),
                    Value::Json(timings.to_string()),
                    version,
                    now_rfc3339(),
                    site
                ],
            )?;
            if updated == 0 {
                return Err(Error::NotFound {
                    what: "scan of this site",
                    id: format!("{scan_id} (site {site})"),
                });
            }
            let mut events = write_events(c, site, Some(scan_id), new.changes, webhooks)?;
            if let Some((_, r)) = &rebased {
                let dropped = Dropped {
                    site,
                    scan_id,
                    version,
                };
                events.extend(write_dropped(c, &dropped, &r.dropped, webhooks)?);
            }
            Ok((version, events))
        })
    }

    /// A person's edit: a new version with `manual` changes, their events and
    /// one audit row each (`action`). With `expected_version`, refused with
    /// [`Error::Stale`] unless that is still the newest version.
    pub fn commit_manual(
        &mut self,
        new: NewVersion<'_>,
        expected_version: Option<i64>,
        action: &str,
        webhooks: WebhooksFor<'_>,
    ) -> Result<(i64, Vec<StoredEvent>)> {
        let site = self.site;
        self.store.write(|c| {
            if let Some(expected) = expected_version {
                let current = newest_version(c, site)?;
                if current != Some(expected) {
                    return Err(Error::Stale { expected, current });
                }
            }
            let version = write_version(c, site, None, new)?;
            let mut events = Vec::new();
            for change in new.changes {
                let mut value = to_json_value(change)?;
                let facility = change.facility.as_str();
                insert_audit(c, site, new.by, action, facility, Some(version), &value)?;
                if let Some(by) = new.by {
                    value["by"] = by.into();
                }
                let by = new.by.map(serde_json::Value::from).unwrap_or_default();
                let fields = [
                    ("change", &value),
                    ("by", &by),
                    ("version", &version.into()),
                ];
                let hooks = webhooks("change", Some(change));
                events.push(insert_event_with(c, site, "change", None, &fields, &hooks)?);
            }
            Ok((version, events))
        })
    }
}

/// The site's newest version's number, if any.
fn newest_version(c: &mut dyn Conn, site: &str) -> Result<Option<i64>> {
    Ok(c.query_one(
        "SELECT MAX(version) FROM layout_versions WHERE site = ?1",
        args![site],
    )?
    .opt_int(0)?)
}

/// The store's highest version number (every site's): version numbers are
/// unique across sites.
fn highest_version(c: &mut dyn Conn) -> Result<Option<i64>> {
    Ok(
        c.query_one("SELECT MAX(version) FROM layout_versions", &[])?
            .opt_int(0)?,
    )
}

/// A stored layout version, read inside the transaction.
fn layout_in(c: &mut dyn Conn, version: i64) -> Result<Option<Layout>> {
    match layout_text_in(c, version)? {
        Some(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| c.damaged(format!("layout version {version}: {e}")).into()),
        None => Ok(None),
    }
}

/// When versions were committed after `base` (people's edits while the scan
/// ran), `scanned` with their edits carried over; `None` when nothing changed.
fn rebase_since(
    c: &mut dyn Conn,
    site: &str,
    base: Option<i64>,
    scanned: &Layout,
) -> Result<Option<(Layout, Rebased)>> {
    let newest = newest_version(c, site)?;
    let Some(newest) = newest.filter(|n| Some(*n) != base) else {
        return Ok(None);
    };
    let base_layout = match base {
        Some(v) => layout_in(c, v)?,
        None => None,
    };
    let Some(edited) = layout_in(c, newest)? else {
        return Ok(None);
    };
    let touched = c
        .query(
            "SELECT facility, actor, version FROM changes WHERE version > ?1 AND scan_id IS NULL AND site = ?2 ORDER BY seq",
            args![base.unwrap_or(0), site],
        )?
        .iter()
        .map(|r| {
            Ok(Touched {
                facility: r.text(0)?,
                by: r.opt_text(1)?,
                version: r.int(2)?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let r = rebase(base_layout.as_ref(), &edited, &touched, scanned);
    Ok(Some((r.layout.clone(), r)))
}

/// Where edits were dropped: the site, the scan and the version it made.
struct Dropped<'a> {
    site: &'a str,
    scan_id: &'a str,
    version: i64,
}

/// One `edit_dropped` event (and audit row) per edit whose facility the scan removed.
fn write_dropped(
    c: &mut dyn Conn,
    at: &Dropped<'_>,
    dropped: &[Touched],
    webhooks: WebhooksFor<'_>,
) -> Result<Vec<StoredEvent>> {
    let Dropped {
        site,
        scan_id,
        version,
    } = *at;
    let mut events = Vec::new();
    for d in dropped {
        let reason = format!(
            "scan {scan_id} no longer holds {}: the edit of version {} could not be carried onto layout version {version}",
            d.facility, d.version
        );
        let detail = serde_json::json!({"facility": d.facility, "edit_version": d.version,
            "by": d.by, "reason": reason});
        let by = d.by.as_deref();
        insert_audit(
            c,
            site,
            by,
            "edit_dropped",
            &d.facility,
            Some(version),
            &detail,
        )?;
        let fields = [("dropped", &detail), ("version", &version.into())];
        let hooks = webhooks("edit_dropped", None);
        events.push(insert_event_with(
            c,
            site,
            "edit_dropped",
            Some(scan_id),
            &fields,
            &hooks,
        )?);
    }
    Ok(events)
}

/// The version row, its placements, the facilities' state and the changes.
fn write_version(
    c: &mut dyn Conn,
    site: &str,
    scan: Option<&str>,
    new: NewVersion<'_>,
) -> Result<i64> {
    let version = highest_version(c)?.unwrap_or(0) + 1;
    let now = now_rfc3339();
    c.execute(
        "INSERT INTO layout_versions (version, scan_id, kind, created_at, note, layout, actor, site) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
        args![version, scan, new.kind, now.as_str(), new.note, Value::Json(to_json(new.layout)?), new.by, site],
    )?;
    for p in &new.layout.placements {
        let status = name_of(&p.status)?;
        c.execute(
            "INSERT INTO placements (version, facility, model, status, placement) VALUES (?1, ?2, ?3, ?4, ?5)",
            args![version, p.facility.as_str(), p.model.as_str(), status.as_str(), Value::Json(to_json(p)?)],
        )?;
        c.execute(
            "INSERT INTO facilities (id, model, status, first_version, last_version, site) VALUES (?1, ?2, ?3, ?4, ?4, ?5)
             ON CONFLICT(site, id) DO UPDATE SET model = excluded.model, status = excluded.status, last_version = excluded.last_version, removed_version = NULL",
            args![p.facility.as_str(), p.model.as_str(), status, version, site],
        )?;
    }
    for ch in new.changes {
        let kind = name_of(&ch.kind)?;
        if kind == "removed" {
            c.execute(
                "UPDATE facilities SET status = 'removed', removed_version = ?2 WHERE id = ?1 AND site = ?3",
                args![ch.facility.as_str(), version, site],
            )?;
        }
        c.execute(
            "INSERT INTO changes (version, scan_id, time, kind, facility, change, actor, site) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
            args![version, scan, now.as_str(), kind, ch.facility.as_str(), Value::Json(to_json(ch)?), new.by, site],
        )?;
    }
    Ok(version)
}

/// The name a unit enum (a status, a change kind) serialises to.
fn name_of<T: Serialize>(value: &T) -> Result<String> {
    match to_json_value(value)? {
        serde_json::Value::String(name) => Ok(name),
        other => Err(Error::damaged(
            String::new(),
            format!("{other} is not a name"),
        )),
    }
}

/// The scan's `scan_done` event, then one `change` event per change.
fn write_events(
    c: &mut dyn Conn,
    site: &str,
    scan: Option<&str>,
    changes: &[Change],
    webhooks: WebhooksFor<'_>,
) -> Result<Vec<StoredEvent>> {
    let summary = "scan_done";
    let mut events = vec![insert_event(
        c,
        site,
        summary,
        scan,
        None,
        &webhooks(summary, None),
    )?];
    for change in changes {
        let value = to_json_value(change)?;
        events.push(insert_event(
            c,
            site,
            "change",
            scan,
            Some(&value),
            &webhooks("change", Some(change)),
        )?);
    }
    Ok(events)
}
