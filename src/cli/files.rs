//! The files several commands share: reading a layout.json or regions.json
//! (naming the file in every error), opening an existing model library, and
//! refusing an output folder that does not exist before any work is done.
//! The commands (`diff`, `register`, `export`, `segment`, `simulate`,
//! `library`, `from_scan`) use it; it uses none of them.

use std::path::{Path, PathBuf};

use anyhow::Result;

use scan2twin::cloud::Aabb;
use scan2twin::config::Settings;
use scan2twin::layout::Layout;
use scan2twin::library::{Library, LibraryLocation};
use scan2twin::register::pipeline::RegionInput;
use scan2twin::segment::RegionsFile;

use super::exit::{BadInput, UsageError};

/// Reads a layout.json, naming the file in every error.
pub fn read_layout(path: &Path) -> Result<Layout> {
    let text = std::fs::read_to_string(path).map_err(|e| scan2twin::io::Error::io(path, e))?;
    serde_json::from_str(&text)
        .map_err(|e| scan2twin::io::Error::format(path, format!("not a layout.json: {e}")))
        .map_err(anyhow::Error::from)
}

/// Reads a regions.json; region ids must be unique.
pub fn read_regions(path: &Path) -> Result<Vec<RegionInput>> {
    let text = std::fs::read_to_string(path).map_err(|e| scan2twin::io::Error::io(path, e))?;
    let file: RegionsFile = serde_json::from_str(&text)
        .map_err(|e| scan2twin::io::Error::format(path, format!("not a regions.json: {e}")))?;
    let mut seen = std::collections::BTreeSet::new();
    if let Some(r) = file.regions.iter().find(|r| !seen.insert(r.id.as_str())) {
        return Err(scan2twin::io::Error::format(
            path,
            format!("region id {:?} appears more than once; ids name facilities' regions and must be unique", r.id),
        )
        .into());
    }
    Ok(file
        .regions
        .into_iter()
        .map(|r| RegionInput {
            bounds: Aabb::from_corners(r.min, r.max),
            id: r.id,
        })
        .collect())
}

/// Refuses an output path whose folder does not exist, before any work is done.
pub fn check_out_dir(out: &Path) -> Result<()> {
    let dir = out.parent().filter(|d| !d.as_os_str().is_empty());
    if let Some(dir) = dir {
        if !dir.is_dir() {
            return Err(UsageError(format!(
                "{}: the output folder {} does not exist",
                out.display(),
                dir.display()
            ))
            .into());
        }
    }
    Ok(())
}

/// An existing library: reading or editing commands never create one (a typo
/// in `--db` must not look like an empty library). Without `--db` it is the
/// library `[library]` names: the SQLite file, or the fleet's PostgreSQL catalogue.
pub fn open_library(db: &Option<PathBuf>, settings: &Settings) -> Result<Library> {
    let location = library_location(db, settings)?;
    if !location.exists() {
        return Err(BadInput(format!(
            "{location}: no model library there (create one with `scan2twin library import --db {location} FILES…`)"
        ))
        .into());
    }
    Ok(location.open()?)
}

/// `--db FILE` (a SQLite file), else the library `[library]` names.
pub fn library_location(db: &Option<PathBuf>, settings: &Settings) -> Result<LibraryLocation> {
    match db {
        Some(path) => Ok(LibraryLocation::Sqlite(path.clone())),
        None => Ok(settings.library_location()?),
    }
}
