//! The HTTP API under `/api/v1` (DESIGN.md), one file per group of routes.
//!
//! Reads go to the store on blocking threads; who may call what is [`auth`]
//! (named tokens with roles, `Authorization: Bearer <token>`); edits of the
//! layout are optimistic ([`precondition`]: `ETag`, `If-Match`, 412);
//! JSON bodies are limited to 1 MiB, uploads to `[server] max_upload_mb`;
//! requests other than uploads and streams time out ([`limits`]). Every error,
//! including unknown routes and wrong methods, is `{"error": "…"}` with its
//! status. `/openapi.json` documents every route ([`openapi`]). The probes
//! `/livez`, `/readyz` ([`health`]) and `/metrics` ([`metrics_http`], which also
//! counts every request) sit at the root, outside `/api/v1`;
//! uploads pass the start-up and disk [`gate`]. Every route is also served
//! under `/api/v1/sites/{site}/…` for one site ([`sites`]).

mod audit;
pub mod auth;
mod compare;
mod dashboard;
mod deviation;
mod edit;
mod error;
mod errors_doc;
mod export;
mod floorplan;
mod gate;
mod health;
mod http_layers;
mod layout;
mod limits;
mod live;
mod metrics_http;
mod model;
mod models;
pub mod openapi;
mod page;
mod plans;
mod precondition;
mod regions;
mod register;
mod scanned;
mod scans;
pub mod schemas;
pub mod site;
pub mod sites;
mod viewer;
mod whoami;
mod workbench;

use std::sync::Arc;

use axum::extract::{DefaultBodyLimit, Request};
use axum::http::StatusCode;
use axum::middleware;
use axum::routing::get;
use axum::{Extension, Router};
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

pub use error::ApiError;

use crate::config::ServerSettings;
use crate::state::Hub;

/// Largest JSON body, bytes.
const MAX_JSON_BYTES: usize = 1 << 20;

/// The whole API on `hub`.
pub fn router(hub: Arc<Hub>) -> Router {
    let (api, _) = routes(&hub.settings.server).split_for_parts();
    let doc = openapi::Document(Arc::new(
        serde_json::to_string_pretty(&openapi()).unwrap_or_default(),
    ));
    let api = api
        .layer(Extension(doc))
        .method_not_allowed_fallback(method_not_allowed)
        .fallback(not_found);
    let (probes, _) = probes().split_for_parts();
    let (viewer, _) = viewer::routes().split_for_parts();
    let counted = middleware::from_fn_with_state(hub.clone(), metrics_http::record);
    let server = hub.settings.server.clone();
    let app = Router::new()
        .route("/", get(dashboard::page))
        .merge(probes.route_layer(counted.clone()))
        .merge(viewer.route_layer(counted.clone()))
        .nest("/api/v1", api.route_layer(counted))
        .fallback(not_found)
        .layer(middleware::from_fn_with_state(hub.clone(), gate::uploads))
        .layer(middleware::from_fn_with_state(hub.clone(), auth::authorise))
        .with_state(hub.clone());
    // `/api/v1/sites/{site}/…` is taken apart before the routes see the path
    // (around the whole router, whose routing then runs on the rest).
    let sites = middleware::from_fn_with_state(hub, sites::address);
    let app = Router::new().fallback_service(app).layer(sites);
    http_layers::wrap(app, &server)
}

/// The OpenAPI document of [`router`] (the same `routes!` build both).
pub fn openapi() -> utoipa::openapi::OpenApi {
    let nested = OpenApiRouter::with_openapi(openapi::ApiDoc::openapi())
        .merge(probes())
        .merge(viewer::routes())
        .nest("/api/v1", routes(&ServerSettings::default()));
    let mut doc = nested.into_openapi();
    gate::document(&mut doc);
    errors_doc::document(&mut doc);
    http_layers::document(&mut doc);
    doc
}

/// The routes at the root, where probes and scrapers look: `/livez`,
/// `/readyz`, `/metrics`.
fn probes() -> OpenApiRouter<Arc<Hub>> {
    OpenApiRouter::new()
        .routes(routes!(health::livez))
        .routes(routes!(health::readyz))
        .routes(routes!(metrics_http::metrics))
}

/// Every route, each through `routes!` so it is in the document by construction.
fn routes(server: &ServerSettings) -> OpenApiRouter<Arc<Hub>> {
    let limit = limits::Limit::requests(server);
    let uploads = OpenApiRouter::new()
        .routes(routes!(scans::upload))
        .routes(routes!(models::upload))
        .routes(routes!(plans::upload))
        .layer(DefaultBodyLimit::disable());
    // Streams and long work (a model's conversion, a scanned model, the
    // workbench's fits): not cut by a timeout, which would only waste the
    // work already under way.
    // The renders compute a floor plan: cut by their own, longer limit.
    let renders = OpenApiRouter::new()
        .routes(routes!(export::export))
        .routes(routes!(export::kpis))
        .routes(routes!(compare::report))
        .routes(routes!(compare::svg))
        .routes(routes!(floorplan::plan));
    let renders = limits::limited(renders, limits::Limit::exports(server));
    let long = OpenApiRouter::new()
        .routes(routes!(live::events))
        .routes(routes!(model::file))
        .routes(routes!(scanned::create))
        // The workbench (issue 35): registrations of a box, deviation maps.
        .routes(routes!(regions::candidates))
        .routes(routes!(regions::accept))
        .routes(routes!(register::register))
        .routes(routes!(deviation::deviation));
    OpenApiRouter::new()
        .routes(routes!(live::health))
        .routes(routes!(live::metrics))
        .routes(routes!(openapi::document))
        .routes(routes!(models::list))
        .routes(routes!(models::filter))
        .routes(routes!(model::one, model::put, model::delete))
        .routes(routes!(model::thumbnail))
        .routes(routes!(scans::list))
        .routes(routes!(scans::one))
        .routes(routes!(layout::layout))
        .routes(routes!(layout::versions))
        .routes(routes!(layout::facilities))
        .routes(routes!(edit::put))
        .routes(routes!(layout::history))
        .routes(routes!(layout::changes))
        .routes(routes!(audit::list))
        .routes(routes!(plans::list))
        .routes(routes!(plans::one, plans::delete))
        .routes(routes!(whoami::whoami))
        .routes(routes!(sites::list))
        .routes(routes!(sites::one))
        .layer(DefaultBodyLimit::max(MAX_JSON_BYTES))
        .layer(limits::timeout(limit.after))
        .layer(middleware::map_response_with_state(
            limit,
            limits::explain_timeout,
        ))
        .merge(long)
        .merge(renders)
        .merge(uploads)
}

async fn not_found(req: Request) -> ApiError {
    ApiError::not_found(format!("no route {} {}", req.method(), req.uri().path()))
}

async fn method_not_allowed(req: Request) -> ApiError {
    ApiError::new(
        StatusCode::METHOD_NOT_ALLOWED,
        format!("{} is not allowed on {}", req.method(), req.uri().path()),
    )
}
