//! Reading a plan: the format by the file's extension. `.json` (scan2twin's
//! `layout.json`, or the Plant Simulation JSON of `export --format plantsim`),
//! `.xlsx` (the visTABLE sheet of `export --format vistable`, `read_xlsx`),
//! `.csv` (the Plant Simulation CSV, `read_csv`) and `.dxf` (block inserts
//! naming library models, `read_dxf`); then the plan's frame to the site's.

use std::path::Path;

use scan2twin_geom::layout::Layout;

use super::plan::{from_layout, Plan, PlanError, PlanOptions};

/// Reads the plan at `path`, its format by extension.
pub fn read_plan(path: &Path, options: &PlanOptions) -> Result<Plan, PlanError> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let read = |p: &Path| {
        std::fs::read(p).map_err(|source| PlanError::Io {
            file: p.to_path_buf(),
            source,
        })
    };
    let mut plan = match ext.as_str() {
        "json" => read_json(path, &read(path)?, options)?,
        "xlsx" => super::read_xlsx::read(path, options)?,
        "csv" => super::read_csv::read(path, &read(path)?, options)?,
        "dxf" => super::read_dxf::read(path, &read(path)?, options)?,
        _ => {
            return Err(PlanError::UnknownFormat {
                file: path.to_path_buf(),
                ext,
            })
        }
    };
    for f in &mut plan.facilities {
        f.pose = options.site_from_plan.compose(&f.pose);
    }
    Ok(plan)
}

/// A `layout.json` (with `placements`) or a Plant Simulation JSON (`facilities`).
fn read_json(path: &Path, bytes: &[u8], options: &PlanOptions) -> Result<Plan, PlanError> {
    let value: serde_json::Value = serde_json::from_slice(bytes)
        .map_err(|e| PlanError::bad(path, format!("not JSON: {e}")))?;
    if value.get("placements").is_some() {
        let layout: Layout = serde_json::from_value(value)
            .map_err(|e| PlanError::bad(path, format!("not a layout.json: {e}")))?;
        return Ok(from_layout(path, &layout));
    }
    if value.get("facilities").is_some() {
        return super::read_csv::from_plantsim_json(path, &value, options);
    }
    Err(PlanError::bad(
        path,
        "neither a layout.json (\"placements\") nor a Plant Simulation layout (\"facilities\")",
    ))
}
