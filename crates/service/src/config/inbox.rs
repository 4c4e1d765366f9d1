//! `[inbox]`: the folders the daemon watches for scans and for models.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// `[inbox]`: where scans arrive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
