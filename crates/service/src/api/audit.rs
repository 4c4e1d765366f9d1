//! `GET /api/v1/audit?since=`: who changed what — every person's edit, scanned
//! model, upload and removal, and every edit a scan could not carry over, with
//! the token's name (`by`), oldest first ([`scan2twin_store::AuditEntry`]).

use std::sync::Arc;

use axum::extract::State;
use axum::Json;

use super::error::{ApiResult, QueryArgs};
use super::layout::SinceArgs;
use crate::state::Hub;
use scan2twin_store::AuditEntry;

#[utoipa::path(get, path = "/audit", tag = "layout",
    params(("since" = Option<String>, Query, description = "RFC 3339; default every entry")),
    responses((status = 200, description = "Audit entries (seq, time, by, action, target, version, detail), oldest first", body = serde_json::Value),
        (status = 400, description = "Unreadable `since`", body = super::openapi::ErrorBody),
        (status = 401, description = "public_reads = false and no viewer token", body = super::openapi::ErrorBody)),
    security((), ("bearer" = [])))]
pub async fn list(
    State(hub): State<Arc<Hub>>,
    QueryArgs(args): QueryArgs<SinceArgs>,
) -> ApiResult<Json<Vec<AuditEntry>>> {
    let since = args.store_time()?;
    Ok(Json(hub.db(move |s| s.audit_since(&since)).await?))
}
