//! Progress of a long read: what an observer is told, and a tracing event per 10 %.

use std::sync::Arc;

use serde::Serialize;

/// How far a scan's read has come.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct ReadProgress {
    /// Points read so far.
    pub points_read: u64,
    /// Points the file's header claims (`None` for formats without a count up front).
    pub points_expected: Option<u64>,
    /// Occupied voxels so far (the points the rest of the pipeline will see).
    pub voxels: u64,
    /// `points_read / points_expected`, 0–1 (1 once the read is done).
    pub fraction: Option<f64>,
    /// The read is complete.
    pub done: bool,
}

/// Someone who wants to hear of a read's progress (a terminal bar, the daemon's
/// scan row). Called from the reading thread, a few hundred times per file at most.
#[derive(Clone)]
pub struct ProgressObserver(pub Arc<dyn Fn(&ReadProgress) + Send + Sync>);

impl ProgressObserver {
    pub fn new(f: impl Fn(&ReadProgress) + Send + Sync + 'static) -> Self {
        ProgressObserver(Arc::new(f))
    }
}

impl std::fmt::Debug for ProgressObserver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ProgressObserver")
    }
}

/// Turns per-chunk counts into observer calls (at most one per 1 % or per
/// `min_points`) and a tracing `info` event per 10 %.
pub(crate) struct Reporter<'a> {
    observer: Option<&'a ProgressObserver>,
    expected: Option<u64>,
    file: &'a std::path::Path,
    next_tenth: u64,
    last_told: u64,
}

/// Without an expected count, tell the observer every this many points.
const UNSIZED_STEP_POINTS: u64 = 5_000_000;

impl<'a> Reporter<'a> {
    pub(crate) fn new(
        file: &'a std::path::Path,
        expected: Option<u64>,
        observer: Option<&'a ProgressObserver>,
    ) -> Self {
        Reporter {
            observer,
            expected: expected.filter(|&n| n > 0),
            file,
            next_tenth: 1,
            last_told: 0,
        }
    }

    pub(crate) fn chunk(&mut self, points_read: u64, voxels: u64) {
        let fraction = self
            .expected
            .map(|n| (points_read as f64 / n as f64).min(1.0));
        if let (Some(f), Some(n)) = (fraction, self.expected) {
            while self.next_tenth <= 9 && f >= self.next_tenth as f64 / 10.0 {
                tracing::info!(
                    file = %self.file.display(),
                    percent = self.next_tenth * 10,
                    points_read,
                    points_expected = n,
                    voxels,
                    "reading scan"
                );
                self.next_tenth += 1;
            }
        }
        let step = self
            .expected
            .map_or(UNSIZED_STEP_POINTS, |n| (n / 100).max(1));
        if points_read - self.last_told >= step {
            self.last_told = points_read;
            self.tell(ReadProgress {
                points_read,
                points_expected: self.expected,
                voxels,
                fraction,
                done: false,
            });
        }
    }

    pub(crate) fn done(&mut self, points_read: u64, voxels: u64) {
        tracing::info!(
            file = %self.file.display(),
            percent = 100,
            points_read,
            voxels,
            "scan read"
        );
        self.tell(ReadProgress {
            points_read,
            points_expected: self.expected,
            voxels,
            fraction: Some(1.0),
            done: true,
        });
    }

    fn tell(&self, p: ReadProgress) {
        if let Some(o) = self.observer {
            (o.0)(&p);
        }
    }
}
