//! Planner and viewer exports of a layout, and the layout KPIs.
//!
//! One entry point, [`render`] (or [`render_input`] with every option), turns a
//! [`Layout`] into files: the CLI's `export` and the daemon's
//! `GET /api/v1/layout/export?format=…` both call it, and [`kpis`] is what
//! `GET /api/v1/layout/kpis` returns. One file per format:
//!
//! - [`vistable`]: plavis visTABLE block layout, XLSX (one row per facility, mm).
//! - [`plantsim`]: Tecnomatix Plant Simulation: layout CSV + JSON and a generated
//!   SimTalk method that reads the CSV and creates and places the objects.
//! - [`glb`]: one binary glTF of the whole layout (y-up), a named node per facility.
//! - [`svg`] and [`png`]: the floor plan, top view, changes since `previous` coloured.
//!
//! [`compare`] reads planned layouts back (layout.json, the visTABLE XLSX, the
//! Plant Simulation CSV/JSON, DXF) and compares them with an as-is layout.
//!
//! The geometry they share: [`plan`] (footprints and planner attributes of each
//! facility), [`floor`] (hall outline and usable floor area), [`kpis`],
//! [`geometry`]. Below the formats: `svg_draw` (drawing primitives of the floor
//! plan's parts) and `glb_doc` (the glTF document through `gltf-json`, and the
//! GLB container). Exports read the library and the scan but never write anywhere:
//! the caller decides where the bytes go. Same input, same bytes.
//!
//! - [`ifc`]: IFC 4 (ISO 10303-21 text written here): spatial structure, one
//!   element per facility with its placement, its model's type and mesh, and
//!   the property set `Pset_Scan2twin`.
//! - [`dxf_plan`]: the floor plan as DXF for 2D CAD: a block per model, an
//!   insert per facility, hall, structure and labels on their own layers.

pub mod compare;
pub mod dxf_plan;
mod dxf_tidy;
pub mod floor;
pub mod geometry;
pub mod glb;
mod glb_doc;
pub mod ifc;
mod ifc_body;
pub mod ifc_class;
mod ifc_step;
pub mod kpis;
pub mod plan;
pub mod plantsim;
pub mod png;
pub mod settings;
pub mod svg;
mod svg_changes;
mod svg_draw;
mod svg_legend;
pub mod vistable;

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use scan2twin_geom::layout::{diff, Diff, DiffParams, Layout, Pose};
use scan2twin_library::Library;

pub use compare::CompareSettings;
pub use floor::{Floor, FloorParams, FloorSource};
pub use kpis::Kpis;
pub use settings::{ExportSettings, IfcUnit};

/// The export formats. The API's document names it `ExportFormat`, with the
/// names `as_str` gives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
#[cfg_attr(
    feature = "openapi",
    derive(utoipa::ToSchema),
    schema(
        as = ExportFormat,
        rename_all = "lowercase",
        description = "An export's format (`GET /layout/export?format=`)."
    )
)]
pub enum Format {
    Vistable,
    Plantsim,
    Gltf,
    Svg,
    Png,
    Ifc,
    Dxf,
}

impl Format {
    pub const ALL: [Format; 7] = [
        Format::Vistable,
        Format::Plantsim,
        Format::Gltf,
        Format::Svg,
        Format::Png,
        Format::Ifc,
        Format::Dxf,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Format::Vistable => "vistable",
            Format::Plantsim => "plantsim",
            Format::Gltf => "gltf",
            Format::Svg => "svg",
            Format::Png => "png",
            Format::Ifc => "ifc",
            Format::Dxf => "dxf",
        }
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Format {
    type Err = Error;

    fn from_str(s: &str) -> Result<Format, Error> {
        Format::ALL
            .into_iter()
            .find(|f| f.as_str().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| Error::UnknownFormat(s.to_string()))
    }
}

/// One file of an export.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExportFile {
    /// Suggested file name, `{stem}.{ext}` (the stem is [`ExportInput::stem`]).
    pub name: String,
    /// IANA media type, e.g. `image/svg+xml`.
    pub media_type: &'static str,
    pub bytes: Vec<u8>,
}

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(
        "unknown export format {0:?} (expected vistable, plantsim, gltf, svg, png, ifc or dxf)"
    )]
    UnknownFormat(String),
    /// The layout holds something no export can draw (a non-rigid pose, say).
    #[error("layout: {0}")]
    BadLayout(String),
    /// Reading a model of the library failed.
    #[error(transparent)]
    Library(#[from] scan2twin_library::Error),
    /// The writer of a format failed.
    #[error("{format} export: {detail}")]
    Write { format: Format, detail: String },
}

/// Everything an export can use beyond the layout.
#[derive(Clone, Copy)]
pub struct ExportInput<'a> {
    pub layout: &'a Layout,
    /// The version before, for the floor plan's changes.
    pub previous: Option<&'a Layout>,
    /// Model meshes, footprints and tags (without: boxes of `extent_m`).
    pub library: Option<&'a Library>,
    /// The hall floor; `None`: read the scan named in `layout.scan.file`
    /// (relative paths from the working directory), else the layout's extent.
    pub floor: Option<&'a Floor>,
    /// What counts as a move on the floor plan.
    pub diff: DiffParams,
    /// Stem of the files' names (default `layout`); the SimTalk method reads `{stem}.csv`.
    pub stem: &'a str,
}

