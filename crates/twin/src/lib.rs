//! One scan end to end: the only place that composes the geometry steps.
//!
//! [`Twin`] holds what stays warm between scans — the model bank (samples,
//! pyramids and KD-trees built on first use) and the parameters — and
//! [`Twin::process`] takes one scan file and the current layout (or none) to the
//! next layout:
//!
//! ```text
//! read ─► (no layout yet)  segment ─► register every region            ─► layout
//!     └─► (a layout)       align to its site ─► track from the last poses ─► layout ─► diff
//! ```
//!
//! The CLI (`register`, `demo`) and the daemon (`serve`) are thin edges around
//! it, so they cannot drift apart. The bank is rebuilt only when the library's
//! models change ([`Twin::refresh_library`]); extents written into the layout come
//! from the bank's own entries, so a library edited meanwhile cannot mix sizes.

mod bank;
mod carry;
pub mod edit;
mod error;
mod first;
mod library_bank;
mod pending;
mod rescan;
pub mod scanned;
pub mod workbench;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use bank::load_bank;
use carry::{keep_manual, renumber_new};
use scan2twin_engine::align::{align_to_site, site_map_of, AlignParams, SiteAlignment};
use scan2twin_engine::register::bank::ModelBank;
use scan2twin_engine::register::pipeline::{RegionInput, RegisterParams};
use scan2twin_engine::segment::{Region, SegmentParams};
use scan2twin_engine::track::{FacilityTrack, TrackParams};
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::ingest::{ingest, IngestParams, ProgressObserver};
use scan2twin_geom::layout::{diff, AlignStatus, Diff, DiffParams, FacilityId, Layout, ScanRef};
use scan2twin_library::import::sha256_file;
pub use scan2twin_library::LibraryLocation;

pub use error::Error;
pub use library_bank::bank_from_library;

/// Every setting a scan's processing reads, with the defaults of each step.
#[derive(Debug, Clone, Default)]
pub struct TwinParams {
    /// Site alignment of rescans.
    pub align: AlignParams,
    pub segment: SegmentParams,
    /// Registration of first scans; tracking registers its new clusters with
    /// `track.register`, which [`TwinParams::with_register`] keeps equal.
    pub register: RegisterParams,
    pub track: TrackParams,
    pub diff: DiffParams,
    /// How [`Twin::process`] reads the scan file (voxel of the streaming ingest).
    pub ingest: IngestParams,
}

impl TwinParams {
    /// The same registration settings for first scans and for tracking.
    pub fn with_register(mut self, register: RegisterParams) -> Self {
        self.register = register;
        self.track.register = register;
        self
    }
}

/// One scan to process.
#[derive(Debug, Clone, Default)]
pub struct ScanInput {
    pub path: PathBuf,
    /// The scan's id (`S-…`) and time (RFC 3339), recorded in `layout.scan`.
    pub id: Option<String>,
    pub time: Option<String>,
    /// Regions a person drew; `None` segments the scan automatically. Ignored
    /// when there is a previous layout (tracking finds its own clusters).
    pub regions: Option<Vec<RegionInput>>,
    /// The lowest id a new facility may get: one past every id ever issued
    /// (the daemon's store knows removed ones the previous layout no longer
    /// holds). Default: past the previous layout's ids.
    pub next_facility: Option<FacilityId>,
    /// Told how far the read of `path` has come (a terminal bar, the daemon's scan row).
    pub progress: Option<ProgressObserver>,
}

/// Seconds per stage of one scan.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct StageTimings {
    pub read_secs: f64,
    /// Site alignment of a rescan.
    pub align_secs: f64,
    pub segment_secs: f64,
    /// Registration of first-scan regions, or tracking less its segmentation.
    pub register_secs: f64,
    pub diff_secs: f64,
    pub total_secs: f64,
}

/// What one scan gave.
#[derive(Debug, Clone)]
pub struct ScanReport {
    pub layout: Layout,
    /// Changes from the previous layout (`None` for a first scan).
    pub diff: Option<Diff>,
    /// The regions registered (first scans; empty when tracking).
    pub regions: Vec<Region>,
    /// Per known facility: how tracking resolved it (empty for a first scan).
    pub facilities: Vec<FacilityTrack>,
    pub timings: StageTimings,
    /// The scan's points (moved here, not copied), for viewers (`viz`).
    pub points: Arc<ScanPoints>,
}

/// A processed scan's points and what segmentation said of each.
#[derive(Clone, Default)]
pub struct ScanPoints {
    pub cloud: PointCloud,
    /// Per point, for an automatically segmented first scan: `LABEL_STRUCTURE`,
    /// `LABEL_CLUTTER` or the 1-based index into `ScanReport::regions`.
    pub labels: Option<Vec<u32>>,
    /// Indices of the floor points (empty when not segmented here).
    pub floor: Vec<usize>,
}

