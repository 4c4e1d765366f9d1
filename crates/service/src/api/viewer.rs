//! `GET /viewer`: the hall in 3-D in the browser (docs/viewer.md). The daemon
//! serves the Rerun web viewer bundled in the pinned SDK ([`scan2twin_viz::web`])
//! and points it at its own live recording, the gRPC server of the `[rerun]
//! sink = "serve"` ([`scan2twin_viz::live`]); the blueprint the recording
//! carries opens it on the hall without its ceiling, beside the plan.
//!
//! `GET /viewer[?facility=F-…]` redirects to the viewer's page with the
//! recording's URL (and the facility selected); `GET /viewer/{file}` is the
//! page, its script and its Wasm. Both are open like the dashboard (the page
//! holds no data; the recording's gRPC port has no tokens, which is why it
//! listens on 127.0.0.1 unless told otherwise). Built without the `rerun`
//! feature both answer 501, with `sink` other than `serve` `/viewer` a 404.

use std::sync::Arc;

use axum::extract::{Path, Query, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Redirect, Response};
use serde::Deserialize;
use utoipa::IntoParams;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::error::{ApiError, ApiResult};
use super::page::encode;
use crate::config::RerunSink;
use crate::state::Hub;
use scan2twin_viz::web::{self, NoViewer};

/// `/viewer` and its files, at the root (no `/api/v1`).
pub fn routes() -> OpenApiRouter<Arc<Hub>> {
    OpenApiRouter::new()
        .routes(routes!(open))
        .routes(routes!(file))
}

#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
pub struct ViewerArgs {
    /// A facility (`F-0003`) to select in the views, as it was in the last scan logged.
    pub facility: Option<String>,
}

/// The Rerun web viewer on the daemon's live recording.
#[utoipa::path(get, path = "/viewer", tag = "workbench", params(ViewerArgs),
    description = "Redirects to the Rerun web viewer (`/viewer/index.html?url=…`) connected to the daemon's live recording: the gRPC server of `[rerun] sink = \"serve\"` at `grpc_listen`. The recording's blueprint opens on the 3-D hall with the ceiling left out, beside the top-down plan. Open without a token, like the dashboard. Needs the `rerun` cargo feature (default).",
    responses(
        (status = 303, description = "To the viewer's page, `url` naming the recording (with `#selection=` of the facility when one was asked for)",
            headers(("Location" = String, description = "/viewer/index.html?url=rerun%2Bhttp%3A%2F%2F…%2Fproxy"))),
        (status = 404, description = "The daemon does not serve its recording (`[rerun] sink` is not `serve`), or the facility is not in the recording's last scan", body = super::openapi::ErrorBody),
        (status = 501, description = "This build has no web viewer (built without the `rerun` feature)", body = super::openapi::ErrorBody),
        (status = 503, description = "`sink = \"serve\"`, but the recording is not open (yet): the daemon is starting, or its gRPC server could not start (the log says why)", body = super::openapi::ErrorBody),
    ))]
pub async fn open(
    State(hub): State<Arc<Hub>>,
    Query(args): Query<ViewerArgs>,
    headers: HeaderMap,
) -> ApiResult<Redirect> {
    web::asset("index.html").map_err(no_viewer)?;
    let served = scan2twin_viz::live::served().ok_or_else(|| {
        if hub.settings.rerun.sink == RerunSink::Serve {
            return ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "the live recording is not open: the daemon is starting, or the recording's gRPC server could not start ([rerun] grpc_listen; the log says why)",
            );
        }
        ApiError::not_found(
            "this daemon does not serve its recording: set [rerun] sink = \"serve\" (and grpc_listen) in its config, see docs/viewer.md",
        )
    })?;
    let mut url = served.proxy_url(&request_host(&headers));
    if let Some(id) = &args.facility {
        let k = scan2twin_viz::live::facility_instance(id).ok_or_else(|| {
            ApiError::not_found(format!(
                "facility={id}: no such facility in the last scan the recording holds"
            ))
        })?;
        url.push_str(&format!("#selection=/world/facilities[#{k}]"));
    }
    Ok(Redirect::to(&format!(
        "/viewer/index.html?url={}",
        encode(&url)
    )))
}

/// One file of the bundled viewer.
#[utoipa::path(get, path = "/viewer/{file}", tag = "workbench",
    params(("file" = String, Path, description = "`index.html`, `re_viewer.js`, `re_viewer_bg.wasm`, `favicon.ico`, `sw.js`, …")),
    description = "A file of the Rerun web viewer bundled in this build (the page, its script, its Wasm), as `/viewer` links them.",
    responses(
        (status = 200, description = "The file (bytes)", body = String, content_type = "application/octet-stream"),
        (status = 404, description = "The viewer has no such file", body = super::openapi::ErrorBody),
        (status = 501, description = "This build has no web viewer (built without the `rerun` feature)", body = super::openapi::ErrorBody),
    ))]
pub async fn file(Path(name): Path<String>) -> ApiResult<Response> {
    let asset = web::asset(&name).map_err(no_viewer)?;
    let mut response = asset.bytes.into_response();
    let h = response.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(asset.mime));
    // The page shows its loading progress from this (Rerun's own server sends it).
    h.insert("rerun-final-length", HeaderValue::from(asset.bytes.len()));
    Ok(response)
}

fn no_viewer(e: NoViewer) -> ApiError {
    match e {
        NoViewer::NotBuilt => ApiError::new(StatusCode::NOT_IMPLEMENTED, e.to_string()),
        NoViewer::NoFile(_) => ApiError::not_found(e.to_string()),
        NoViewer::Load(_) => ApiError::internal(e.to_string()),
    }
}

/// The host name the browser reached the daemon by (no port), `127.0.0.1` without one.
fn request_host(headers: &HeaderMap) -> String {
    let host = headers
        .get(header::HOST)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("127.0.0.1");
    match host.rsplit_once(':') {
        // `[::1]:8077` or `name:8077`; a bare IPv6 literal has no port to cut.
        Some((name, port)) if port.bytes().all(|b| b.is_ascii_digit()) => name.to_string(),
        _ => host.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_host_loses_its_port_and_keeps_its_brackets() {
        let with = |h: &str| {
            let mut m = HeaderMap::new();
            m.insert(header::HOST, HeaderValue::from_str(h).unwrap());
            request_host(&m)
        };
        assert_eq!(with("hall-pc:8077"), "hall-pc");
        assert_eq!(with("[::1]:8077"), "[::1]");
        assert_eq!(with("hall-pc"), "hall-pc");
        assert_eq!(request_host(&HeaderMap::new()), "127.0.0.1");
    }

    #[test]
    fn a_build_without_the_viewer_says_so_with_a_501() {
        assert_eq!(
            no_viewer(NoViewer::NotBuilt).into_response().status(),
            StatusCode::NOT_IMPLEMENTED
        );
        assert_eq!(
            no_viewer(NoViewer::NoFile("x".into()))
                .into_response()
                .status(),
            StatusCode::NOT_FOUND
        );
    }
}
