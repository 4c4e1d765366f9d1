//! `GET /`: the dashboard, one self-contained page (no build step) that reads
//! the API: the floor plan of any layout version, the facility table, the
//! latest changes, the KPIs, live updates from `/api/v1/events`, and a person's
//! confirm / other-model edits through `PUT /api/v1/facilities/{id}`, and the
//! version on screen against a stored plan (`/api/v1/plans`, `/layout/compare`).

use axum::response::Html;

const PAGE: &str = include_str!("dashboard.html");

pub async fn page() -> Html<&'static str> {
    Html(PAGE)
}
