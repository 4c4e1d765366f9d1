//! The daemon's folders under the data directory (DESIGN.md's `./var` layout).

use std::io;
use std::path::{Path, PathBuf};

use crate::config::Settings;
use scan2twin_library::LibraryLocation;

/// Where everything the daemon keeps on disk lives.
#[derive(Debug, Clone)]
pub struct DataDirs {
    pub data: PathBuf,
    /// The default site's scan inbox (each site's is in `[[sites]]`, `Hub::sites`).
    pub inbox: PathBuf,
    /// One folder per accepted scan, `scans/S-…/NAME`.
    pub scans: PathBuf,
    /// Unreadable scans, each with `NAME.reason.txt`.
    pub quarantine: PathBuf,
    /// Uploads being received.
    pub uploads: PathBuf,
    /// Watched for arriving model files.
    pub models_inbox: PathBuf,
    /// The library's own store of model files (uploads and the models inbox):
    /// `[library] files`, the folder every worker of a fleet mounts.
    pub models: PathBuf,
    /// Unreadable model files, each with `NAME.reason.txt`.
    pub models_quarantine: PathBuf,
    /// Where the twin database is when `[store] url` is unset (SQLite).
    pub twin_db: PathBuf,
    /// The model library: the SQLite file or the fleet's PostgreSQL catalogue.
    pub library: LibraryLocation,
}

impl DataDirs {
    /// The folders `settings` name; fails when `[library]` names a
    /// catalogue that cannot be used (a bad URL, an unreadable password file).
    pub fn of(settings: &Settings) -> Result<DataDirs, scan2twin_library::Error> {
        let data = settings.data_dir.clone();
        Ok(DataDirs {
            inbox: settings
                .sites()
                .into_iter()
                .next()
                .map_or_else(|| settings.inbox_dir(), |s| s.inbox),
            scans: data.join("scans"),
            quarantine: data.join("quarantine"),
            uploads: data.join("uploads"),
            models_inbox: settings.models_inbox_dir(),
            models: settings.library_files(),
            models_quarantine: data.join("quarantine").join("models"),
            twin_db: data.join("twin.sqlite"),
            library: settings.library_location()?,
            data,
        })
    }

    /// Creates every folder (not the databases). A fleet's shared folder
    /// (`[library] files` with a PostgreSQL library) is not created but must
    /// exist: made here, an unmounted share would quietly become a folder of
    /// this worker's own that no other worker sees.
    pub fn create(&self) -> io::Result<()> {
        let shared = matches!(self.library, LibraryLocation::Postgres(_));
        if shared && !self.models.is_dir() {
            return Err(io::Error::new(
                io::ErrorKind::NotFound,
                format!(
                    "[library] files {}: the shared folder of the model library {} does not exist; mount it (every worker mounts the same folder) or create it",
                    self.models.display(),
                    self.library
                ),
            ));
        }
        let own = (!shared).then_some(&self.models);
        for dir in [
            &self.data,
            &self.inbox,
            &self.scans,
            &self.quarantine,
            &self.uploads,
            &self.models_inbox,
            &self.models_quarantine,
        ]
        .into_iter()
        .chain(own)
        {
            std::fs::create_dir_all(dir)
                .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", dir.display())))?;
        }
        Ok(())
    }

    /// Where an accepted scan's file goes.
    pub fn scan_file(&self, scan_id: &str, file_name: &str) -> PathBuf {
        self.scans.join(scan_id).join(file_name)
    }
}

/// Moves a file, across file systems if need be (copy, sync, remove).
pub fn move_file(from: &Path, to: &Path) -> io::Result<()> {
    if let Some(dir) = to.parent() {
        std::fs::create_dir_all(dir)?;
    }
    match std::fs::rename(from, to) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == io::ErrorKind::CrossesDevices => {
            std::fs::copy(from, to)?;
            std::fs::File::open(to)?.sync_all()?;
            std::fs::remove_file(from)
        }
        Err(e) => Err(e),
    }
}
