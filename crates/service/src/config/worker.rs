//! `[worker]`: how many scans the daemon processes at once and the leases its
//! workers hold on them (the store's `lease.rs`). Read by `daemon::worker`.

use serde::{Deserialize, Serialize};

/// The most worker tasks one daemon runs (each may hold a whole scan in memory).
pub const MAX_WORKERS: usize = 64;

/// `[worker]`: one worker by default — scans one at a time, in arrival order,
/// as before. Several daemons on one PostgreSQL store (each with its own
/// `[worker]`) share the queue the same way a daemon's own workers do.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorkerSettings {
    /// Worker tasks in this daemon, each processing one scan at a time; a
    /// site's scans still go one at a time in arrival order, so more than one
    /// helps only with several sites (or several daemons). Default 1.
    pub count: usize,
    /// A worker's claim on a scan lasts this long unless renewed; a worker
    /// killed mid-scan loses it after this and another worker takes the scan
    /// (s). Default 60. The same length holds a webhook receiver's and a
    /// scheduled job's lease (`daemon::leader`).
    pub lease_secs: f64,
    /// A worker renews its lease this often while it processes (s); well
    /// below `lease_secs`, so a slow store call does not lose it. Default 15.
    pub renew_every_secs: f64,
    /// This daemon's name in the scans' `worker` column and the log
    /// (`NAME:index`; `NAME:webhooks`, `NAME:jobs` for its other leases).
    /// Default `host:pid`; `serve --worker-id` and `SCAN2TWIN_WORKER_ID`
    /// override it. Two running daemons must never
    /// share one; a daemon started again under the same name takes back at
    /// once the scans its previous run held (a container's pod name fits).
    pub id: Option<String>,
}

impl Default for WorkerSettings {
    fn default() -> Self {
        WorkerSettings {
            count: 1,
            lease_secs: 60.0,
            renew_every_secs: 15.0,
            id: None,
        }
    }
}

impl WorkerSettings {
    /// What is wrong with these settings, in words naming the key.
    pub fn check(&self) -> Result<(), String> {
        if self.count == 0 || self.count > MAX_WORKERS {
            return Err(format!(
                "[worker] count = {}: must be 1 to {MAX_WORKERS}",
                self.count
            ));
        }
        if !(self.lease_secs.is_finite() && self.lease_secs > 0.0) {
            return Err(format!(
                "[worker] lease_secs = {}: must be a positive number of seconds",
                self.lease_secs
            ));
        }
        let renew = self.renew_every_secs;
        if !(renew.is_finite() && renew > 0.0 && renew < self.lease_secs) {
            return Err(format!(
                "[worker] renew_every_secs = {renew}: must be positive and below lease_secs = {}",
                self.lease_secs
            ));
        }
        if let Some(id) = &self.id {
            if id.is_empty() || id.chars().any(|c| c.is_control() || c.is_whitespace()) {
                return Err(format!(
                    "[worker] id = {id:?}: must be a non-empty name without spaces"
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_pass_and_bad_values_name_the_key() {
        assert!(WorkerSettings::default().check().is_ok());
        let bad = |w: WorkerSettings| w.check().unwrap_err();
        let e = bad(WorkerSettings {
            count: 0,
            ..Default::default()
        });
        assert!(e.contains("[worker] count = 0"), "{e}");
        let e = bad(WorkerSettings {
            renew_every_secs: 90.0,
            ..Default::default()
        });
        assert!(e.contains("renew_every_secs") && e.contains("below"), "{e}");
        let e = bad(WorkerSettings {
            lease_secs: f64::NAN,
            ..Default::default()
        });
        assert!(e.contains("lease_secs"), "{e}");
        let e = bad(WorkerSettings {
            id: Some("a b".into()),
            ..Default::default()
        });
        assert!(e.contains("[worker] id"), "{e}");
    }
}
