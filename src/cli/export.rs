//! `scan2twin export LAYOUT.json --format … --out PATH [--library F] [--previous OLD.json]`:
//! planner, viewer, BIM (IFC) and CAD (DXF) exports, and the layout's KPIs on stdout.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use scan2twin::config::Settings;
use scan2twin::export::{self, ExportInput, Floor, FloorParams, Format};
use scan2twin::layout::{Layout, Pose};
use scan2twin::library::{Library, LibraryLocation};

use super::exit::BadInput;
use super::files::read_layout;

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Formats:
  vistable  plavis visTABLE block layout (XLSX): one row per facility in mm, a KPI sheet
  plantsim  Plant Simulation: STEM.csv, STEM.json and STEM_import.st (a SimTalk method
            that reads STEM.csv), all written beside PATH, STEM being PATH's file stem
  gltf      one GLB of the whole layout (y-up), a named node per facility
  svg, png  floor plan: footprints, labels, KPIs, changes since --previous
  ifc       IFC 4 (BIM): site, building, storey; one element per facility with its
            placement, its model's type and mesh, and the property set Pset_Scan2twin
  dxf       DXF floor plan (mm): a block per model, an insert per facility on its
            model's layer, hall outline, structure and labels (compare reads it back)

The hall outline and usable floor area come from the scan named in the layout
(scan.file, relative to the working directory or the layout's folder) when it is
readable, else from the layout's extent. The KPIs (floor utilisation, per-layer
areas, clearances) are printed as JSON on stdout with the files written.")]
pub struct Args {
    /// The layout.json to export.
    pub layout: PathBuf,
    /// What to write.
    #[arg(long, value_enum)]
    pub format: Format,
    /// The file to write (for plantsim: its stem names the files beside it).
    #[arg(long, value_name = "PATH")]
    pub out: PathBuf,
    /// The model library (meshes, footprints, tags). Default: the configured
    /// library if it exists; without one, facilities are boxes of their extent.
    #[arg(long, value_name = "F")]
    pub library: Option<PathBuf>,
    /// The version before: the floor plan colours what changed since.
    #[arg(long, value_name = "OLD.json")]
    pub previous: Option<PathBuf>,
}

pub fn run(args: &Args, settings: &Settings) -> Result<()> {
    let layout = read_layout(&args.layout)?;
    let previous = args.previous.as_deref().map(read_layout).transpose()?;
    let library = open_library(args.library.as_deref(), settings)?;
    let floor = scan_floor(&layout, &args.layout);
    let stem = args
        .out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "layout".into());
    let input = ExportInput {
        previous: previous.as_ref(),
        library: library.as_ref(),
        floor: floor.as_ref(),
        diff: settings.diff,
        stem: &stem,
        ..ExportInput::new(&layout)
    };
    let bad_layout = |e: export::Error| match e {
        export::Error::BadLayout(detail) => {
            anyhow::Error::from(BadInput(format!("{}: {detail}", args.layout.display())))
        }
        other => anyhow::Error::from(other),
    };
    let files = export::render_input(args.format, &input, &settings.export).map_err(bad_layout)?;
    let kpis = export::kpis_input(&input, &settings.export).map_err(bad_layout)?;
    let dir = args.out.parent().unwrap_or(Path::new(""));
    if !dir.as_os_str().is_empty() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut written = Vec::new();
    for f in &files {
        let path = if files.len() == 1 {
            args.out.clone()
        } else {
            dir.join(&f.name)
        };
        std::fs::write(&path, &f.bytes).with_context(|| format!("writing {}", path.display()))?;
        written.push(path.display().to_string());
    }
    let report =
        serde_json::json!({"format": args.format.as_str(), "files": written, "kpis": kpis});
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}

/// The library given (it must exist), else the configured one if it exists.
pub(super) fn open_library(given: Option<&Path>, settings: &Settings) -> Result<Option<Library>> {
    let location = match given {
        Some(p) if !p.is_file() => {
            return Err(BadInput(format!("{}: no such model library", p.display())).into())
        }
        Some(p) => LibraryLocation::Sqlite(p.to_path_buf()),
        // The library `[library]` names (SQLite or PostgreSQL), when there is one.
        None => match settings.library_location()? {
            l if l.exists() => l,
            _ => return Ok(None),
        },
    };
    Ok(Some(location.open()?))
}

/// The floor of the layout's scan: its path as written, else beside the layout.
pub(super) fn scan_floor(layout: &Layout, layout_path: &Path) -> Option<Floor> {
    let file = Path::new(&layout.scan.file);
    if layout.scan.file.is_empty() {
        return None;
    }
    let beside = layout_path.parent().map(|d| d.join(file));
    let found = std::iter::once(file.to_path_buf())
        .chain(beside)
        .find(|p| p.is_file());
    match found {
        Some(p) => Floor::from_scan_file(&p, &Pose::identity(), &FloorParams::default()),
        None => {
            tracing::warn!(
                "scan {} not found: the floor is the layout's extent",
                file.display()
            );
            None
        }
    }
}
