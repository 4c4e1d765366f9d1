//! `GET /api/v1/audit?since=`: who changed what — every person's edit, scanned
//! model, upload and removal, and every edit a scan could not carry over, with
//! the token's name (`by`), oldest first ([`scan2twin_store::AuditEntry`]).

use std::sync::Arc;

use axum::extract::{OriginalUri, State};
use axum::http::HeaderMap;
use axum::Json;

use super::error::{ApiResult, QueryArgs};
use super::layout::SinceArgs;
use super::page::{link, page};
use super::site::Site;
use crate::state::Hub;
use scan2twin_store::AuditEntry;

#[utoipa::path(get, path = "/audit", tag = "layout",
    params(("since" = Option<String>, Query, description = "RFC 3339; default every entry"),
        ("limit" = Option<usize>, Query, minimum = 1, maximum = 1000, description = "At most this many entries (a page); default every entry"),
        ("after" = Option<i64>, Query, description = "The `seq` of the last entry of the previous page")),
    responses((status = 200, description = "Audit entries (seq, time, by, action, target, version, detail), oldest first; `Link: <…>; rel=\"next\"` when more follow", body = Vec<scan2twin_store::AuditEntry>,
            headers(("Link" = String, description = "`<…?limit=N&after=SEQ>; rel=\"next\"` when more follow"))),
        (status = 400, description = "Unreadable `since`, `limit` or `after`", body = super::openapi::ErrorBody),
        (status = 401, description = "public_reads = false and no viewer token", body = super::openapi::ErrorBody)),
    security((), ("bearer" = [])))]
pub async fn list(
    State(hub): State<Arc<Hub>>,
    site: Site,
    uri: OriginalUri,
    QueryArgs(args): QueryArgs<SinceArgs>,
) -> ApiResult<(HeaderMap, Json<Vec<AuditEntry>>)> {
    let since = args.store_time()?;
    let all = hub.db_at(site.id(), move |s| s.audit_since(&since)).await?;
    let page = page(
        all,
        args.limit,
        args.after.as_deref(),
        |e| e.seq,
        "audit seq",
    )?;
    Ok((link(&uri, &page), Json(page.items)))
}
