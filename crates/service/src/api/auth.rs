//! Who may call what (issue 31): every request's route class needs a role,
//! the bearer token says who the caller is, and the handlers get a [`Caller`]
//! whose name they record as `by`.
//!
//! | route class | role |
//! | --- | --- |
//! | the dashboard page `/`, `/api/v1/openapi.json`, `/api/v1/whoami`, the probes `/livez`, `/readyz` | none |
//! | every other GET | none with `public_reads` (default), else viewer |
//! | `GET /events` (the stream), `POST /models/filter` (a read by POST), the costly reads: `GET /layout/export`, `/layout/kpis`, `/layout/compare`, `/layout/compare.svg` | viewer |
//! | PUT/POST: facility edits, scanned models, uploads (scans, models, plans), model attributes | editor |
//! | DELETE: library and plan removals | admin |
//!
//! With no token configured at all the API is open (the daemon then listens
//! on loopback only). 401 when no known token was sent, 403 when its role is
//! too low; both name the role the call needs. Tokens are compared as digests
//! in constant time ([`Keys::identify`]) and never logged.

use std::sync::Arc;

use axum::extract::{FromRequestParts, Request, State};
use axum::http::request::Parts;
use axum::http::{header, HeaderName, HeaderValue, Method, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::error::ApiError;
use crate::config::{Identity, Role};
use crate::state::Hub;

/// The caller of a request, as the handlers see it.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Caller {
    /// The token's name and role; `None` when no (known) token was sent.
    pub identity: Option<Identity>,
}

impl Caller {
    /// The name recorded as `by`.
    pub fn by(&self) -> Option<String> {
        self.identity.as_ref().map(|i| i.name.clone())
    }
}

impl<S: Send + Sync> FromRequestParts<S> for Caller {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, Self::Rejection> {
        Ok(parts
            .extensions
            .get::<Caller>()
            .cloned()
            .unwrap_or_default())
    }
}

/// The reads that compute from the scan: a viewer token even with `public_reads`.
const COSTLY: [&str; 4] = [
    "/api/v1/layout/export",
    "/api/v1/layout/kpis",
    "/api/v1/layout/compare",
    "/api/v1/layout/compare.svg",
];

/// The role `method path` needs, `None` for an open route.
pub fn needed(method: &Method, path: &str, public_reads: bool) -> Option<Role> {
    const OPEN: [&str; 5] = [
        "/",
        "/api/v1/openapi.json",
        "/api/v1/whoami",
        "/livez",
        "/readyz",
    ];
    // The web viewer's page and files (`api/viewer.rs`) hold no data, and a
    // browser opening them sends no token.
    if OPEN.contains(&path) || path == "/viewer" || path.starts_with("/viewer/") {
        return None;
    }
    let read = matches!(*method, Method::GET | Method::HEAD | Method::OPTIONS);
    // Both needed a token before roles existed; any token will do now.
    let stream = path == "/api/v1/events" && *method == Method::GET;
    if stream || (*method == Method::POST && path == "/api/v1/models/filter") {
        return Some(Role::Viewer);
    }
    // Computed on demand from the scan (a floor plan, a render): not for anyone.
    if read && COSTLY.contains(&path) {
        return Some(Role::Viewer);
    }
    if read {
        return (!public_reads).then_some(Role::Viewer);
    }
    if *method == Method::DELETE {
        return Some(Role::Admin);
    }
    Some(Role::Editor)
}

/// The bearer token of a request, if it sent one.
fn bearer(req: &Request) -> Option<&str> {
    req.headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(str::trim)
}

/// The middleware: checks the route's role, then hands the [`Caller`] on.
pub async fn authorise(State(hub): State<Arc<Hub>>, mut req: Request, next: Next) -> Response {
    let need = needed(
        req.method(),
        req.uri().path(),
        hub.settings.server.public_reads,
    );
    let sent = bearer(&req).is_some();
    let identity = bearer(&req).and_then(|t| hub.keys.identify(t));
    let site = addressed_site(&hub, &req);
    if let (Some(need), true) = (need, hub.keys.any()) {
        let call = format!("{} {}", req.method(), req.uri().path());
        match &identity {
            None => return unauthorised(&call, need, sent),
            Some(who) if site.as_deref().is_some_and(|s| !who.may_use(s)) => {
                return ApiError::new(
                    StatusCode::FORBIDDEN,
                    format!(
                        "{call} is of site {:?}; the token {:?} may use only the sites {:?}",
                        site.unwrap_or_default(),
                        who.name,
                        who.sites.clone().unwrap_or_default()
                    ),
                )
                .into_response()
            }
            Some(who) if who.role < need => {
                return ApiError::new(
                    StatusCode::FORBIDDEN,
                    format!(
                        "{call} needs the {} role; the token {:?} has the {} role",
                        need.as_str(),
                        who.name,
                        who.role.as_str()
                    ),
                )
                .into_response()
            }
            Some(_) => {}
        }
    }
    req.extensions_mut().insert(Caller { identity });
    next.run(req).await
}

/// The site a request addresses (`/api/v1/sites/{site}/…`, else the default
/// site); `None` for the fleet's own routes (`/api/v1/sites`, `/api/v1/sites/{site}`).
fn addressed_site(hub: &Hub, req: &Request) -> Option<String> {
    if let Some(site) = req.extensions().get::<super::site::Site>() {
        return Some(site.id().to_string());
    }
    let path = req.uri().path();
    let fleet = path == "/api/v1/sites" || path.starts_with("/api/v1/sites/");
    (!fleet).then(|| hub.sites.default_site().id().to_string())
}

fn unauthorised(call: &str, need: Role, sent: bool) -> Response {
    let why = if sent {
        "the token sent is not one this daemon knows"
    } else {
        "no token was sent"
    };
    let mut r = ApiError::new(
        StatusCode::UNAUTHORIZED,
        format!(
            "{call} needs a token with the {} role (or higher): {why}; send Authorization: Bearer <token>",
            need.as_str()
        ),
    )
    .into_response();
    r.headers_mut().insert(
        HeaderName::from_static("www-authenticate"),
        HeaderValue::from_static("Bearer realm=\"scan2twin\""),
    );
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_route_class_needs_its_role() {
        let cases = [
            (Method::GET, "/", true, None),
            (Method::GET, "/", false, None),
            (Method::GET, "/api/v1/openapi.json", false, None),
            (Method::GET, "/viewer", false, None),
            (Method::GET, "/viewer/re_viewer_bg.wasm", false, None),
            (Method::GET, "/api/v1/layout", true, None),
            (Method::GET, "/api/v1/layout", false, Some(Role::Viewer)),
            (
                Method::POST,
                "/api/v1/models/filter",
                true,
                Some(Role::Viewer),
            ),
            (Method::GET, "/api/v1/events", true, Some(Role::Viewer)),
            (
                Method::GET,
                "/api/v1/layout/export",
                true,
                Some(Role::Viewer),
            ),
            (Method::GET, "/api/v1/layout/kpis", true, Some(Role::Viewer)),
            (
                Method::PUT,
                "/api/v1/facilities/F-0001",
                true,
                Some(Role::Editor),
            ),
            (Method::POST, "/api/v1/scans", true, Some(Role::Editor)),
            (Method::DELETE, "/api/v1/models/3", true, Some(Role::Admin)),
        ];
        for (method, path, public, role) in cases {
            assert_eq!(
                needed(&method, path, public),
                role,
                "{method} {path} {public}"
            );
        }
    }
}
