//! `scan2twin backup DIR [--with-scans]`: a copy of what the twin cannot be
//! rebuilt without, taken while the daemon runs — the twin database and the
//! model library (SQLite's online backup API: each is one consistent moment,
//! `scan2twin::store::backup`), the library's own model files (`models/`),
//! and with `--with-scans` the scan files (`scans/`). `manifest.json`, written
//! last, lists every file with its size and SHA-256; `restore` checks them.
//!
//! A PostgreSQL store is backed up with PostgreSQL's tools (`pg_dump`,
//! docs/daemon.md); this command then refuses and says so.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use scan2twin::config::Settings;
use scan2twin::library::LibraryLocation;
use scan2twin::store::backup::snapshot_sqlite;
use scan2twin::store::StoreUrl;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The folder to write the backup into (created; must be empty).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// Also copy the scan files (`<data_dir>/scans/`; large).
    #[arg(long)]
    pub with_scans: bool,
}

/// What `manifest.json` says of a backup.
#[derive(Debug, Serialize, Deserialize)]
pub(super) struct Manifest {
    /// Always [`FORMAT`].
    pub format: String,
    /// The manifest's version, [`VERSION`].
    pub version: u32,
    /// When the backup was taken (RFC 3339, UTC).
    pub created: String,
    /// The scan2twin version that took it.
    pub scan2twin: String,
    /// The data folder backed up, as configured and as an absolute path.
    pub data_dir: String,
    pub data_dir_abs: String,
    /// Every file, paths relative to the backup folder.
    pub files: Vec<Entry>,
}

/// One file of a backup.
#[derive(Debug, Serialize, Deserialize)]
pub(super) struct Entry {
    pub path: String,
    pub bytes: u64,
    pub sha256: String,
}

pub(super) const FORMAT: &str = "scan2twin-backup";
pub(super) const VERSION: u32 = 1;
/// Names inside a backup folder.
pub(super) const TWIN: &str = "twin.sqlite";
pub(super) const LIBRARY: &str = "library.sqlite";
pub(super) const MODELS: &str = "models";
pub(super) const SCANS: &str = "scans";
pub(super) const MANIFEST: &str = "manifest.json";

pub fn run(args: &Args, settings: &Settings) -> Result<()> {
    let twin = sqlite_store(settings, "backup", "pg_dump --format=custom")?;
    if !twin.is_file() {
        bail!(
            "{}: no twin database there (nothing to back up)",
            twin.display()
        );
    }
    empty_folder(&args.dir)?;
    let data = &settings.data_dir;
    let mut copied = vec![TWIN.to_string()];
    snapshot_sqlite(&twin, &args.dir.join(TWIN))?;
    let library = sqlite_library(settings, "backup", "pg_dump --format=custom")?;
    if library.is_file() {
        snapshot_sqlite(&library, &args.dir.join(LIBRARY))?;
        copied.push(LIBRARY.into());
    }
    let mut trees = vec![MODELS];
    if args.with_scans {
        trees.push(SCANS);
    }
    for tree in trees {
        copy_tree(&data.join(tree), &args.dir.join(tree))?;
    }
    let manifest = Manifest {
        format: FORMAT.into(),
        version: VERSION,
        created: scan2twin::store::now_rfc3339(),
        scan2twin: env!("CARGO_PKG_VERSION").into(),
        data_dir: data.display().to_string(),
        data_dir_abs: absolute(data).display().to_string(),
        files: entries(&args.dir)?,
    };
    let bytes: u64 = manifest.files.iter().map(|f| f.bytes).sum();
    let text = serde_json::to_string_pretty(&manifest)?;
    let path = args.dir.join(MANIFEST);
    std::fs::write(&path, text + "\n").with_context(|| format!("writing {}", path.display()))?;
    println!(
        "backup of {} in {}: {} files, {bytes} bytes ({}{})",
        data.display(),
        args.dir.display(),
        manifest.files.len(),
        copied.join(", "),
        if args.with_scans {
            ", models, scans"
        } else {
            ", models"
        }
    );
    Ok(())
}

/// The SQLite file of the twin's store; a PostgreSQL store is refused with
/// the tool to use instead.
pub(super) fn sqlite_store(settings: &Settings, command: &str, tool: &str) -> Result<PathBuf> {
    match settings.store_url().context("[store]")? {
        StoreUrl::Sqlite(path) => Ok(path),
        StoreUrl::Postgres(pg) => Err(super::UsageError(format!(
            "[store] url is PostgreSQL ({}): `scan2twin {command}` copies SQLite stores; use `{tool}` (docs/daemon.md, Backup and restore)",
            pg.shown()
        ))
        .into()),
    }
}

/// The SQLite library file; a PostgreSQL library (`[library] url`) is
/// refused naming what to use instead (its schema by `pg_dump`, its shared
/// folder by a file copy).
pub(super) fn sqlite_library(settings: &Settings, command: &str, tool: &str) -> Result<PathBuf> {
    match settings.library_location().context("[library]")? {
        LibraryLocation::Sqlite(path) => Ok(path),
        LibraryLocation::Postgres(pg) => Err(super::UsageError(format!(
            "[library] url is PostgreSQL ({}): `scan2twin {command}` copies SQLite libraries; use `{tool} --schema=scan2twin_library` and copy the shared folder {} (docs/library.md)",
            pg.shown(),
            pg.files().display()
        ))
        .into()),
    }
}

/// Creates `dir`, or accepts it when it exists and is empty.
fn empty_folder(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut entries =
        std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))?;
    if entries.next().is_some() {
        bail!(
            "{}: not empty; a backup goes into a new or empty folder",
            dir.display()
        );
    }
    Ok(())
}

/// Copies every file under `from` to the same place under `to` (a missing
/// `from` copies nothing); never overwrites.
pub(super) fn copy_tree(from: &Path, to: &Path) -> Result<u64> {
    if !from.is_dir() {
        return Ok(0);
    }
    let mut files = 0;
    for entry in std::fs::read_dir(from).with_context(|| format!("reading {}", from.display()))? {
        let entry = entry.with_context(|| format!("reading {}", from.display()))?;
        let (src, dst) = (entry.path(), to.join(entry.file_name()));
        if entry.file_type()?.is_dir() {
            files += copy_tree(&src, &dst)?;
            continue;
        }
        std::fs::create_dir_all(to).with_context(|| format!("creating {}", to.display()))?;
        if dst.exists() {
            bail!("{}: exists already; nothing is overwritten", dst.display());
        }
        std::fs::copy(&src, &dst)
            .with_context(|| format!("copying {} to {}", src.display(), dst.display()))?;
        files += 1;
    }
    Ok(files)
}

/// Every file under `root` with its size and SHA-256, in path order.
fn entries(root: &Path) -> Result<Vec<Entry>> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in
            std::fs::read_dir(&dir).with_context(|| format!("reading {}", dir.display()))?
        {
            let path = entry?.path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            let rel = path.strip_prefix(root).unwrap_or(&path);
            let rel = rel.to_string_lossy().replace('\\', "/");
            out.push(Entry {
                bytes: std::fs::metadata(&path)?.len(),
                sha256: scan2twin::library::import::sha256_file(&path)?,
                path: rel,
            });
        }
    }
    out.sort_by(|a, b| a.path.cmp(&b.path));
    Ok(out)
}

/// `path` made absolute (canonical when it exists).
pub(super) fn absolute(path: &Path) -> PathBuf {
    std::fs::canonicalize(path).unwrap_or_else(|_| {
        std::env::current_dir()
            .map(|d| d.join(path))
            .unwrap_or_else(|_| path.to_path_buf())
    })
}
