//! `/api/v1/layout`, `/facilities`, `/facilities/{id}/history`, `/changes`: the
//! twin's state and history, read from the store.

use std::sync::Arc;

use axum::extract::{OriginalUri, State};
use axum::http::{header, HeaderMap};
use axum::Json;
use serde::{Deserialize, Serialize};

use super::error::{ApiError, ApiResult, PathArg, QueryArgs};
use super::page::{link, page, PageArgs};
use super::site::Site;
use crate::state::Hub;
use scan2twin_geom::layout::{Layout, Placement};
use scan2twin_store::{normalise_time, FacilityRow, HistoryEntry, StoredChange, VersionInfo};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AtArgs {
    /// A scan id (`S-…`), a layout version number, or an RFC 3339 time.
    pub at: Option<String>,
}

/// A layout.json with the version it is (an added field).
#[derive(Debug, Serialize)]
pub struct VersionedLayout {
    #[serde(flatten)]
    pub layout: Layout,
    pub version: VersionInfo,
}

/// A layout version in an answer: its body and its `ETag`.
pub type Versioned = ([(header::HeaderName, String); 1], Json<VersionedLayout>);

/// `v` as an answer with its `ETag`.
pub(super) fn versioned(v: VersionedLayout) -> Versioned {
    ([(header::ETAG, v.version.etag())], Json(v))
}

/// The site's layout `at` names (scan id, version or time), or the current one.
pub async fn resolve(
    hub: &Arc<Hub>,
    site: &Site,
    at: Option<String>,
) -> ApiResult<(VersionInfo, Layout)> {
    let site = site.id();
    let found = match at.as_deref() {
        None | Some("") => hub.db_at(site, |s| s.current_layout()).await?,
        Some(at) if at.starts_with("S-") => {
            let id = at.to_string();
            hub.db_at(site, move |s| s.layout_of_scan(&id)).await?
        }
        Some(at) => match (at.parse::<i64>(), normalise_time(at)) {
            (Ok(version), _) => hub.db_at(site, move |s| s.layout_version(version)).await?,
            (_, Some(time)) => hub.db_at(site, move |s| s.layout_at_time(&time)).await?,
            _ => {
                return Err(ApiError::bad_request(format!(
                    "at={at:?} is neither a scan id (S-…), a version number nor an RFC 3339 time"
                )))
            }
        },
    };
    found.ok_or_else(|| match at {
        None => ApiError::not_found("no layout yet: no scan has been processed"),
        Some(at) => ApiError::not_found(format!("no layout at {at}")),
    })
}

#[utoipa::path(get, path = "/layout", tag = "layout",
    params(("at" = Option<String>, Query, description = "Scan id (S-…), version number or RFC 3339 time; default current")),
    responses((status = 200, description = "layout.json with its version; the version's ETag (\"v12\") in the header, for If-Match", body = super::schemas::layout::VersionedLayout,
            headers(("ETag" = String, description = "\"v<version>\""))),
        (status = 400, description = "Unreadable `at`", body = super::openapi::ErrorBody),
        (status = 404, description = "No layout (at that point)", body = super::openapi::ErrorBody)))]
pub async fn layout(
    State(hub): State<Arc<Hub>>,
    site: Site,
    QueryArgs(args): QueryArgs<AtArgs>,
) -> ApiResult<Versioned> {
    let (version, layout) = resolve(&hub, &site, args.at).await?;
    Ok(versioned(VersionedLayout { layout, version }))
}

#[utoipa::path(get, path = "/layout/versions", tag = "layout",
    params(("limit" = Option<usize>, Query, minimum = 1, maximum = 1000, description = "At most this many versions (a page); default every version"),
        ("after" = Option<i64>, Query, description = "The `version` of the last version of the previous page")),
    responses((status = 200, description = "Every layout version (or a page of them), oldest first; `Link: <…>; rel=\"next\"` when more follow", body = Vec<VersionInfo>,
        headers(("Link" = String, description = "`<…?limit=N&after=VERSION>; rel=\"next\"` when more follow")))))]
pub async fn versions(
    State(hub): State<Arc<Hub>>,
    site: Site,
    uri: OriginalUri,
    QueryArgs(args): QueryArgs<PageArgs>,
) -> ApiResult<(HeaderMap, Json<Vec<VersionInfo>>)> {
    let all = hub.db_at(site.id(), |s| s.versions()).await?;
    let page = page(
        all,
        args.limit,
        args.after.as_deref(),
        |v| v.version,
        "layout version",
    )?;
    Ok((link(&uri, &page), Json(page.items)))
}

/// A facility and, unless it was removed, its current placement.
#[derive(Debug, Serialize)]
pub struct Facility {
    #[serde(flatten)]
    pub row: FacilityRow,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub placement: Option<Placement>,
}