impl std::fmt::Debug for ScanPoints {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ScanPoints")
            .field("points", &self.cloud.len())
            .field("labels", &self.labels.is_some())
            .field("floor", &self.floor.len())
            .finish()
    }
}

/// The warm state between scans: the library's bank and the parameters.
pub struct Twin {
    library: LibraryLocation,
    /// The library as errors name it (the file, or the masked URL).
    library_path: PathBuf,
    bank: ModelBank,
    /// `(name, sha256)` of every model the bank was built from, sorted.
    fingerprint: Vec<(String, String)>,
    /// The library's version when the bank was built (`Library::version`).
    library_version: i64,
    params: TwinParams,
}

impl std::fmt::Debug for Twin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Twin")
            .field("library", &self.library_path)
            .field("models", &self.fingerprint.len())
            .finish()
    }
}

impl Twin {
    /// A twin on the library `library` names (a SQLite file, or the fleet's
    /// PostgreSQL catalogue), which must exist and hold models.
    pub fn open(library: impl Into<LibraryLocation>, params: TwinParams) -> Result<Twin, Error> {
        let library = library.into();
        let loaded = load_bank(&library)?;
        Ok(Twin {
            library_path: PathBuf::from(library.to_string()),
            library,
            bank: loaded.bank,
            fingerprint: loaded.fingerprint,
            library_version: loaded.version,
            params,
        })
    }

    pub fn params(&self) -> &TwinParams {
        &self.params
    }

    pub fn bank(&self) -> &ModelBank {
        &self.bank
    }

    /// The library as messages name it: the file, or the URL with its password masked.
    pub fn library_path(&self) -> &Path {
        &self.library_path
    }

    /// Where the library is.
    pub fn library(&self) -> &LibraryLocation {
        &self.library
    }

    /// Registers every region with the library model `name` only (the CLI's
    /// `--model`), first scans and tracking alike. An unknown name is refused.
    pub fn force_model(&mut self, name: &str) -> Result<(), Error> {
        let i = self
            .bank
            .entries()
            .iter()
            .position(|e| e.name == name)
            .ok_or_else(|| Error::UnknownModel {
                library: self.library_path.clone(),
                model: name.to_string(),
            })?;
        self.params.register.forced_model = Some(i);
        self.params.track.register.forced_model = Some(i);
        Ok(())
    }

    /// One scan to the next layout (module doc). `previous` is the current
    /// layout; `None` (or a layout without placements) registers from scratch.
    pub fn process(
        &self,
        scan: &ScanInput,
        previous: Option<&Layout>,
    ) -> Result<ScanReport, Error> {
        let span = tracing::info_span!("scan", id = scan.id.as_deref().unwrap_or("-"), file = %scan.path.display());
        let _enter = span.enter();
        let started = Instant::now();
        // The file is read twice at once: hashed on one thread, downsampled on
        // the other (the hash needs no more than a read buffer).
        let (sha256, file) = std::thread::scope(|s| {
            let hash = s.spawn(|| sha256_file(&scan.path));
            let file = ingest(&scan.path, &self.params.ingest, scan.progress.as_ref());
            (hash.join(), file)
        });
        let file = file?;
        if file.cloud.is_empty() {
            return Err(Error::NoPoints(scan.path.clone()));
        }
        let sha256 = match sha256 {
            Ok(hash) => hash?,
            Err(_) => sha256_file(&scan.path)?,
        };
        let read_secs = started.elapsed().as_secs_f64();
        tracing::debug!(
            points = file.points_read,
            voxels = file.cloud.len(),
            read_secs,
            "scan read"
        );
        let scan_ref = ScanRef {
            file: absolute(&scan.path).display().to_string(),
            points: file.points_read,
            sha256,
            id: scan.id.clone(),
            time: scan.time.clone(),
        };
        let mut report = self.process_cloud(file.cloud, scan_ref, scan, previous)?;
        report.timings.read_secs = read_secs;
        report.timings.total_secs = started.elapsed().as_secs_f64();
        Ok(report)
    }

