//! What an import reports: the status of each file and the model it became.

use std::path::PathBuf;

use serde::Serialize;

use super::error::Result;
use super::record::ModelRecord;

/// What became of a file that imported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ImportStatus {
    Imported,
    /// A file with the same SHA-256 was already catalogued; nothing was added.
    AlreadyPresent,
    /// A changed file under the name of a model layouts use: a new version
    /// (`stem@2`, …); the old one is retired and kept for history.
    NewVersion,
    /// A changed file under the name of a model no layout uses: it replaced it.
    Replaced,
}

/// A successfully imported (or already present) model: `{"status": …, <record>}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Imported {
    pub status: ImportStatus,
    #[serde(flatten)]
    pub model: ModelRecord,
}

/// What became of one file (or of a path that could not be walked).
#[derive(Debug)]
pub struct ImportOutcome {
    pub path: PathBuf,
    pub result: Result<Imported>,
}
