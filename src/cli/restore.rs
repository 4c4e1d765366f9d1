//! `scan2twin restore DIR`: a backup of `scan2twin backup` back into a fresh
//! data folder (the configured one). Every file is checked against the
//! manifest (size, SHA-256) before anything is written; the twin database and
//! the library go where the settings put them, `models/` and `scans/` into the
//! data folder. Nothing existing is overwritten: a folder that already holds a
//! twin or a library is refused. When the data folder is another than the
//! backed-up one, the paths the databases recorded under the old folder
//! (model files, scan files) are moved to the new one.
//!
//! Restore while no daemon runs on the target folder; start it afterwards.

use std::path::Path;

use anyhow::{bail, Context, Result};

use super::backup::{
    absolute, copy_tree, sqlite_store, Manifest, FORMAT, LIBRARY, MANIFEST, MODELS, SCANS, TWIN,
    VERSION,
};
use scan2twin::config::Settings;
use scan2twin::store::backup::rewrite_prefix;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A folder `scan2twin backup` wrote.
    #[arg(value_name = "DIR")]
    pub dir: std::path::PathBuf,
}

pub fn run(args: &Args, settings: &Settings) -> Result<()> {
    let manifest = read_manifest(&args.dir)?;
    verify(&args.dir, &manifest)?;
    let twin = sqlite_store(settings, "restore", "pg_restore")?;
    let library = super::backup::sqlite_library(settings, "restore", "pg_restore")?;
    for target in [&twin, &library] {
        if target.exists() {
            bail!(
                "{}: exists already; restore goes into a fresh data folder (move it away first)",
                target.display()
            );
        }
    }
    let data = &settings.data_dir;
    std::fs::create_dir_all(data).with_context(|| format!("creating {}", data.display()))?;
    place(&args.dir.join(TWIN), &twin)?;
    let has_library = args.dir.join(LIBRARY).is_file();
    if has_library {
        place(&args.dir.join(LIBRARY), &library)?;
    }
    let models = copy_tree(&args.dir.join(MODELS), &data.join(MODELS))?;
    let scans = copy_tree(&args.dir.join(SCANS), &data.join(SCANS))?;
    let moved = relocate(
        &manifest,
        data,
        &twin,
        has_library.then_some(library.as_path()),
    )?;
    println!(
        "restored {} (taken {} from {}) into {}: twin{}, {models} model files, {scans} scan files{}",
        args.dir.display(),
        manifest.created,
        manifest.data_dir_abs,
        data.display(),
        if has_library { ", library" } else { "" },
        if moved > 0 {
            format!("; {moved} recorded paths moved to the new folder")
        } else {
            String::new()
        }
    );
    Ok(())
}

fn read_manifest(dir: &Path) -> Result<Manifest> {
    let path = dir.join(MANIFEST);
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "{}: cannot be read (not a scan2twin backup, or an unfinished one)",
            path.display()
        )
    })?;
    let manifest: Manifest = serde_json::from_str(&text).map_err(|e| {
        super::exit::BadInput(format!("{}: not a backup manifest: {e}", path.display()))
    })?;
    if manifest.format != FORMAT || manifest.version > VERSION {
        return Err(super::exit::BadInput(format!(
            "{}: format {:?} version {} is not one this scan2twin reads ({FORMAT:?} up to {VERSION})",
            path.display(),
            manifest.format,
            manifest.version
        ))
        .into());
    }
    Ok(manifest)
}

/// Every file the manifest lists is there with its size and SHA-256, and the twin is among them.
fn verify(dir: &Path, manifest: &Manifest) -> Result<()> {
    if !manifest.files.iter().any(|f| f.path == TWIN) {
        return Err(super::exit::BadInput(format!(
            "{}: the manifest lists no {TWIN}",
            dir.join(MANIFEST).display()
        ))
        .into());
    }
    for entry in &manifest.files {
        let path = dir.join(&entry.path);
        let bytes = std::fs::metadata(&path)
            .with_context(|| format!("{}: listed in the manifest but missing", path.display()))?
            .len();
        let sha256 = scan2twin::library::import::sha256_file(&path)?;
        if bytes != entry.bytes || sha256 != entry.sha256 {
            return Err(super::exit::BadInput(format!(
                "{}: damaged: {bytes} bytes, SHA-256 {sha256}; the manifest says {} bytes, {}",
                path.display(),
                entry.bytes,
                entry.sha256
            ))
            .into());
        }
    }
    Ok(())
}

/// Copies one database file to where the settings want it (never overwriting).
fn place(from: &Path, to: &Path) -> Result<()> {
    if let Some(dir) = to.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut out = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(to)
        .with_context(|| format!("creating {}", to.display()))?;
    let mut input =
        std::fs::File::open(from).with_context(|| format!("reading {}", from.display()))?;
    std::io::copy(&mut input, &mut out)
        .with_context(|| format!("copying {} to {}", from.display(), to.display()))?;
    out.sync_all()
        .with_context(|| format!("writing {}", to.display()))?;
    Ok(())
}

/// Rewrites the model and scan paths recorded under the backed-up data folder
/// (as configured and as an absolute path) to the new one; returns how many moved.
fn relocate(
    manifest: &Manifest,
    data: &Path,
    twin: &Path,
    library: Option<&Path>,
) -> Result<usize> {
    let new_abs = absolute(data);
    let mut moved = 0;
    for old in [&manifest.data_dir_abs, &manifest.data_dir] {
        let old = Path::new(old);
        if old == new_abs || old == data {
            continue;
        }
        let (old_scans, new_scans) = (old.join(SCANS), new_abs.join(SCANS));
        moved += rewrite_prefix(
            twin,
            "scans",
            "path",
            &old_scans.display().to_string(),
            &new_scans.display().to_string(),
        )?;
        if let Some(library) = library {
            let (old_models, new_models) = (old.join(MODELS), new_abs.join(MODELS));
            moved += rewrite_prefix(
                library,
                "models",
                "path",
                &old_models.display().to_string(),
                &new_models.display().to_string(),
            )?;
        }
    }
    Ok(moved)
}