impl<'a> ExportInput<'a> {
    pub fn new(layout: &'a Layout) -> Self {
        ExportInput {
            layout,
            previous: None,
            library: None,
            floor: None,
            diff: DiffParams::default(),
            stem: "layout",
        }
    }
}

/// The exported files of `layout` in `format`.
pub fn render(
    format: Format,
    layout: &Layout,
    previous: Option<&Layout>,
    library: Option<&Library>,
    settings: &ExportSettings,
) -> Result<Vec<ExportFile>, Error> {
    let input = ExportInput {
        previous,
        library,
        ..ExportInput::new(layout)
    };
    render_input(format, &input, settings)
}

/// [`render`] with every option.
pub fn render_input(
    format: Format,
    input: &ExportInput<'_>,
    settings: &ExportSettings,
) -> Result<Vec<ExportFile>, Error> {
    let _span = tracing::info_span!("export", %format, scan = %input.layout.scan.file).entered();
    let prepared = Prepared::new(input, settings)?;
    match format {
        Format::Vistable => Ok(vec![vistable::write(&prepared, input.stem)?]),
        Format::Plantsim => plantsim::write(&prepared, input.stem, settings),
        Format::Gltf => Ok(vec![glb::write(&prepared, input.stem)?]),
        Format::Svg => Ok(vec![svg::file(&prepared, input.stem)]),
        Format::Png => Ok(vec![png::write(&prepared, input.stem)?]),
        Format::Ifc => Ok(vec![ifc::write(&prepared, input.stem, settings)?]),
        Format::Dxf => Ok(vec![dxf_plan::write(&prepared, input.stem)?]),
    }
}

/// The KPIs of `layout` (floor from its scan when readable, see [`floor`]).
pub fn kpis(
    layout: &Layout,
    library: Option<&Library>,
    settings: &ExportSettings,
) -> Result<Kpis, Error> {
    let input = ExportInput {
        library,
        ..ExportInput::new(layout)
    };
    kpis_input(&input, settings)
}

/// [`kpis`] with every option (a floor the caller keeps, say).
pub fn kpis_input(input: &ExportInput<'_>, settings: &ExportSettings) -> Result<Kpis, Error> {
    let resolved = plan::resolve(input.layout, input.library, settings)?;
    let floor = floor_for(input, &resolved, settings);
    Ok(kpis::compute(
        &resolved.facilities,
        &floor,
        settings.min_clearance_m,
    ))
}

/// The floor of `input`: given, from the scan, or from the layout's extent.
fn floor_for(
    input: &ExportInput<'_>,
    resolved: &plan::Resolved,
    settings: &ExportSettings,
) -> Floor {
    if let Some(f) = input.floor {
        return f.clone();
    }
    let file = &input.layout.scan.file;
    if !file.is_empty() {
        if let Some(f) =
            Floor::from_scan_file(Path::new(file), &Pose::identity(), &FloorParams::default())
        {
            return f;
        }
    }
    let rects: Vec<_> = resolved.facilities.iter().map(|f| f.footprint).collect();
    Floor::from_extent(&rects, settings.min_clearance_m)
}

/// What every format draws from: resolved facilities, floor, KPIs, changes.
pub struct Prepared<'a> {
    pub layout: &'a Layout,
    pub resolved: plan::Resolved,
    pub floor: Floor,
    pub kpis: Kpis,
    /// With a previous layout: the changes and its resolved facilities.
    pub changes: Option<(Diff, plan::Resolved)>,
}

impl<'a> Prepared<'a> {
    pub fn new(input: &ExportInput<'a>, settings: &ExportSettings) -> Result<Prepared<'a>, Error> {
        let resolved = plan::resolve(input.layout, input.library, settings)?;
        let floor = floor_for(input, &resolved, settings);
        let kpis = kpis::compute(&resolved.facilities, &floor, settings.min_clearance_m);
        let changes = match input.previous {
            Some(prev) => Some((
                diff(prev, input.layout, &input.diff),
                plan::resolve(prev, input.library, settings)?,
            )),
            None => None,
        };
        Ok(Prepared {
            layout: input.layout,
            resolved,
            floor,
            kpis,
            changes,
        })
    }

    /// Whether raster cell (`i` column, `j` row) holds standing structure that no
    /// facility's footprint (grown by 0.3 m) explains: the walls and columns the
    /// plan and the DXF draw.
    pub fn unexplained_structure(&self, i: usize, j: usize) -> bool {
        let r = &self.floor.raster;
        let centre = [
            r.origin[0] + (i as f64 + 0.5) * r.cell_m,
            r.origin[1] + (j as f64 + 0.5) * r.cell_m,
        ];
        r.structure.get(j * r.cols + i).copied().unwrap_or(false)
            && !self
                .resolved
                .facilities
                .iter()
                .any(|f| f.footprint.contains(centre, 0.3))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_parse_from_their_names() {
        for f in Format::ALL {
            assert_eq!(f.as_str().parse::<Format>().unwrap(), f);
        }
        assert_eq!("PNG".parse::<Format>().unwrap(), Format::Png);
        assert!("step"
            .parse::<Format>()
            .unwrap_err()
            .to_string()
            .contains("vistable"));
    }
}
