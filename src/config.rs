//! Settings: defaults in code, a TOML file (`--config`) overrides them, and
//! `SCAN2TWIN_…` environment variables override the file.
//!
//! With no config file everything lives under `./var`: the model library
//! `var/library.sqlite`, the twin `var/twin.sqlite`, the inbox `var/inbox/`,
//! quarantined scans `var/quarantine/`, Rerun recordings `var/rerun/`.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::layout::DiffParams;

/// Every setting, with its default.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    /// Root of everything scan2twin stores. Default `var`.
    pub data_dir: PathBuf,
    /// The model library. Default `<data_dir>/library.sqlite`.
    pub library: Option<PathBuf>,
    /// Thresholds below which a pose change is noise.
    pub diff: DiffParams,
    /// Automatic segmentation of first scans and of tracking's clusters.
    pub segment: crate::segment::SegmentParams,
    /// Registration: candidates, hypotheses, the ICP schedule, the score.
    pub register: crate::register::pipeline::RegisterParams,
    /// Tracking known facilities through a rescan.
    pub track: crate::track::TrackParams,
    /// Site alignment of rescans.
    pub align: crate::align::AlignParams,
    /// How scan files are read: the voxel of the streaming downsampling.
    pub ingest: crate::ingest::IngestParams,
    /// The daemon's HTTP server.
    pub server: ServerSettings,
    /// The scan inbox the daemon watches.
    pub inbox: InboxSettings,
    /// Where change notifications are POSTed.
    pub webhooks: Vec<WebhookSettings>,
    /// How webhook deliveries are retried.
    pub delivery: crate::alerts::DeliveryParams,
    /// Scheduled rescans and the overdue watch.
    pub schedule: crate::daemon::schedule::ScheduleSettings,
    /// Planner exports: visTABLE defaults, Plant Simulation classes, aisle width.
    #[serde(default)]
    pub export: crate::export::ExportSettings,
    /// Logging to the Rerun viewer (`viz`).
    pub rerun: RerunSettings,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            data_dir: PathBuf::from("var"),
            library: None,
            diff: DiffParams::default(),
            segment: Default::default(),
            register: Default::default(),
            track: Default::default(),
            align: Default::default(),
            ingest: Default::default(),
            server: ServerSettings::default(),
            inbox: InboxSettings::default(),
            webhooks: Vec::new(),
            delivery: Default::default(),
            schedule: Default::default(),
            export: crate::export::ExportSettings::default(),
            rerun: RerunSettings::default(),
        }
    }
}

/// `[server]`: the HTTP API of `serve`. Its `Debug` never shows the token.
#[derive(Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ServerSettings {
    /// Address and port to listen on. Default `127.0.0.1:8077`; port 0 picks a free one.
    pub listen: String,
    /// Bearer token that mutating calls must carry. Default none (then only a
    /// loopback address may be listened on).
    pub token: Option<String>,
    /// Largest scan or model upload, MiB. Default 4096.
    pub max_upload_mb: u64,
    /// A request (other than an upload, the event stream or an export) that takes longer
    /// gets 408, seconds. Default 30.
    pub request_timeout_secs: f64,
    /// An upload that sends nothing for this long is cut off with 408, seconds. Default 60.
    pub upload_idle_secs: f64,
}

impl Default for ServerSettings {
    fn default() -> Self {
        ServerSettings {
            listen: "127.0.0.1:8077".into(),
            token: None,
            max_upload_mb: 4096,
            request_timeout_secs: 30.0,
            upload_idle_secs: 60.0,
        }
    }
}

impl std::fmt::Debug for ServerSettings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ServerSettings")
            .field("listen", &self.listen)
            .field("token", &self.token.as_ref().map(|_| "<redacted>"))
            .field("max_upload_mb", &self.max_upload_mb)
            .field("request_timeout_secs", &self.request_timeout_secs)
            .field("upload_idle_secs", &self.upload_idle_secs)
            .finish()
    }
}

/// `[inbox]`: where scans arrive.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InboxSettings {
    /// The watched folder. Default `<data_dir>/inbox`.
    pub dir: Option<PathBuf>,
    /// A file counts once its size and time stayed unchanged this long after it
    /// was closed or renamed into the inbox, ms. Default 1000.
    pub stable_ms: u64,
    /// The models inbox: CAD files dropped here are imported into the library
    /// (with `NAME.toml` / `_import.toml` sidecars). Default `<data_dir>/models-inbox`.
    pub models_dir: Option<PathBuf>,
}

