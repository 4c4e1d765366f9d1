//! Settings: defaults in code, a TOML file (`--config`) overrides them, and
//! `SCAN2TWIN_<SECTION>_<KEY>` environment variables override the file ([`env`]).
//!
//! This module only gathers the sections: each settings type lives with what
//! it configures (`[schedule]` in `crate::schedule`, `[delivery]` and
//! `[[webhooks]]` in `crate::alerts`, the geometry's `…Params` in their crates);
//! `[server]` and `[inbox]`, which belong to the service's edge, are here.
//!
//! With no config file everything lives under `./var`: the model library
//! `var/library.sqlite` (or the PostgreSQL database `[library] url` names, its
//! files in `[library] files`), the twin `var/twin.sqlite` (or the PostgreSQL
//! database `[store] url` names), the inbox `var/inbox/`,
//! quarantined scans `var/quarantine/`, Rerun recordings `var/rerun/`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

mod env;
mod inbox;
mod retention;
mod server;
mod sites;
pub mod tokens;
mod worker;

pub use crate::alerts::{DeliveryParams, WebhookSettings};
pub use crate::schedule::ScheduleSettings;
pub use inbox::InboxSettings;
pub use retention::RetentionSettings;
use scan2twin_geom::layout::DiffParams;
pub use scan2twin_viz::{RerunSettings, RerunSink};
pub use server::ServerSettings;
pub use sites::{Site, SiteSettings};
pub use tokens::{Identity, Keys, Role, TokenSettings};
pub use worker::WorkerSettings;

/// Every setting, with its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    /// Root of everything scan2twin stores. Default `var`.
    pub data_dir: PathBuf,
    /// The model library: a SQLite file (default `<data_dir>/library.sqlite`;
    /// `library = "PATH"` still reads) or the fleet's PostgreSQL database
    /// (`[library] url`), and the shared folder of model files (`files`).
    #[serde(deserialize_with = "scan2twin_library::LibrarySettings::path_or_table")]
    pub library: scan2twin_library::LibrarySettings,
    /// The twin's database: SQLite (default `<data_dir>/twin.sqlite`) or PostgreSQL.
    pub store: scan2twin_store::StoreSettings,
    /// Thresholds below which a pose change is noise.
    pub diff: DiffParams,
    /// Automatic segmentation of first scans and of tracking's clusters.
    pub segment: scan2twin_engine::segment::SegmentParams,
    /// Registration: candidates, hypotheses, the ICP schedule, the score.
    pub register: scan2twin_engine::register::pipeline::RegisterParams,
    /// Tracking known facilities through a rescan.
    pub track: scan2twin_engine::track::TrackParams,
    /// Site alignment of rescans.
    pub align: scan2twin_engine::align::AlignParams,
    /// How scan files are read: the voxel of the streaming downsampling.
    pub ingest: scan2twin_geom::ingest::IngestParams,
    /// The daemon's HTTP server.
    pub server: ServerSettings,
    /// The scan inbox the daemon watches (the default site's, without `[[sites]]`).
    pub inbox: InboxSettings,
    /// The plants (or halls) the daemon keeps, each with its inbox and
    /// schedule; none: one site, `default` (`sites.rs`).
    pub sites: Vec<SiteSettings>,
    /// How long scan files are kept (layouts and history stay).
    pub retention: RetentionSettings,
    /// How many scans the daemon processes at once, and their leases.
    pub worker: WorkerSettings,
    /// Where change notifications are POSTed.
    pub webhooks: Vec<WebhookSettings>,
    /// How webhook deliveries are retried.
    pub delivery: DeliveryParams,
    /// Scheduled rescans and the overdue watch.
    pub schedule: ScheduleSettings,
    /// Planner exports: visTABLE defaults, Plant Simulation classes, aisle width.
    #[serde(default)]
    pub export: scan2twin_export::ExportSettings,
    /// Planned against as-is (`compare`): tolerances and the matcher's radius.
    pub compare: scan2twin_export::CompareSettings,
    /// Logging to the Rerun viewer (`viz`).
    pub rerun: RerunSettings,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            data_dir: PathBuf::from("var"),
            library: Default::default(),
            store: Default::default(),
            diff: DiffParams::default(),
            segment: Default::default(),
            register: Default::default(),
            track: Default::default(),
            align: Default::default(),
            ingest: Default::default(),
            server: ServerSettings::default(),
            inbox: InboxSettings::default(),
            sites: Vec::new(),
            retention: RetentionSettings::default(),
            worker: WorkerSettings::default(),
            webhooks: Vec::new(),
            delivery: Default::default(),
            schedule: Default::default(),
            export: scan2twin_export::ExportSettings::default(),
            compare: scan2twin_export::CompareSettings::default(),
            rerun: RerunSettings::default(),
        }
    }
}

