//! `GET /api/v1/whoami`: who the caller's token says they are, and what the
//! daemon asks of callers — so the dashboard knows whether to ask for a token
//! and which controls to show. Open to everyone (it tells nothing about the twin).

use axum::extract::State;
use axum::Json;
use serde::Serialize;
use std::sync::Arc;

use super::auth::Caller;
use super::error::ApiResult;
use crate::state::Hub;

/// The answer of `GET /whoami`.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct WhoAmI {
    /// The token's name, `null` without a (known) token.
    pub name: Option<String>,
    /// `viewer`, `editor` or `admin`; `null` without a (known) token.
    pub role: Option<&'static str>,
    /// Whether the daemon has tokens (then edits need one).
    pub tokens: bool,
    /// Whether reads need no token.
    pub public_reads: bool,
}

#[utoipa::path(get, path = "/whoami", tag = "live",
    responses((status = 200, description = "{name, role, tokens, public_reads}: the caller's token and what the daemon requires", body = WhoAmI)),
    security((), ("bearer" = [])))]
pub async fn whoami(State(hub): State<Arc<Hub>>, caller: Caller) -> ApiResult<Json<WhoAmI>> {
    Ok(Json(WhoAmI {
        name: caller.identity.as_ref().map(|i| i.name.clone()),
        role: caller.identity.as_ref().map(|i| i.role.as_str()),
        tokens: hub.keys.any(),
        public_reads: hub.settings.server.public_reads || !hub.keys.any(),
    }))
}
