//! `/api/v1/health`, `/events` (server-sent events) and `/metrics` (Prometheus).

use std::convert::Infallible;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::State;
use axum::http::{header, HeaderMap};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::IntoResponse;
use axum::Json;
use futures_util::stream::{self, Stream, StreamExt};
use tokio_stream::wrappers::BroadcastStream;

use std::collections::BTreeMap;

use serde::Serialize;
use utoipa::ToSchema;

use super::error::ApiResult;
use super::site::Site;
use crate::state::{Hub, StatusView};
use scan2twin_store::StoredEvent;

/// `GET /health`'s body: the daemon's figures (the probes are `/livez`, `/readyz`).
#[derive(Debug, Serialize, ToSchema)]
pub struct Health {
    /// Always `ok` (the process answers; `/readyz` says whether it can work).
    pub status: &'static str,
    pub version: &'static str,
    /// The site addressed (its schedule is `schedule`); the counts are every site's.
    pub site: String,
    /// Scans waiting or being processed.
    pub queue: i64,
    pub scans: i64,
    pub layout_versions: i64,
    pub changes: i64,
    /// `present` or `missing`: whether the model library file exists.
    pub library: &'static str,
    pub schedule: StatusView,
    pub webhooks: Webhooks,
}

/// The webhooks part of [`Health`].
#[derive(Debug, Serialize, ToSchema)]
pub struct Webhooks {
    /// Configured receivers.
    pub receivers: usize,
    /// Deliveries in the outbox by state (`pending`, `delivered`, `failed`, …).
    pub deliveries: BTreeMap<String, i64>,
}

#[utoipa::path(get, path = "/health", tag = "live",
    responses((status = 200, description = "Queue, counts, library, schedule and webhook state", body = Health)))]
pub async fn health(State(hub): State<Arc<Hub>>, site: Site) -> ApiResult<Json<Health>> {
    let (queue, (scans, layout_versions, changes), deliveries) = hub
        .db(|s| Ok((s.total_queue_depth()?, s.counts()?, s.delivery_counts()?)))
        .await?;
    let schedule = hub
        .sites
        .get(site.id())
        .map(|s| s.schedule.view())
        .unwrap_or_default();
    let library = hub.dirs.library.exists();
    Ok(Json(Health {
        status: "ok",
        version: env!("CARGO_PKG_VERSION"),
        site: site.0,
        queue,
        scans,
        layout_versions,
        changes,
        library: if library { "present" } else { "missing" },
        schedule,
        webhooks: Webhooks {
            receivers: hub.settings.webhooks.len(),
            deliveries: deliveries.into_iter().collect(),
        },
    }))
}

fn to_sse(e: &StoredEvent) -> Event {
    Event::default()
        .id(e.id.clone())
        .event(e.kind.clone())
        .data(e.body.clone())
}

/// Live events of the site; a client that sends `Last-Event-ID` first gets what it missed.
#[utoipa::path(get, path = "/events", tag = "live",
    params(("Last-Event-ID" = Option<String>, Header, description = "Replay the events after this id first")),
    responses(
        (status = 200, description = "Server-sent events; each `data:` is an event body", content_type = "text/event-stream", body = super::openapi::EventBody),
        (status = 401, description = "Tokens are configured and none (known) was sent: any role may listen", body = super::openapi::ErrorBody)),
    security((), ("bearer" = [])))]
pub async fn events(
    State(hub): State<Arc<Hub>>,
    site: Site,
    headers: HeaderMap,
) -> ApiResult<impl IntoResponse> {
    // Subscribe before reading the backlog, so nothing falls between the two.
    let live = BroadcastStream::new(hub.events.subscribe());
    let last = headers
        .get("last-event-id")
        .and_then(|v| v.to_str().ok())
        .map(str::to_string);
    let backlog = match last {
        Some(id) => {
            hub.db_at(site.id(), move |s| {
                let seq = s.event_seq(&id)?.unwrap_or(0);
                s.events_after(seq, 10_000)
            })
            .await?
        }
        None => Vec::new(),
    };
    let after = backlog.last().map(|e| e.seq).unwrap_or(0);
    let replay = stream::iter(backlog.into_iter().map(|e| Ok::<_, Infallible>(to_sse(&e))));
    let live = live.filter_map(move |item| {
        let site = site.0.clone();
        async move {
            match item {
                Ok(e) if e.seq > after && e.site == site => Some(Ok(to_sse(&e))),
                Ok(_) => None,
                // A slow client missed events: say so; it can resume with Last-Event-ID.
                Err(_) => Some(Ok(Event::default()
                    .event("lagged")
                    .data("{\"lagged\": true}"))),
            }
        }
    });
    let stream: std::pin::Pin<Box<dyn Stream<Item = Result<Event, Infallible>> + Send>> =
        Box::pin(replay.chain(live));
    Ok(Sse::new(stream).keep_alive(KeepAlive::new().interval(Duration::from_secs(15))))
}

#[utoipa::path(get, path = "/metrics", tag = "live",
    responses((status = 200, description = "Prometheus text format 0.0.4", content_type = "text/plain", body = String)))]
pub async fn metrics(State(hub): State<Arc<Hub>>) -> ApiResult<impl IntoResponse> {
    let sites: Vec<String> = hub.sites.iter().map(|s| s.id().to_string()).collect();
    let (scans, facilities, deliveries, queue) = hub
        .db(move |s| {
            let scans = s.scan_counts()?;
            let mut facilities = Vec::new();
            for site in &sites {
                let current = s.site(site).current_layout()?;
                facilities.extend(current.map(|(_, l)| l.placements).unwrap_or_default());
            }
            Ok((
                scans,
                facilities,
                s.delivery_counts()?,
                s.total_queue_depth()?,
            ))
        })
        .await?;
    let mut extra = String::new();
    extra.push_str("# HELP scan2twin_queue_depth Scans waiting or being processed.\n# TYPE scan2twin_queue_depth gauge\n");
    extra.push_str(&format!("scan2twin_queue_depth {queue}\n"));
    extra.push_str(
        "# HELP scan2twin_scans Scans in the store by status.\n# TYPE scan2twin_scans gauge\n",
    );
    for status in ["queued", "processing", "done", "failed"] {
        let n = scans
            .iter()
            .find(|(s, _)| s == status)
            .map_or(0, |(_, n)| *n);
        extra.push_str(&format!("scan2twin_scans{{status=\"{status}\"}} {n}\n"));
    }
    extra.push_str("# HELP scan2twin_facilities Facilities of every site's current layout by status.\n# TYPE scan2twin_facilities gauge\n");
    for status in ["placed", "uncertain", "dummy", "not_observed"] {
        let n = facilities
            .iter()
            .filter(|p| {
                serde_json::to_value(p.status)
                    .ok()
                    .and_then(|v| v.as_str().map(|s| s == status))
                    == Some(true)
            })
            .count();
        extra.push_str(&format!(
            "scan2twin_facilities{{status=\"{status}\"}} {n}\n"
        ));
    }
    // Not `scan2twin_webhook_deliveries`: that is the family of the `…_total` counter (OpenMetrics).
    extra.push_str("# HELP scan2twin_webhook_outbox Webhook deliveries in the outbox by state.\n# TYPE scan2twin_webhook_outbox gauge\n");
    for (state, n) in deliveries {
        extra.push_str(&format!(
            "scan2twin_webhook_outbox{{state=\"{state}\"}} {n}\n"
        ));
    }
    Ok((
        [(header::CONTENT_TYPE, "text/plain; version=0.0.4")],
        hub.metrics.render(&extra),
    ))
}
