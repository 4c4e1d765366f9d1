//! A site's silence, for the overdue watch (`[schedule] overdue_after`): when
//! its last scan arrived and when its last `overdue` event was recorded — and
//! the `overdue` event itself, recorded only when the silence is long enough,
//! read and written in one writing transaction.
//!
//! Daemons sharing a store each watch every site, and a daemon sees only the
//! scans it received itself; the store sees every daemon's. Its writing
//! transactions are serialised on both backends, so when several daemons find
//! a site overdue at the same moment exactly one records the event and the
//! others find it recorded: one `overdue` per silence, however many daemons
//! watch (no lease needed — the check and the write are one step).

use super::events::insert_event;
use super::sql::{args, Conn};
use super::{format_time, Result, SiteStore, StoredEvent};

/// When a site last heard of a scan, and when it last said it heard none.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Silence {
    /// The newest scan's arrival (`received_at`), if the site has scans.
    pub last_scan: Option<String>,
    /// The newest `overdue` event's time, if any.
    pub last_overdue: Option<String>,
}

impl Silence {
    /// Since when the site is silent: its newest scan's arrival (or `floor`,
    /// e.g. when the watch started, for a site without scans), or the last
    /// `overdue` after it, whichever is later (all in the store's time form).
    pub fn since(&self, floor: &str) -> String {
        let arrival = self.last_scan.as_deref().unwrap_or(floor);
        match self.last_overdue.as_deref() {
            Some(overdue) if overdue > arrival => overdue.to_string(),
            _ => arrival.to_string(),
        }
    }

    /// Whether the newest `overdue` is newer than the newest scan.
    pub fn is_overdue(&self) -> bool {
        match (&self.last_overdue, &self.last_scan) {
            (Some(overdue), Some(scan)) => overdue > scan,
            (Some(_), None) => true,
            (None, _) => false,
        }
    }
}

fn silence_in(c: &mut dyn Conn, site: &str) -> Result<Silence> {
    let last_scan = c
        .query_one(
            "SELECT MAX(received_at) FROM scans WHERE site = ?1",
            args![site],
        )?
        .opt_text(0)?;
    let last_overdue = c
        .query_one(
            "SELECT MAX(time) FROM events WHERE site = ?1 AND type = 'overdue'",
            args![site],
        )?
        .opt_text(0)?;
    Ok(Silence {
        last_scan,
        last_overdue,
    })
}

impl SiteStore<'_> {
    /// The site's silence as the store knows it.
    pub fn silence(&mut self) -> Result<Silence> {
        let site = self.site;
        self.store.with_conn(|c| silence_in(c, site))
    }

    /// Records the site's `overdue` event (with a delivery for each of
    /// `webhooks`) when it has been silent for `after_secs` since
    /// [`Silence::since`]`(floor)`; the silence as it stands after, and the
    /// event if this call recorded it (see the module's doc).
    pub fn record_overdue_if_silent(
        &mut self,
        after_secs: f64,
        floor: &str,
        webhooks: &[String],
    ) -> Result<(Option<StoredEvent>, Silence)> {
        let site = self.site;
        let after = time::Duration::seconds_f64(after_secs.max(0.0));
        self.store.write(|c| {
            let mut silence = silence_in(c, site)?;
            let due_by = format_time(time::OffsetDateTime::now_utc() - after);
            if silence.since(floor) > due_by {
                return Ok((None, silence));
            }
            let event = insert_event(c, site, "overdue", None, None, webhooks)?;
            silence.last_overdue = Some(event.time.clone());
            Ok((Some(event), silence))
        })
    }
}
