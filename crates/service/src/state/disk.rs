//! Free space where the daemon keeps its data, and the disk guard of
//! `[server] min_free_disk_gb`: below it new scans wait in the inbox (nothing
//! is lost, nothing half-written), uploads are refused with 507 and `/readyz`
//! says why. The figure is the space an unprivileged writer may use
//! (`statvfs`'s available blocks), read afresh at every look: one system call.

use std::io;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// Bytes in a (decimal) gigabyte, as `min_free_disk_gb` counts them.
const BYTES_PER_GB: f64 = 1e9;

/// Bytes available to unprivileged writers on the file system holding `path`.
#[cfg(unix)]
pub fn free_bytes(path: &Path) -> io::Result<u64> {
    use std::os::unix::ffi::OsStrExt;
    let name = std::ffi::CString::new(path.as_os_str().as_bytes())
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "a NUL byte in the path"))?;
    // SAFETY: `name` is a NUL-terminated string that outlives the call and
    // `stats` is a plain C struct statvfs fills in; nothing else is touched.
    let mut stats: libc::statvfs = unsafe { std::mem::zeroed() };
    let done = unsafe { libc::statvfs(name.as_ptr(), &mut stats) };
    if done != 0 {
        return Err(io::Error::last_os_error());
    }
    // The fields are u32 on some targets.
    #[allow(clippy::useless_conversion)]
    let (blocks, block_bytes) = (u64::from(stats.f_bavail), u64::from(stats.f_frsize));
    Ok(blocks.saturating_mul(block_bytes))
}

/// Off Unix the guard cannot look: it never holds scans back.
#[cfg(not(unix))]
pub fn free_bytes(_path: &Path) -> io::Result<u64> {
    Ok(u64::MAX)
}

/// One look at the disk against the guard's threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct DiskCheck {
    /// Bytes available where the data folder is (`None`: could not be read).
    pub free_bytes: Option<u64>,
    /// The guard's threshold, bytes (0: no guard).
    pub min_free_bytes: u64,
    /// What went wrong reading the figure.
    pub error: Option<String>,
}

impl DiskCheck {
    /// Whether new scans may be taken: above the threshold, or no threshold.
    /// A figure that cannot be read does not stop the daemon (it is reported).
    pub fn admits(&self) -> bool {
        self.free_bytes
            .is_none_or(|free| free >= self.min_free_bytes)
    }

    /// For people: `12.3 GB free, at least 1.0 GB needed ([server] min_free_disk_gb)`.
    pub fn describe(&self) -> String {
        let need = format!(
            "at least {:.1} GB needed ([server] min_free_disk_gb)",
            self.min_free_bytes as f64 / BYTES_PER_GB
        );
        match (self.free_bytes, &self.error) {
            (Some(free), _) => format!("{:.1} GB free, {need}", free as f64 / BYTES_PER_GB),
            (None, Some(e)) => format!("free space unknown ({e}); {need}"),
            (None, None) => format!("free space unknown; {need}"),
        }
    }
}

/// The guard: looks at the disk and logs when it trips or clears (once each).
#[derive(Debug, Default)]
pub struct DiskGuard {
    low: AtomicBool,
}

impl DiskGuard {
    /// The free space under `dir` against `min_free_gb` (0 or less: no guard).
    pub fn check(&self, dir: &Path, min_free_gb: f64) -> DiskCheck {
        let min_free_bytes = if min_free_gb > 0.0 {
            (min_free_gb * BYTES_PER_GB) as u64
        } else {
            0
        };
        let (free_bytes, error) = match free_bytes(dir) {
            Ok(free) => (Some(free), None),
            Err(e) => (None, Some(format!("{}: {e}", dir.display()))),
        };
        let check = DiskCheck {
            free_bytes,
            min_free_bytes,
            error,
        };
        let low = !check.admits();
        if self.low.swap(low, Ordering::Relaxed) != low {
            if low {
                tracing::warn!(disk = %check.describe(), "disk guard: new scans wait in the inbox");
            } else {
                tracing::info!(disk = %check.describe(), "disk guard: scans are taken again");
            }
        }
        check
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_temp_folder_has_a_free_space_figure() {
        let dir = tempfile::tempdir().unwrap();
        let free = free_bytes(dir.path()).unwrap();
        assert!(free > 0);
        assert!(free_bytes(&dir.path().join("no-such-folder")).is_err());
    }

    #[test]
    fn the_guard_holds_scans_back_only_below_its_threshold() {
        let dir = tempfile::tempdir().unwrap();
        let guard = DiskGuard::default();
        assert!(guard.check(dir.path(), 0.0).admits(), "0 is no guard");
        // More than any disk holds: 1 EB.
        let low = guard.check(dir.path(), 1e9);
        assert!(!low.admits(), "{low:?}");
        assert!(
            low.describe().contains("min_free_disk_gb"),
            "{}",
            low.describe()
        );
        assert!(guard.check(dir.path(), 0.000_001).admits());
        // An unreadable figure is reported, never a reason to stop.
        let unknown = guard.check(&dir.path().join("gone"), 1e9);
        assert!(unknown.admits() && unknown.error.is_some(), "{unknown:?}");
    }
}
