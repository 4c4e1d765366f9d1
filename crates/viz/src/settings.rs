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
    /// The daemon's own live recording: a gRPC server at `grpc_listen` that
    /// the web viewer at `/viewer` (and any Rerun viewer) connects to.
    Serve,
}

/// A `[rerun] sink` that is none of the five.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0:?} is not off, file, rolling, grpc or serve")]
pub struct UnknownSink(pub String);

impl std::str::FromStr for RerunSink {
    type Err = UnknownSink;
    fn from_str(s: &str) -> Result<Self, UnknownSink> {
        match s {
            "off" => Ok(RerunSink::Off),
            "file" => Ok(RerunSink::File),
            "rolling" => Ok(RerunSink::Rolling),
            "grpc" => Ok(RerunSink::Grpc),
            "serve" => Ok(RerunSink::Serve),
            other => Err(UnknownSink(other.to_string())),
        }
    }
}

/// `[rerun]`: what the daemon logs to the Rerun viewer (the CLI's `--rerun FILE.rrd` overrides).
#[derive(Debug, Clone, PartialEq, serde::Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RerunSettings {
    /// `off`, `file`, `rolling`, `grpc` or `serve`. Default `off`.
    pub sink: RerunSink,
    /// `file`: the folder (default `<data_dir>/rerun`); `rolling`: the file
    /// (default `<data_dir>/rerun/twin-<start time>.rrd`).
    pub path: Option<PathBuf>,
    /// `grpc`: the viewer's address. Default `rerun+http://127.0.0.1:9876/proxy`.
    pub url: String,
    /// Most scan points logged per scan (evenly thinned). Default 1 000 000.
    pub max_points: usize,
    /// `serve`: where the recording's gRPC server listens, `IP:PORT` (port 0:
    /// any free port). Default `127.0.0.1:9877` (this machine only: the server
    /// has no tokens; 9876 is left to a native viewer of the `grpc` sink).
    pub grpc_listen: String,
    /// `serve`: most memory the server keeps for viewers that connect later,
    /// MiB; past it the oldest scans are dropped. Default 1024.
    pub serve_memory_mb: u64,
}

impl Default for RerunSettings {
    fn default() -> Self {
        RerunSettings {
            sink: RerunSink::Off,
            path: None,
            url: "rerun+http://127.0.0.1:9876/proxy".into(),
            max_points: 1_000_000,
            grpc_listen: "127.0.0.1:9877".into(),
            serve_memory_mb: 1024,
        }
    }
}
