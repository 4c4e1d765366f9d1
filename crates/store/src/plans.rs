//! Planned layouts (issue 34): a planner's layout uploaded by name, kept with
//! who uploaded it, when, and the file it was read from (name, format, size,
//! SHA-256), so `GET /api/v1/layout/compare?planned=ID` compares the as-is
//! layout against it.
//!
//! The store keeps the plan *as read* — the readers (layout.json, visTABLE
//! XLSX, Plant Simulation CSV, DXF) live in the export crate, a layer above —
//! as the JSON of whatever type the caller hands it ([`Store::insert_plan`],
//! [`Store::plan`]); so a stored plan compares exactly as the file did when
//! it was uploaded, and the store stays blind to the planners' formats.
//! Ids are never reused, also after a removal.

use serde::de::DeserializeOwned;
use serde::Serialize;

use super::sql::{args, Row, Value};
use super::{now_rfc3339, to_json, Result, SiteStore};

/// A stored plan's header: everything but the planned facilities.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanInfo {
    pub id: i64,
    /// The name the planner gave it.
    pub name: String,
    /// What it was read as (`layout`, `vistable`, `plantsim`, `dxf`).
    pub format: String,
    /// The length unit its coordinates were read in (`mm`, `m`, …).
    pub unit: String,
    /// The uploaded file's name, and its size and SHA-256 (hex).
    pub file_name: String,
    pub bytes: i64,
    pub sha256: String,
    /// How many planned facilities it holds.
    pub facilities: i64,
    /// When it was stored (RFC 3339, UTC).
    pub uploaded_at: String,
    /// The token's name of who uploaded it (absent without tokens).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub by: Option<String>,
}

/// What [`Store::insert_plan`] stores besides the plan itself.
#[derive(Debug, Clone, PartialEq)]
pub struct NewPlan<'a> {
    pub name: &'a str,
    pub format: &'a str,
    pub unit: &'a str,
    pub file_name: &'a str,
    pub bytes: i64,
    pub sha256: &'a str,
    pub facilities: i64,
    pub by: Option<&'a str>,
}

/// The header columns, in [`row_to_plan`]'s order.
const PLAN_COLUMNS: &str =
    "id, name, format, unit, file_name, bytes, sha256, facilities, uploaded_at, actor";

impl SiteStore<'_> {
    /// Stores `plan` (its JSON) under `new`'s header; the header with its new id.
    pub fn insert_plan<T: Serialize + ?Sized>(
        &mut self,
        new: &NewPlan<'_>,
        plan: &T,
    ) -> Result<PlanInfo> {
        let body = Value::Json(to_json(plan)?);
        let uploaded_at = now_rfc3339();
        let site = self.site;
        self.store.write(|c| {
            let row = c.query_one(
                &format!(
                    "INSERT INTO plans (name, format, unit, file_name, bytes, sha256, facilities, uploaded_at, actor, plan, site)
                     VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11) RETURNING {PLAN_COLUMNS}"
                ),
                args![
                    new.name,
                    new.format,
                    new.unit,
                    new.file_name,
                    new.bytes,
                    new.sha256,
                    new.facilities,
                    uploaded_at.as_str(),
                    new.by,
                    body,
                    site
                ],
            )?;
            row_to_plan(&row)
        })
    }

    /// Every plan's header of the site, oldest first.
    pub fn plans(&mut self) -> Result<Vec<PlanInfo>> {
        let site = self.site;
        self.store.with_conn(|c| {
            c.query(
                &format!("SELECT {PLAN_COLUMNS} FROM plans WHERE site = ?1 ORDER BY id"),
                args![site],
            )?
            .iter()
            .map(row_to_plan)
            .collect()
        })
    }

    /// One plan: its header and the plan read back as `T`; `None` when no plan has the id.
    pub fn plan<T: DeserializeOwned>(&mut self, id: i64) -> Result<Option<(PlanInfo, T)>> {
        let site = self.site;
        self.store.with_conn(|c| {
            let Some(row) = c.query_opt(
                &format!("SELECT {PLAN_COLUMNS}, plan FROM plans WHERE id = ?1 AND site = ?2"),
                args![id, site],
            )?
            else {
                return Ok(None);
            };
            let info = row_to_plan(&row)?;
            let plan = serde_json::from_str(&row.text(10)?)
                .map_err(|e| c.damaged(format!("plan {id}: {e}")))?;
            Ok(Some((info, plan)))
        })
    }

    /// Removes a plan; its header, or `None` when no plan has the id.
    pub fn delete_plan(&mut self, id: i64) -> Result<Option<PlanInfo>> {
        let site = self.site;
        self.store.write(|c| {
            let gone = c.query_opt(
                &format!("DELETE FROM plans WHERE id = ?1 AND site = ?2 RETURNING {PLAN_COLUMNS}"),
                args![id, site],
            )?;
            gone.as_ref().map(row_to_plan).transpose()
        })
    }
}

fn row_to_plan(r: &Row) -> Result<PlanInfo> {
    Ok(PlanInfo {
        id: r.int(0)?,
        name: r.text(1)?,
        format: r.text(2)?,
        unit: r.text(3)?,
        file_name: r.text(4)?,
        bytes: r.int(5)?,
        sha256: r.text(6)?,
        facilities: r.int(7)?,
        uploaded_at: r.text(8)?,
        by: r.opt_text(9)?,
    })
}
