//! A planned layout as read from a planner's file: which model should stand
//! where, with the facility id when the file carries one.
//!
//! The types every reader fills (`read` picks the reader by extension): the
//! plan, its facilities, the options for what a file does not say, the
//! errors. Every reader ends in the site frame in metres: lengths by the file's
//! stated unit (or [`PlanOptions::unit`]), then [`PlanOptions::site_from_plan`]
//! for a plan drawn about another origin.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use scan2twin_geom::layout::{Layout, Placement, Pose, Status};
use scan2twin_geom::units::LengthUnit;

/// The formats a plan is read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanFormat {
    /// scan2twin's own `layout.json`.
    Layout,
    /// The visTABLE XLSX of `export --format vistable`.
    Vistable,
    /// The Plant Simulation CSV or JSON of `export --format plantsim`.
    Plantsim,
    /// A DXF floor plan whose block inserts name library models.
    Dxf,
}

/// How to read a plan whose file does not say everything.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanOptions {
    /// The length unit of the plan's coordinates; `None`: what the file states
    /// (column headers, `$INSUNITS`, `units`), millimetres where it states none.
    pub unit: Option<LengthUnit>,
    /// From the plan's frame (after the unit) to the site frame. Identity for
    /// the files scan2twin writes.
    pub site_from_plan: Pose,
    /// DXF block name → library model name, for blocks not named after a model.
    pub block_models: BTreeMap<String, String>,
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            unit: None,
            site_from_plan: Pose::identity(),
            block_models: BTreeMap::new(),
        }
    }
}

/// One planned facility, site frame, metres.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedFacility {
    /// The facility id when the plan carries one.
    pub facility: Option<String>,
    pub model: String,
    /// `world_from_model` as planned.
    pub pose: Pose,
    /// Length, width, height when the plan states them (m).
    pub extent_m: Option<[f64; 3]>,
    /// Where it is in the file, for messages: `row 5`, `INSERT 2A`, `placement 3`.
    pub source: String,
}

/// A plan as read.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub file: PathBuf,
    pub format: PlanFormat,
    /// The unit the coordinates were read in.
    pub unit: LengthUnit,
    pub facilities: Vec<PlannedFacility>,
}

/// Why a plan could not be read; every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error("{}: {source}", file.display())]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {detail}", file.display())]
    Bad { file: PathBuf, detail: String },
    #[error("{}: unknown plan format {ext:?} (expected .json, .xlsx, .csv or .dxf)", file.display())]
    UnknownFormat { file: PathBuf, ext: String },
}

impl PlanError {
    pub(crate) fn bad(file: &Path, detail: impl Into<String>) -> PlanError {
        PlanError::Bad {
            file: file.to_path_buf(),
            detail: detail.into(),
        }
    }
}

/// The plan of a `layout.json` (metres, poses as written).
pub fn from_layout(path: &Path, layout: &Layout) -> Plan {
    let facilities = layout
        .placements
        .iter()
        .enumerate()
        .map(|(i, p)| PlannedFacility {
            facility: (!p.facility.trim().is_empty()).then(|| p.facility.clone()),
            model: p.model.clone(),
            pose: p.pose(),
            extent_m: Some(p.extent_m),
            source: format!("placement {}", i + 1),
        })
        .collect();
    Plan {
        file: path.to_path_buf(),
        format: PlanFormat::Layout,
        unit: LengthUnit::M,
        facilities,
    }
}

impl Plan {
    /// The plan as a layout, for footprints and KPIs: a facility without an id
    /// is named after its place in the file (`plan:row 5`). `extent_of` gives
    /// an extent where the plan states none.
    pub fn to_layout(&self, extent_of: impl Fn(&str) -> Option<[f64; 3]>) -> Layout {
        let placements = self
            .facilities
            .iter()
            .map(|f| {
                let id = f
                    .facility
                    .clone()
                    .unwrap_or_else(|| format!("plan:{}", f.source));
                let status = if f.model == scan2twin_geom::layout::DUMMY_MODEL {
                    Status::Dummy
                } else {
                    Status::Placed
                };
                let extent = f
                    .extent_m
                    .or_else(|| extent_of(&f.model))
                    .unwrap_or([0.0; 3]);
                Placement::new(id, f.model.clone(), status, &f.pose, extent)
            })
            .collect();
        Layout {
            placements,
            ..Layout::default()
        }
    }
}

/// A block map: a table of block name = model name, TOML (`"PRESS-01" =
/// "press"`) or, for a `.json` file, JSON (`{"PRESS-01": "press"}`).
pub fn read_block_map(path: &Path) -> Result<BTreeMap<String, String>, PlanError> {
    let text = std::fs::read_to_string(path).map_err(|source| PlanError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    let json = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let parsed = if json {
        serde_json::from_str::<BTreeMap<String, String>>(&text).map_err(|e| e.to_string())
    } else {
        toml::from_str::<BTreeMap<String, String>>(&text).map_err(|e| e.to_string())
    };
    parsed.map_err(|e| PlanError::bad(path, format!("not a table of block name = model name: {e}")))
}

/// The metres per unit of `stated` (a file's own word), unless `options` says otherwise.
pub(crate) fn unit_of(options: &PlanOptions, stated: Option<LengthUnit>) -> LengthUnit {
    options.unit.or(stated).unwrap_or(LengthUnit::Mm)
}

/// The pose of a planned facility: model origin `xyz_m` turned `yaw_deg` about z.
pub(crate) fn planned_pose(xyz_m: [f64; 3], yaw_deg: f64) -> Pose {
    Pose::from_xyz_yaw(xyz_m, yaw_deg)
}
