//! `GET /`: the dashboard, one self-contained page (no build step) that reads
//! the API: an interactive floor plan of any layout version (inline SVG from
//! `/api/v1/layout/plan`: pan, zoom, hover, select), the facility table, the
//! latest changes, the KPIs, live updates from `/api/v1/events`, a person's
//! confirm / other-model edits through `PUT /api/v1/facilities/{id}`, the
//! version on screen against a stored plan (`/api/v1/plans`, `/layout/compare`),
//! and the planner's workbench (docs/workbench.md): regions drawn on the plan
//! (`/regions`), re-registration (`/facilities/{id}/register`), drag and turn
//! (through `PUT`), deviation maps (`/facilities/{id}/deviation`), and a
//! selected facility's link into 3-D (`/viewer?facility=…`, shown when the
//! daemon serves the viewer: [`super::viewer`]). With several sites
//! (`/api/v1/sites`, [`super::sites`]) it opens with their overview and a
//! site picker, and every panel reads the chosen site's routes
//! (`/api/v1/sites/{site}/…`), the choice kept in the page's URL (`?site=…`;
//! docs/sites.md).

use axum::response::Html;

const PAGE: &str = include_str!("dashboard.html");

pub async fn page() -> Html<&'static str> {
    Html(PAGE)
}
