//! The overdue watch (`[schedule] overdue_after`): when no scan of a site
//! arrived for `overdue_after`, an `overdue` event goes through the outbox
//! like every other event (so SSE and the webhooks that want it get it), and
//! again after each further `overdue_after` of silence. `/health` shows it
//! ([`crate::state::ScheduleStatus`]).
//!
//! The watch keeps the site's silence in memory (the scans this daemon
//! queued end it at once) and, when that says the site is overdue, asks the
//! store, which knows every daemon's scans and events: the store checks the
//! silence and records the event in one writing transaction
//! ([`scan2twin_store::SiteStore::record_overdue_if_silent`]), so several
//! daemons on one store emit one `overdue` per silence, not one each. A
//! restart does not repeat an overdue already sent for this silence.

use std::sync::Arc;
use std::time::Duration;

use time::OffsetDateTime;
use tokio::sync::watch;

use crate::state::{Hub, ScheduleStatus};
use scan2twin_store::{format_time, normalise_time, Silence};

/// A time in the store's text form, as a point in time.
fn parse(text: &str) -> Option<OffsetDateTime> {
    let text = normalise_time(text)?;
    OffsetDateTime::parse(&text, &time::format_description::well_known::Rfc3339).ok()
}

/// One site's watch.
struct Watch<'h> {
    hub: &'h Arc<Hub>,
    site: &'h str,
    after: Duration,
    /// When the watch started: the silence of a site without scans counts from it.
    floor: String,
    /// Since when the site is silent, as far as this daemon knows.
    since: OffsetDateTime,
    status: &'h ScheduleStatus,
}

impl Watch<'_> {
    /// Takes in the silence the store answered.
    fn learn(&mut self, silence: &Silence) {
        let now = OffsetDateTime::now_utc();
        self.since = parse(&silence.since(&self.floor)).unwrap_or(now);
        let (overdue, last_scan) = (silence.is_overdue(), silence.last_scan.clone());
        self.status.update(|v| {
            v.overdue = overdue;
            v.last_scan_at = last_scan;
        });
    }

    /// The site's silence as the store knows it (at start).
    async fn load(&mut self) {
        let site = self.site.to_string();
        match self.hub.db(move |s| s.site(&site).silence()).await {
            Ok(silence) => self.learn(&silence),
            Err(e) => {
                tracing::warn!(site = self.site, error = %e, "overdue: the site's last scan could not be read")
            }
        }
    }

    /// A scan of the site was queued here: the silence ends.
    fn arrived(&mut self, time: &str) {
        self.since = OffsetDateTime::now_utc();
        let time = time.to_string();
        self.status.update(|v| {
            v.overdue = false;
            v.last_scan_at = Some(time);
        });
    }

    /// Whether this daemon's view says the site is overdue.
    fn due(&self) -> bool {
        OffsetDateTime::now_utc() - self.since >= self.after
    }

    /// Asks the store to record `overdue` if the site is still silent.
    async fn check(&mut self) {
        let (site, floor) = (self.site.to_string(), self.floor.clone());
        let (after_secs, webhooks) = (
            self.after.as_secs_f64(),
            self.hub.webhooks_for("overdue", None),
        );
        let checked = self
            .hub
            .db(move |s| {
                s.site(&site)
                    .record_overdue_if_silent(after_secs, &floor, &webhooks)
            })
            .await;
        match checked {
            Ok((event, silence)) => {
                self.learn(&silence);
                if let Some(event) = event {
                    tracing::warn!(site = self.site, last_scan = ?silence.last_scan, "no scan arrived in time: overdue");
                    self.hub.publish(vec![event]);
                    self.status.update(|v| v.overdue_events += 1);
                }
            }
            Err(e) => {
                tracing::error!(site = self.site, error = %e, "could not record an event");
                self.since = OffsetDateTime::now_utc();
            }
        }
    }
}

/// Emits `overdue` for `site` after each `after` without a scan of it arriving.
pub(super) async fn watch(
    hub: &Arc<Hub>,
    site: &str,
    after: Duration,
    status: &ScheduleStatus,
    mut shutdown: watch::Receiver<bool>,
) {
    let mut events = hub.events.subscribe();
    let started = OffsetDateTime::now_utc();
    let mut watch = Watch {
        hub,
        site,
        after,
        floor: format_time(started),
        since: started,
        status,
    };
    watch.load().await;
    let mut tick = tokio::time::interval(
        Duration::from_millis(500)
            .min(after / 4)
            .max(Duration::from_millis(10)),
    );
    loop {
        tokio::select! {
            _ = shutdown.changed() => return,
            event = events.recv() => {
                if let Ok(e) = event {
                    if e.kind == "scan_queued" && e.site == site {
                        watch.arrived(&e.time);
                    }
                }
            }
            _ = tick.tick() => {
                if watch.due() {
                    watch.check().await;
                }
            }
        }
    }
}
