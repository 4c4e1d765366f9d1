//! `scan2twin library import-from-scan SCAN (--region R.json | --facility F-… --layout L.json) --name NAME`:
//! a machine without CAD becomes a library model from its own points
//! ([`scan2twin::scanned`]). With `--facility` the layout's placement switches
//! to the new model (written to `--out`, else back to `--layout`); prints one
//! JSON object: the model, its file, the points kept and removed, the facility.

use std::path::{Path, PathBuf};

use anyhow::Result;
use serde_json::json;

use scan2twin::config::Settings;
use scan2twin::layout::Layout;
use scan2twin::scanned::{self, box_of, CutBox, CutParams, Source};

use super::exit::BadInput;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scan holding the machine (any scan format).
    #[arg(value_name = "SCAN")]
    pub scan: PathBuf,
    /// The model library to add the model to (default: var/library.sqlite, or the config's `library`).
    #[arg(long, value_name = "FILE")]
    pub db: Option<PathBuf>,
    /// The new model's name (letters, digits, '_', '-', '.'; it names its file).
    #[arg(long, value_name = "NAME")]
    pub name: String,
    /// A regions.json whose region boxes the machine (docs/formats.md).
    #[arg(
        long,
        value_name = "R.json",
        required_unless_present = "facility",
        conflicts_with = "facility"
    )]
    pub region: Option<PathBuf>,
    /// Which region of --region, by id (needed when the file holds several).
    #[arg(long, value_name = "ID", requires = "region")]
    pub region_id: Option<String>,
    /// The facility (usually a dummy) of --layout whose box holds the machine.
    #[arg(long, value_name = "F-…", requires = "layout")]
    pub facility: Option<String>,
    /// The layout that places --facility (layout.json of this scan).
    #[arg(long, value_name = "LAYOUT.json")]
    pub layout: Option<PathBuf>,
    /// Where the layout with the facility switched to the new model goes (default: --layout itself).
    #[arg(long, value_name = "LAYOUT.json", requires = "facility")]
    pub out: Option<PathBuf>,
    /// Grow the box by this on every side before cutting (m).
    #[arg(long, value_name = "M", default_value_t = CutParams::default().margin_m)]
    pub margin_m: f64,
}

pub fn run(args: &Args, settings: &Settings) -> Result<()> {
    // Refused, named, before any work when the library does not exist.
    let mut library = super::files::open_library(&args.db, settings)?;
    let layout = args
        .layout
        .as_deref()
        .map(super::files::read_layout)
        .transpose()?;
    let cut_box = match (&args.facility, &layout) {
        (Some(id), Some(layout)) => facility_box(layout, id, args.layout.as_deref())?,
        _ => region_box(args)?,
    };
    // Through the ingest (bounded memory, the resolution the pipeline tracks with).
    let file = scan2twin::ingest::ingest(&args.scan, &settings.ingest, None)?;
    let source = Source {
        scan: layout
            .as_ref()
            .and_then(|l| l.scan.id.clone())
            .unwrap_or_else(|| args.scan.display().to_string()),
        facility: args.facility.clone(),
    };
    let params = CutParams {
        margin_m: args.margin_m,
        ..CutParams::default()
    };
    let made = scanned::import_from_scan(
        &mut library,
        &file.cloud,
        &cut_box,
        &args.name,
        &source,
        &params,
    )
    .map_err(|e| match e {
        scanned::Error::Cut(_) | scanned::Error::BadName(..) | scanned::Error::NameTaken(_) => {
            anyhow::Error::from(BadInput(format!("{}: {e}", args.scan.display())))
        }
        other => other.into(),
    })?;
    let mut written = None;
    if let (Some(id), Some(layout)) = (&args.facility, &layout) {
        let (switched, _) = scanned::adopt(layout, id, &made)?;
        let out = args.out.clone().or_else(|| args.layout.clone());
        if let Some(out) = out {
            write_layout(&out, &switched)?;
            written = Some(out);
        }
    }
    let c = &made.cut;
    let report = json!({
        "model": made.imported.model,
        "status": made.imported.status,
        "file": made.file,
        "world_from_model": made.world_from_model.to_rows(),
        "points": c.points.len(),
        "removed": {"floor": c.floor, "strays": c.strays, "neighbours": c.neighbours},
        "facility": args.facility,
        "layout": written,
    });
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}

fn facility_box(layout: &Layout, id: &str, path: Option<&Path>) -> Result<CutBox> {
    let p = layout.facility(id).ok_or_else(|| {
        BadInput(format!(
            "{}: no facility {id} in this layout (it holds {})",
            path.map_or_else(String::new, |p| p.display().to_string()),
            layout
                .placements
                .iter()
                .map(|p| p.facility.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ))
    })?;
    Ok(box_of(p))
}

fn region_box(args: &Args) -> Result<CutBox> {
    let Some(path) = &args.region else {
        return Err(
            BadInput("give --region R.json or --facility F-… --layout L.json".into()).into(),
        );
    };
    // As `register --regions` reads it: corners in any order, ids unique.
    let regions = super::files::read_regions(path)?;
    let region = match (&args.region_id, regions.as_slice()) {
        (Some(id), regions) => regions
            .iter()
            .find(|r| &r.id == id)
            .ok_or_else(|| BadInput(format!("{}: no region {id:?} in it", path.display())))?,
        (None, [one]) => one,
        (None, []) => return Err(BadInput(format!("{}: holds no region", path.display())).into()),
        (None, _) => {
            return Err(BadInput(format!(
                "{}: holds {} regions; say which with --region-id",
                path.display(),
                regions.len()
            ))
            .into())
        }
    };
    Ok(CutBox::between(region.bounds.min, region.bounds.max))
}

fn write_layout(path: &Path, layout: &Layout) -> Result<()> {
    let text = serde_json::to_string_pretty(layout)?;
    let part = path.with_extension("json.part");
    std::fs::write(&part, text).map_err(|e| scan2twin::io::Error::io(&part, e))?;
    std::fs::rename(&part, path).map_err(|e| scan2twin::io::Error::io(path, e))?;
    Ok(())
}
