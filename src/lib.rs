//! scan2twin keeps a factory's as-is layout current from laser scans.
//!
//! The work lives in the crates under `crates/` (see `ARCHITECTURE.md`); this
//! crate is the command line and a facade that re-exports them under the
//! module names the integration tests and benches use:
//!
//! ```text
//! geom (cloud, io, ingest, mesh, model, layout) ─► library (SQLite catalogue)
//!      └─► engine (segment, register, align, track) ─┴─► twin (one scan end to end)
//!           store · export · viz · sim ─► service (daemon, api, alerts, config) ─► cli
//! ```

pub use scan2twin_engine::{align, register, segment, track};
pub use scan2twin_geom::{cloud, footprint, ingest, io, layout, mesh, model, rng, units};
pub use scan2twin_service::{alerts, api, config, daemon};
pub use scan2twin_twin::scanned;
pub use {
    scan2twin_export as export, scan2twin_library as library, scan2twin_sim as sim,
    scan2twin_sql as sql, scan2twin_store as store, scan2twin_twin as twin, scan2twin_viz as viz,
};

pub use scan2twin_engine::{AlignParams, RegisterParams, SegmentParams, TrackParams};
pub use scan2twin_geom::{Change, Diff, DiffParams, Layout, Placement, PointCloud};
pub use scan2twin_service::Settings;
pub use scan2twin_twin::{ScanInput, ScanReport, Twin, TwinParams};
