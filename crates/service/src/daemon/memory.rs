//! Giving the memory a processed scan freed back to the system.
//!
//! A scan's points, voxels and registration state are allocated on the
//! worker's blocking thread and on rayon's threads, and all freed when the
//! scan is committed. glibc's malloc keeps much of it in its per-thread
//! arenas (it trims only the top of an arena), so the daemon's resident
//! memory climbs scan after scan although nothing is held: the soak
//! (`benches/soak.rs`, docs/benchmarks.md) saw 220 → 348 MiB over 200 small
//! scans, and with the trim 206 → 231 MiB over 60 (+38 % → +12 % by scan
//! 50). After every scan the worker calls [`release_freed`]:
//! `malloc_trim(0)` returns the free pages of every arena. With another C
//! library (musl) or system it does nothing.

/// Returns freed heap memory to the system (glibc); blocks for a few
/// milliseconds, so call it off the async runtime.
pub fn release_freed() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only walks and trims glibc's own arenas.
    unsafe {
        libc::malloc_trim(0);
    }
}