impl Default for InboxSettings {
    fn default() -> Self {
        InboxSettings {
            dir: None,
            stable_ms: 1000,
            models_dir: None,
        }
    }
}

/// `[[webhooks]]`: one receiver of change notifications. Its `Debug` never shows the secret.
#[derive(Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WebhookSettings {
    pub url: String,
    /// HMAC-SHA256 key for `X-Scan2twin-Signature`. Default none (unsigned).
    #[serde(default)]
    pub secret: Option<String>,
    /// Change kinds to send (`added`, `removed`, `moved`, `replaced`, `manual`). Default all.
    #[serde(default)]
    pub kinds: Vec<String>,
    /// Event types to send (`change`, `scan_done`, `scan_failed`, `overdue`, …).
    /// Default `change`, `scan_failed`, `overdue`.
    #[serde(default)]
    pub events: Vec<String>,
}

impl std::fmt::Debug for WebhookSettings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WebhookSettings")
            .field("url", &crate::alerts::redacted(&self.url))
            .field("secret", &self.secret.as_ref().map(|_| "<redacted>"))
            .field("kinds", &self.kinds)
            .field("events", &self.events)
            .finish()
    }
}

impl WebhookSettings {
    /// Whether this receiver wants an event of `kind` (with `change`, for `change` events).
    pub fn wants(&self, kind: &str, change: Option<&crate::layout::Change>) -> bool {
        let wanted = if self.events.is_empty() {
            matches!(kind, "change" | "scan_failed" | "overdue")
        } else {
            self.events
                .iter()
                .any(|e| e == kind || (e == "changes" && kind == "change"))
        };
        let kind_ok = match change {
            Some(c) if !self.kinds.is_empty() => {
                let k = serde_json::to_value(c.kind).ok();
                self.kinds
                    .iter()
                    .any(|want| k.as_ref().and_then(|v| v.as_str()) == Some(want))
            }
            _ => true,
        };
        wanted && kind_ok
    }
}

/// Where the daemon's Rerun logging goes (`[rerun] sink`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RerunSink {
    /// Nothing is logged.
    Off,
    /// One `.rrd` per scan in `path` (a folder).
    File,
    /// One `.rrd` for the daemon's whole life at `path` (a file).
    Rolling,
    /// A running viewer over gRPC at `url` (start it with `rerun`).
    Grpc,
}

impl std::str::FromStr for RerunSink {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "off" => Ok(RerunSink::Off),
            "file" => Ok(RerunSink::File),
            "rolling" => Ok(RerunSink::Rolling),
            "grpc" => Ok(RerunSink::Grpc),
            other => Err(format!("{other:?} is not off, file, rolling or grpc")),
        }
    }
}

/// `[rerun]`: what the daemon logs to the Rerun viewer (the CLI's `--rerun FILE.rrd` overrides).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RerunSettings {
    /// `off`, `file`, `rolling` or `grpc`. Default `off`.
    pub sink: RerunSink,
    /// `file`: the folder (default `<data_dir>/rerun`); `rolling`: the file
    /// (default `<data_dir>/rerun/twin-<start time>.rrd`).
    pub path: Option<PathBuf>,
    /// `grpc`: the viewer's address. Default `rerun+http://127.0.0.1:9876/proxy`.
    pub url: String,
    /// Most scan points logged per scan (evenly thinned). Default 1 000 000.
    pub max_points: usize,
}

impl Default for RerunSettings {
    fn default() -> Self {
        RerunSettings {
            sink: RerunSink::Off,
            path: None,
            url: "rerun+http://127.0.0.1:9876/proxy".into(),
            max_points: 1_000_000,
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
}

/// An environment override's value, or an error naming the variable.
fn parse<T: std::str::FromStr>(key: &str, value: String) -> Result<T, Error> {
    value.parse().map_err(|_| Error::Parse {
        path: PathBuf::from(format!("${key}")),
        detail: format!("cannot parse {value:?}"),
    })
}

impl Settings {
    /// Defaults, then the file (if given), then the environment.
    pub fn load(file: Option<&Path>) -> Result<Settings, Error> {
        let mut s = match file {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|source| Error::Read {
                    path: path.to_path_buf(),
                    source,
                })?;
                toml::from_str(&text).map_err(|e| Error::Parse {
                    path: path.to_path_buf(),
                    detail: e.to_string(),
                })?
            }
            None => Settings::default(),
        };
        if let Some(dir) = std::env::var_os("SCAN2TWIN_DATA_DIR") {
            s.data_dir = PathBuf::from(dir);
        }
        if let Some(lib) = std::env::var_os("SCAN2TWIN_LIBRARY") {
            s.library = Some(PathBuf::from(lib));
        }
        s.apply_env(|key| std::env::var(key).ok())?;
        Ok(s)
    }