#[utoipa::path(get, path = "/facilities", tag = "layout",
    params(("limit" = Option<usize>, Query, minimum = 1, maximum = 1000, description = "At most this many facilities (a page); default every facility"),
        ("after" = Option<String>, Query, description = "The `id` of the last facility of the previous page")),
    responses((status = 200, description = "Every facility (or a page of them, by id) with its current placement; the current version's ETag in the header; `Link: <…>; rel=\"next\"` when more follow", body = Vec<super::schemas::layout::Facility>,
        headers(("ETag" = String, description = "The current version's, \"v<version>\""),
            ("Link" = String, description = "`<…?limit=N&after=ID>; rel=\"next\"` when more follow")))))]
pub async fn facilities(
    State(hub): State<Arc<Hub>>,
    site: Site,
    uri: OriginalUri,
    QueryArgs(args): QueryArgs<PageArgs>,
) -> ApiResult<(HeaderMap, Json<Vec<Facility>>)> {
    let (rows, current) = hub
        .db_at(site.id(), |s| Ok((s.facilities()?, s.current_layout()?)))
        .await?;
    let rows = page(
        rows,
        args.limit,
        args.after.as_deref(),
        |r| r.id.clone(),
        "facility id",
    )?;
    let mut headers = link(&uri, &rows);
    let rows = rows.items;
    if let Some(tag) = current.as_ref().and_then(|(v, _)| v.etag().parse().ok()) {
        headers.insert(header::ETAG, tag);
    }
    let placements = current.map(|(_, l)| l.placements).unwrap_or_default();
    Ok((
        headers,
        Json(
            rows.into_iter()
                .map(|row| {
                    let placement = placements.iter().find(|p| p.facility == row.id).cloned();
                    Facility { row, placement }
                })
                .collect(),
        ),
    ))
}

#[derive(Debug, Serialize)]
pub struct History {
    pub facility: String,
    pub history: Vec<HistoryEntry>,
}

#[utoipa::path(get, path = "/facilities/{id}/history", tag = "layout",
    params(("id" = String, Path, example = "F-0001", description = "Facility id, F-…")),
    responses((status = 200, description = "The facility's placements over the versions, each with its version (kind, scan, created_at, note, and `by`: the token's name of a manual version)", body = super::schemas::layout::History),
        (status = 404, description = "No such facility", body = super::openapi::ErrorBody)))]
pub async fn history(
    State(hub): State<Arc<Hub>>,
    site: Site,
    PathArg(id): PathArg<String>,
) -> ApiResult<Json<History>> {
    let key = id.clone();
    let history = hub
        .db_at(site.id(), move |s| s.facility_history(&key))
        .await?
        .ok_or_else(|| ApiError::not_found(format!("no facility {id}")))?;
    Ok(Json(History {
        facility: id,
        history,
    }))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SinceArgs {
    /// RFC 3339; default: every change.
    pub since: Option<String>,
    /// At most this many entries (a page, [`super::page`]).
    pub limit: Option<usize>,
    /// The `seq` of the last entry of the previous page.
    pub after: Option<String>,
}

impl SinceArgs {
    /// `since` in the store's time form; every row when absent.
    pub fn store_time(&self) -> ApiResult<String> {
        match self.since.as_deref() {
            None | Some("") => Ok("0000".to_string()),
            Some(t) => normalise_time(t).ok_or_else(|| {
                ApiError::bad_request(format!("since={t:?} is not an RFC 3339 time"))
            }),
        }
    }
}

#[utoipa::path(get, path = "/changes", tag = "layout",
    params(("since" = Option<String>, Query, description = "RFC 3339; default every change"),
        ("limit" = Option<usize>, Query, minimum = 1, maximum = 1000, description = "At most this many changes (a page); default every change"),
        ("after" = Option<i64>, Query, description = "The `seq` of the last change of the previous page")),
    responses((status = 200, description = "Changes (or a page of them), oldest first; `Link: <…>; rel=\"next\"` when more follow", body = Vec<super::schemas::layout::StoredChange>,
            headers(("Link" = String, description = "`<…?limit=N&after=SEQ>; rel=\"next\"` when more follow"))),
        (status = 400, description = "Unreadable `since`, `limit` or `after`", body = super::openapi::ErrorBody)))]
pub async fn changes(
    State(hub): State<Arc<Hub>>,
    site: Site,
    uri: OriginalUri,
    QueryArgs(args): QueryArgs<SinceArgs>,
) -> ApiResult<(HeaderMap, Json<Vec<StoredChange>>)> {
    let since = args.store_time()?;
    let all = hub
        .db_at(site.id(), move |s| s.changes_since(&since))
        .await?;
    let page = page(
        all,
        args.limit,
        args.after.as_deref(),
        |c| c.seq,
        "change seq",
    )?;
    Ok((link(&uri, &page), Json(page.items)))
}