/// Why settings could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: {source}", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {detail}", path.display())]
    Parse { path: PathBuf, detail: String },
    /// An environment override that names no setting, or whose value does not fit it.
    #[error("${var}: {detail}")]
    Env { var: String, detail: String },
    /// The settings could not be turned into a tree for the environment overlay.
    #[error("settings cannot be overlaid with the environment: {0}")]
    Overlay(String),
}

impl Settings {
    /// Defaults, then the file (if given), then the environment.
    pub fn load(file: Option<&Path>) -> Result<Settings, Error> {
        let s = match file {
            Some(path) => Settings::read(path)?,
            None => Settings::default(),
        };
        let s = env::overlay(&s, env::process_vars()?)?;
        s.check_sites()
            .and_then(|()| s.worker.check())
            .map_err(|detail| Error::Parse {
                path: file.map_or_else(|| PathBuf::from("the settings"), Path::to_path_buf),
                detail,
            })?;
        Ok(s)
    }

    /// Defaults overridden by one TOML file (no environment).
    fn read(path: &Path) -> Result<Settings, Error> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Read {
            path: path.to_path_buf(),
            source,
        })?;
        toml::from_str(&text).map_err(|e| Error::Parse {
            path: path.to_path_buf(),
            detail: e.to_string(),
        })
    }

    /// The scan inbox.
    pub fn inbox_dir(&self) -> PathBuf {
        self.inbox
            .dir
            .clone()
            .unwrap_or_else(|| self.data_dir.join("inbox"))
    }

    /// The models inbox.
    pub fn models_inbox_dir(&self) -> PathBuf {
        self.inbox
            .models_dir
            .clone()
            .unwrap_or_else(|| self.data_dir.join("models-inbox"))
    }

    /// The parameters of scan processing these settings give.
    /// `[register]` and `[segment]` serve first scans and tracking alike.
    pub fn twin_params(&self) -> scan2twin_twin::TwinParams {
        let track = scan2twin_engine::track::TrackParams {
            register: self.register,
            segment: self.segment.clone(),
            ..self.track.clone()
        };
        scan2twin_twin::TwinParams {
            align: self.align,
            segment: self.segment.clone(),
            register: self.register,
            track,
            diff: self.diff,
            ingest: self.ingest,
        }
    }

    /// The twin's database `[store]` names (default `sqlite://<data_dir>/twin.sqlite`),
    /// its password read (from `password_file` or `SCAN2TWIN_STORE_PASSWORD`).
    pub fn store_url(&self) -> Result<scan2twin_store::StoreUrl, scan2twin_store::Error> {
        self.store.resolve(&self.data_dir)
    }

    /// The SQLite library file (`[library] path`, default
    /// `<data_dir>/library.sqlite`), whether or not `url` names another.
    pub fn library_db(&self) -> PathBuf {
        self.library
            .path
            .clone()
            .unwrap_or_else(|| self.data_dir.join("library.sqlite"))
    }

    /// The model library `[library]` names (default the SQLite file
    /// [`Settings::library_db`]), its password read (from `password_file` or
    /// `SCAN2TWIN_LIBRARY_PASSWORD`).
    pub fn library_location(
        &self,
    ) -> Result<scan2twin_library::LibraryLocation, scan2twin_library::Error> {
        self.library.resolve(&self.data_dir)
    }

    /// The folder of model files (uploads, the models inbox, scanned
    /// objects) and, on PostgreSQL, stored preparations: `[library] files`,
    /// default `<data_dir>/models`.
    pub fn library_files(&self) -> PathBuf {
        self.library.files_dir(&self.data_dir)
    }
}

#[cfg(test)]
mod tests;