    /// `SCAN2TWIN_<SECTION>_<KEY>` overrides for the scalar settings.
    fn apply_env(&mut self, var: impl Fn(&str) -> Option<String>) -> Result<(), Error> {
        if let Some(v) = var("SCAN2TWIN_SERVER_LISTEN") {
            self.server.listen = v;
        }
        if let Some(v) = var("SCAN2TWIN_SERVER_TOKEN") {
            self.server.token = Some(v).filter(|t| !t.is_empty());
        }
        if let Some(v) = var("SCAN2TWIN_SERVER_MAX_UPLOAD_MB") {
            self.server.max_upload_mb = parse("SCAN2TWIN_SERVER_MAX_UPLOAD_MB", v)?;
        }
        if let Some(v) = var("SCAN2TWIN_INBOX_DIR") {
            self.inbox.dir = Some(PathBuf::from(v));
        }
        if let Some(v) = var("SCAN2TWIN_INBOX_MODELS_DIR") {
            self.inbox.models_dir = Some(PathBuf::from(v));
        }
        if let Some(v) = var("SCAN2TWIN_INBOX_STABLE_MS") {
            self.inbox.stable_ms = parse("SCAN2TWIN_INBOX_STABLE_MS", v)?;
        }
        if let Some(v) = var("SCAN2TWIN_RERUN_SINK") {
            self.rerun.sink = v.parse().map_err(|detail| Error::Parse {
                path: PathBuf::from("$SCAN2TWIN_RERUN_SINK"),
                detail,
            })?;
        }
        if let Some(v) = var("SCAN2TWIN_RERUN_PATH") {
            self.rerun.path = Some(PathBuf::from(v));
        }
        if let Some(v) = var("SCAN2TWIN_RERUN_URL") {
            self.rerun.url = v;
        }
        if let Some(v) = var("SCAN2TWIN_RERUN_MAX_POINTS") {
            self.rerun.max_points = parse("SCAN2TWIN_RERUN_MAX_POINTS", v)?;
        }
        if let Some(v) = var("SCAN2TWIN_DIFF_TRANSLATION_M") {
            self.diff.translation_m = parse("SCAN2TWIN_DIFF_TRANSLATION_M", v)?;
        }
        if let Some(v) = var("SCAN2TWIN_DIFF_ROTATION_DEG") {
            self.diff.rotation_deg = parse("SCAN2TWIN_DIFF_ROTATION_DEG", v)?;
        }
        if let Some(v) = var("SCAN2TWIN_DIFF_NOISE_FACTOR") {
            self.diff.noise_factor = parse("SCAN2TWIN_DIFF_NOISE_FACTOR", v)?;
        }
        self.apply_daemon_env(&var)
    }

