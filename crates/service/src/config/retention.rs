//! `[retention]`: how long the daemon keeps scan files (and their Rerun
//! recordings). Layout versions, placements, changes, events and the audit
//! trail are small and stay forever; only the multi-gigabyte inputs go.
//! Read by `daemon::retention`.

use serde::{Deserialize, Serialize};

/// `[retention]`: with both limits 0 (the default) every scan file is kept.
/// A scan's files are kept while either limit keeps them (the newest
/// `keep_scans`, or those younger than `keep_days`); the scan the current
/// layout was made from, and scans not processed yet, are always kept.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RetentionSettings {
    /// Keep the files of the newest this many processed scans. Default 0: no limit by count.
    pub keep_scans: u64,
    /// Keep the files of scans received within this many days. Default 0: no limit by age.
    pub keep_days: f64,
    /// How often retention looks besides after every processed scan (age
    /// limits pass with time), seconds. Default 3600.
    pub check_every_secs: f64,
}

impl Default for RetentionSettings {
    fn default() -> Self {
        RetentionSettings {
            keep_scans: 0,
            keep_days: 0.0,
            check_every_secs: 3600.0,
        }
    }
}

impl RetentionSettings {
    /// Whether any limit is set.
    pub fn enabled(&self) -> bool {
        self.keep_scans > 0 || self.keep_days > 0.0
    }
}