    /// [`Twin::process`] on a cloud already in memory (`scan.path` is only named
    /// in messages; `scan_ref` is what the layout records).
    pub fn process_cloud(
        &self,
        mut cloud: PointCloud,
        scan_ref: ScanRef,
        scan: &ScanInput,
        previous: Option<&Layout>,
    ) -> Result<ScanReport, Error> {
        let started = Instant::now();
        let mut timings = StageTimings::default();
        // A layout with nothing in it but its site map still anchors the next scan.
        let previous = previous.filter(|l| !l.placements.is_empty() || l.site_map.is_some());
        let mut report = match previous {
            None => {
                let mut report = self.register_first(&cloud, scan, scan_ref, &mut timings);
                set_alignment(&mut report.layout, &SiteAlignment::identity());
                report
            }
            Some(previous) => {
                let site = align_to_site(&cloud, previous, &self.bank, &self.params.align);
                timings.align_secs = site.secs;
                if site.alignment.status == AlignStatus::Ambiguous {
                    return Err(Error::Ambiguous {
                        file: scan.path.clone(),
                        explained: site.alignment.explained,
                    });
                }
                let t = Instant::now();
                let (site, mut out) = self.track_aligned(&mut cloud, previous, site, &scan.path)?;
                timings.segment_secs = out.timings.segment_secs;
                timings.register_secs = t.elapsed().as_secs_f64() - out.timings.segment_secs;
                let mut layout = std::mem::take(&mut out.layout);
                layout.scan = scan_ref;
                let mut site = site;
                self.settle(previous, &mut layout, &out, &mut site, &mut cloud);
                set_alignment(&mut layout, &site);
                keep_manual(previous, &mut layout);
                let mut facilities = out.facilities;
                let new_objects = &self.params.track.new_objects;
                pending::settle_new_objects(previous, &mut layout, &mut facilities, new_objects);
                if let Some(floor) = scan.next_facility {
                    renumber_new(&mut layout, &mut facilities, floor);
                }
                ScanReport {
                    layout,
                    diff: None,
                    regions: Vec::new(),
                    facilities,
                    timings,
                    points: Arc::default(),
                }
            }
        };
        self.describe_shapes(&mut report.layout);
        let track = self.params.track.for_scan(&cloud);
        scan2twin_engine::track::seen::observe(&cloud, &mut report.layout, &self.bank, &track);
        let older_map = previous.and_then(|p| p.site_map.as_ref());
        report.layout.site_map = site_map_of(&cloud, older_map, &self.params.align.map);
        let points = Arc::make_mut(&mut report.points);
        points.cloud = cloud;
        if let Some(previous) = previous {
            let t = Instant::now();
            report.diff = Some(diff(previous, &report.layout, &self.params.diff));
            report.timings.diff_secs = t.elapsed().as_secs_f64();
        }
        report.timings.total_secs = started.elapsed().as_secs_f64();
        tracing::info!(
            facilities = report.layout.placements.len(),
            changes = report.diff.as_ref().map_or(0, |d| d.changes.len()),
            total_secs = report.timings.total_secs,
            "scan processed"
        );
        Ok(report)
    }
}

/// Records in `layout` how its scan was put into the site frame.
fn set_alignment(layout: &mut Layout, site: &SiteAlignment) {
    layout.site_from_scan = Some(site.site_from_scan.to_rows());
    layout.alignment = Some(site.alignment);
}

fn absolute(path: &Path) -> PathBuf {
    std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::*;
    use scan2twin_engine::track::Resolution;
    use scan2twin_geom::layout::{Placement, Pose, Status};

    fn track_of(id: &str, resolution: Resolution) -> FacilityTrack {
        FacilityTrack::new(id, "m", resolution)
    }

    #[test]
    fn a_new_facility_never_gets_the_id_of_a_removed_one() {
        let place = |id: &str| {
            Placement::new(
                id.into(),
                "m".into(),
                Status::Placed,
                &Pose::identity(),
                [1.0; 3],
            )
        };
        let mut layout = Layout {
            placements: vec![place("F-0001"), place("F-0002")],
            ..Default::default()
        };
        let added = Resolution::Added {
            region: "R1".into(),
        };
        let mut facilities = vec![
            track_of("F-0001", Resolution::Tracked),
            track_of("F-0002", added),
        ];
        // F-0002 and F-0003 were issued before (F-0003 removed since): the arrival is F-0004.
        renumber_new(&mut layout, &mut facilities, FacilityId(4));
        let ids: Vec<&str> = layout
            .placements
            .iter()
            .map(|p| p.facility.as_str())
            .collect();
        assert_eq!(ids, ["F-0001", "F-0004"]);
        assert_eq!(facilities[1].facility, "F-0004");
    }

    #[test]
    fn a_confirmed_model_outlives_a_rescan_that_proposes_another() {
        let mut confirmed = Placement::new(
            "F-0001".into(),
            "press".into(),
            Status::Placed,
            &Pose::identity(),
            [1.0; 3],
        );
        confirmed.confirmed = true;
        confirmed.name = Some("Press 3".into());
        let previous = Layout {
            placements: vec![confirmed.clone()],
            ..Default::default()
        };
        let proposed = Placement::new(
            "F-0001".into(),
            "lathe".into(),
            Status::Placed,
            &Pose::identity(),
            [1.0; 3],
        );
        let mut layout = Layout {
            placements: vec![proposed],
            ..Default::default()
        };
        keep_manual(&previous, &mut layout);
        let p = &layout.placements[0];
        assert_eq!(
            (p.model.as_str(), p.confirmed, p.name.as_deref()),
            ("press", true, Some("Press 3"))
        );
    }
}