    /// The overrides of the daemon's timeouts, `[delivery]` and `[schedule]`.
    fn apply_daemon_env(&mut self, var: &impl Fn(&str) -> Option<String>) -> Result<(), Error> {
        let number = |key: &str, slot: &mut f64| -> Result<(), Error> {
            if let Some(v) = var(key) {
                *slot = parse(key, v)?;
            }
            Ok(())
        };
        number(
            "SCAN2TWIN_SERVER_REQUEST_TIMEOUT_SECS",
            &mut self.server.request_timeout_secs,
        )?;
        number(
            "SCAN2TWIN_SERVER_UPLOAD_IDLE_SECS",
            &mut self.server.upload_idle_secs,
        )?;
        number(
            "SCAN2TWIN_DELIVERY_TIMEOUT_SECS",
            &mut self.delivery.timeout_secs,
        )?;
        number(
            "SCAN2TWIN_DELIVERY_RETRY_BASE_SECS",
            &mut self.delivery.retry_base_secs,
        )?;
        number(
            "SCAN2TWIN_DELIVERY_RETRY_CAP_SECS",
            &mut self.delivery.retry_cap_secs,
        )?;
        number("SCAN2TWIN_DELIVERY_POLL_SECS", &mut self.delivery.poll_secs)?;
        number(
            "SCAN2TWIN_SCHEDULE_COMMAND_TIMEOUT_SECS",
            &mut self.schedule.command_timeout_secs,
        )?;
        if let Some(v) = var("SCAN2TWIN_DELIVERY_MAX_ATTEMPTS") {
            self.delivery.max_attempts = parse("SCAN2TWIN_DELIVERY_MAX_ATTEMPTS", v)?;
        }
        if let Some(v) = var("SCAN2TWIN_DELIVERY_CONCURRENCY") {
            self.delivery.concurrency = parse("SCAN2TWIN_DELIVERY_CONCURRENCY", v)?;
        }
        let text = |key: &str, slot: &mut Option<String>| {
            if let Some(v) = var(key) {
                *slot = Some(v).filter(|c| !c.is_empty());
            }
        };
        text("SCAN2TWIN_SCHEDULE_CRON", &mut self.schedule.cron);
        text("SCAN2TWIN_SCHEDULE_COMMAND", &mut self.schedule.command);
        text(
            "SCAN2TWIN_SCHEDULE_OVERDUE_AFTER",
            &mut self.schedule.overdue_after,
        );
        Ok(())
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
    pub fn twin_params(&self) -> crate::twin::TwinParams {
        let track = crate::track::TrackParams {
            register: self.register,
            segment: self.segment.clone(),
            ..self.track.clone()
        };
        crate::twin::TwinParams {
            align: self.align,
            segment: self.segment.clone(),
            register: self.register,
            track,
            diff: self.diff,
            ingest: self.ingest,
        }
    }

    /// The model library database.
    pub fn library_db(&self) -> PathBuf {
        self.library
            .clone()
            .unwrap_or_else(|| self.data_dir.join("library.sqlite"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_example_config_loads_and_says_the_defaults() {
        let example =
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config/scan2twin.example.toml");
        let s = Settings::load(Some(&example)).unwrap();
        assert_eq!(s, Settings::default());
    }

    #[test]
    fn the_daemons_settings_take_environment_overrides() {
        let mut s = Settings::default();
        let env = |k: &str| match k {
            "SCAN2TWIN_DELIVERY_MAX_ATTEMPTS" => Some("5".to_string()),
            "SCAN2TWIN_DELIVERY_RETRY_BASE_SECS" => Some("0.5".to_string()),
            "SCAN2TWIN_SCHEDULE_OVERDUE_AFTER" => Some("36h".to_string()),
            "SCAN2TWIN_SERVER_REQUEST_TIMEOUT_SECS" => Some("7".to_string()),
            _ => None,
        };
        s.apply_env(env).unwrap();
        assert_eq!(
            (s.delivery.max_attempts, s.delivery.retry_base_secs),
            (5, 0.5)
        );
        assert_eq!(s.schedule.overdue_after.as_deref(), Some("36h"));
        assert_eq!(s.server.request_timeout_secs, 7.0);
        let err = s.apply_env(|k: &str| {
            (k == "SCAN2TWIN_DELIVERY_MAX_ATTEMPTS").then(|| "3.7".to_string())
        });
        assert!(err
            .unwrap_err()
            .to_string()
            .contains("SCAN2TWIN_DELIVERY_MAX_ATTEMPTS"));
    }

    #[test]
    fn debug_output_never_shows_the_token_or_a_webhook_secret() {
        let mut s = Settings::default();
        s.server.token = Some("tok-123".into());
        s.webhooks.push(WebhookSettings {
            url: "https://h.example/in?key=k-456".into(),
            secret: Some("sec-789".into()),
            kinds: vec![],
            events: vec![],
        });
        let text = format!("{s:?}");
        for secret in ["tok-123", "k-456", "sec-789"] {
            assert!(!text.contains(secret), "{text}");
        }
        assert!(text.contains("redacted"), "{text}");
    }

    #[test]
    fn a_file_overrides_defaults_and_unknown_keys_are_refused() {
        let dir = std::env::temp_dir().join(format!("s2t-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("c.toml");
        std::fs::write(
            &f,
            "data_dir = \"/srv/twin\"\n[diff]\ntranslation_m = 0.05\n",
        )
        .unwrap();
        let s = Settings::load(Some(&f)).unwrap();
        assert_eq!(s.data_dir, PathBuf::from("/srv/twin"));
        assert_eq!(s.library_db(), PathBuf::from("/srv/twin/library.sqlite"));
        assert_eq!(s.diff.translation_m, 0.05);
        assert_eq!(s.diff.rotation_deg, 1.0);
        std::fs::write(&f, "data_dri = \"x\"\n").unwrap();
        let err = Settings::load(Some(&f)).unwrap_err().to_string();
        assert!(err.contains("c.toml") && err.contains("data_dri"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
