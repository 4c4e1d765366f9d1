//! The `process_*` metrics Prometheus' client libraries export, read from
//! `/proc/self` on Linux (elsewhere they are left out): resident and virtual
//! memory, CPU seconds, open and allowed file descriptors.

use std::fmt::Write as _;

/// One look at the process.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ProcessFigures {
    pub resident_memory_bytes: u64,
    pub virtual_memory_bytes: u64,
    pub cpu_seconds: f64,
    pub open_fds: u64,
    pub max_fds: Option<u64>,
}

/// This process now; `None` where `/proc/self` cannot be read.
pub fn figures() -> Option<ProcessFigures> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let kib = |key: &str| -> Option<u64> {
        let line = status.lines().find_map(|l| l.strip_prefix(key))?;
        line.trim()
            .trim_end_matches("kB")
            .trim()
            .parse::<u64>()
            .ok()
    };
    // Fields after the command (which may hold spaces), from the closing parenthesis:
    // state is field 3, utime and stime are 14 and 15 (proc(5)).
    let after = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks = |k: usize| fields.get(k - 3).and_then(|f| f.parse::<u64>().ok());
    let cpu_ticks = ticks(14)? + ticks(15)?;
    Some(ProcessFigures {
        resident_memory_bytes: kib("VmRSS:")? * 1024,
        virtual_memory_bytes: kib("VmSize:")? * 1024,
        cpu_seconds: cpu_ticks as f64 / clock_ticks_per_sec(),
        open_fds: std::fs::read_dir("/proc/self/fd").ok()?.count() as u64,
        max_fds: max_open_files(),
    })
}

/// The kernel's clock ticks per second (`sysconf(_SC_CLK_TCK)`, 100 on Linux).
fn clock_ticks_per_sec() -> f64 {
    // SAFETY: sysconf only reads a system constant.
    let ticks = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if ticks > 0 {
        ticks as f64
    } else {
        100.0
    }
}

/// The soft limit on open files, from `/proc/self/limits`.
fn max_open_files() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits.lines().find(|l| l.starts_with("Max open files"))?;
    line.split_whitespace().nth(3)?.parse().ok()
}

/// The figures in the Prometheus text format (nothing when they cannot be read).
pub fn render(out: &mut String) {
    let Some(p) = figures() else {
        return;
    };
    // Name, help, type and value of each family; the limit only where known.
    let families = [
        (
            "process_resident_memory_bytes",
            "Resident memory size in bytes.",
            "gauge",
            Some(p.resident_memory_bytes.to_string()),
        ),
        (
            "process_virtual_memory_bytes",
            "Virtual memory size in bytes.",
            "gauge",
            Some(p.virtual_memory_bytes.to_string()),
        ),
        (
            "process_cpu_seconds_total",
            "Total user and system CPU time spent in seconds.",
            "counter",
            Some(p.cpu_seconds.to_string()),
        ),
        (
            "process_open_fds",
            "Number of open file descriptors.",
            "gauge",
            Some(p.open_fds.to_string()),
        ),
        (
            "process_max_fds",
            "Maximum number of open file descriptors.",
            "gauge",
            p.max_fds.map(|max| max.to_string()),
        ),
    ];
    for (name, help, kind, value) in families {
        if let Some(value) = value {
            let _ = writeln!(
                out,
                "# HELP {name} {help}\n# TYPE {name} {kind}\n{name} {value}"
            );
        }
    }
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    #[test]
    fn this_process_has_memory_cpu_and_open_files() {
        let before = figures().unwrap();
        assert!(before.resident_memory_bytes > 1 << 20, "{before:?}");
        assert!(before.virtual_memory_bytes >= before.resident_memory_bytes);
        let file = std::fs::File::open("/proc/self/status").unwrap();
        let after = figures().unwrap();
        assert!(after.open_fds > before.open_fds, "{before:?} {after:?}");
        drop(file);
        assert!(after.max_fds.unwrap() >= after.open_fds);
        let mut spin = 0u64;
        let start = std::time::Instant::now();
        while start.elapsed().as_millis() < 100 {
            spin = spin.wrapping_add(1);
        }
        assert!(figures().unwrap().cpu_seconds > before.cpu_seconds || spin == 0);
    }
}
