//! Sites in the API (issue 32): `GET /api/v1/sites` (every site: its last
//! scan, its current version and facilities, whether it is overdue, its
//! changes this week: the dashboard's overview), `GET /api/v1/sites/{site}`,
//! and every route also under `/api/v1/sites/{site}/…`.
//!
//! One router serves both forms: [`address`] wraps the whole router, takes
//! the site out of a `/api/v1/sites/{site}/…` path (an unknown site is a 404
//! naming it), hands the rest of the path to the routes and the site to the
//! handlers as a request extension; the unprefixed routes address the default
//! site. A handler names its site with the [`Site`] extractor (`api::site`). The request's
//! `OriginalUri` keeps the prefix, so `Link` headers point back under it.

use std::sync::Arc;

use axum::extract::{Path, Request, State};
use axum::http::Uri;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Serialize;

use super::auth::Caller;
use super::error::{ApiError, ApiResult};
use super::site::Site;
use crate::state::{Hub, SiteState};
use scan2twin_geom::layout::Status;
use scan2twin_store::{format_time, ScanStatus};

/// Where the site-prefixed routes start.
const PREFIX: &str = "/api/v1/sites/";

/// `/api/v1/sites/{site}/REST` → `/api/v1/REST` with the site as an extension;
/// everything else passes as it is.
pub async fn address(State(hub): State<Arc<Hub>>, mut req: Request, next: Next) -> Response {
    let Some((site, rest)) = split(req.uri().path()) else {
        return next.run(req).await;
    };
    if hub.sites.get(site).is_none() {
        return unknown(&hub, site).into_response();
    }
    let site = Site(site.to_string());
    let path_and_query = match req.uri().query() {
        Some(q) => format!("/api/v1/{rest}?{q}"),
        None => format!("/api/v1/{rest}"),
    };
    let mut parts = req.uri().clone().into_parts();
    parts.path_and_query = match path_and_query.parse() {
        Ok(p) => Some(p),
        Err(_) => return ApiError::bad_request("the path cannot be read").into_response(),
    };
    if let Ok(uri) = Uri::from_parts(parts) {
        *req.uri_mut() = uri;
    }
    req.extensions_mut().insert(site);
    next.run(req).await
}

/// `(site, rest)` of `/api/v1/sites/{site}/{rest}` with a non-empty rest.
fn split(path: &str) -> Option<(&str, &str)> {
    let tail = path.strip_prefix(PREFIX)?;
    let (site, rest) = tail.split_once('/')?;
    (!site.is_empty() && !rest.is_empty()).then_some((site, rest))
}

/// The 404 of a site the daemon does not keep.
fn unknown(hub: &Hub, site: &str) -> ApiError {
    ApiError::not_found(format!(
        "no site {site:?}: this daemon keeps {}",
        hub.sites
            .ids()
            .iter()
            .map(|s| format!("{s:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    ))
}

/// A site's last arrived scan.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct LastScan {
    pub id: String,
    pub received_at: String,
    pub status: String,
}

/// One site at a glance (`GET /sites`).
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct SiteOverview {
    pub id: String,
    /// Whether the unprefixed routes address it.
    pub default: bool,
    /// The newest scan that arrived, if any.
    pub last_scan: Option<LastScan>,
    /// Scans waiting or being processed.
    pub queued: i64,
    /// The current layout version, if any.
    pub version: Option<i64>,
    /// Facilities of the current version (pending objects, seen once, not counted).
    pub facilities: usize,
    /// Whether the overdue watch says no scan came in time.
    pub overdue: bool,
    /// The overdue watch's allowance as configured (`"36h"`); `null`: the
    /// site has no watch, and `overdue` stays false.
    pub overdue_after: Option<String>,
    /// Changes recorded in the last 7 days.
    pub changes_this_week: usize,
}

/// What the store says of one site, and its schedule's status.
async fn overview(hub: &Arc<Hub>, site: &SiteState) -> ApiResult<SiteOverview> {
    let week_ago = format_time(time::OffsetDateTime::now_utc() - time::Duration::days(7));
    let id = site.id().to_string();
    let (last, queued, current, changes) = hub
        .db(move |s| {
            let mut s = s.site(&id);
            let last = s.scans()?.pop();
            let current = s.current_layout()?.map(|(v, layout)| {
                let placed = layout.placements.iter();
                (
                    v.version,
                    placed.filter(|p| p.status != Status::Pending).count(),
                )
            });
            Ok((
                last,
                s.queue_depth()?,
                current,
                s.changes_since(&week_ago)?.len(),
            ))
        })
        .await?;
    let schedule = site.schedule.view();
    Ok(SiteOverview {
        id: site.id().to_string(),
        default: site.id() == hub.sites.default_site().id(),
        last_scan: last.map(|r| LastScan {
            status: status_text(r.status),
            id: r.id,
            received_at: r.received_at,
        }),
        queued,
        version: current.map(|(v, _)| v),
        facilities: current.map_or(0, |(_, n)| n),
        overdue: schedule.overdue,
        overdue_after: schedule.overdue_after,
        changes_this_week: changes,
    })
}

fn status_text(s: ScanStatus) -> String {
    s.as_str().to_string()
}

#[utoipa::path(get, path = "/sites", tag = "sites",
    responses((status = 200, description = "Every site the daemon keeps (those the caller's token may use), the default one first: its last scan, queue, current version and its facilities, whether it is overdue (and its watch's allowance) and its changes of the last 7 days (the dashboard's overview). Every other route is also served under `/api/v1/sites/{site}/…` for that site; the unprefixed routes address the default site", body = Vec<SiteOverview>)))]
pub async fn list(
    State(hub): State<Arc<Hub>>,
    caller: Caller,
) -> ApiResult<Json<Vec<SiteOverview>>> {
    let mut out = Vec::new();
    let allowed = |id: &str| caller.identity.as_ref().is_none_or(|who| who.may_use(id));
    for site in hub.sites.iter().filter(|s| allowed(s.id())) {
        out.push(overview(&hub, site).await?);
    }
    Ok(Json(out))
}

#[utoipa::path(get, path = "/sites/{site}", tag = "sites",
    params(("site" = String, Path, description = "The site's id")),
    responses((status = 200, description = "One site at a glance", body = SiteOverview),
        (status = 404, description = "No such site", body = super::openapi::ErrorBody)))]
pub async fn one(
    State(hub): State<Arc<Hub>>,
    Path(site): Path<String>,
) -> ApiResult<Json<SiteOverview>> {
    let Some(state) = hub.sites.get(&site) else {
        return Err(unknown(&hub, &site));
    };
    Ok(Json(overview(&hub, state).await?))
}

#[cfg(test)]
mod tests {
    use super::split;

    #[test]
    fn only_a_site_and_a_rest_are_taken_out_of_the_path() {
        assert_eq!(
            split("/api/v1/sites/hall-3/layout/versions"),
            Some(("hall-3", "layout/versions"))
        );
        assert_eq!(split("/api/v1/sites/hall-3"), None);
        assert_eq!(split("/api/v1/sites/hall-3/"), None);
        assert_eq!(split("/api/v1/sites"), None);
        assert_eq!(split("/api/v1/layout"), None);
    }
}
