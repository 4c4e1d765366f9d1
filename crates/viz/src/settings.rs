//! `[rerun]`: where the daemon's Rerun logging goes.

use std::path::PathBuf;

use serde::Deserialize;

/// Where the daemon's Rerun logging goes (`[rerun] sink`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, Deserialize)]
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

/// A `[rerun] sink` that is none of the four.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0:?} is not off, file, rolling or grpc")]
pub struct UnknownSink(pub String);

impl std::str::FromStr for RerunSink {
    type Err = UnknownSink;
    fn from_str(s: &str) -> Result<Self, UnknownSink> {
        match s {
            "off" => Ok(RerunSink::Off),
            "file" => Ok(RerunSink::File),
            "rolling" => Ok(RerunSink::Rolling),
            "grpc" => Ok(RerunSink::Grpc),
            other => Err(UnknownSink(other.to_string())),
        }
    }
}

/// `[rerun]`: what the daemon logs to the Rerun viewer (the CLI's `--rerun FILE.rrd` overrides).
#[derive(Debug, Clone, PartialEq, serde::Serialize, Deserialize)]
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
