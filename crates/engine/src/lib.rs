//! The scan-geometry engine: from a cloud (and the last layout) to placements.
//!
//! ```text
//! fit: prepared clouds, ICP, features, the model bank — used by all below
//!
//! cloud ─► segment (structure out, clusters → regions)
//!       ─► register (candidates → coarse → fine → score → decision)
//! cloud + last layout ─► align (scan → site frame) ─► track (re-register from last poses)
//! ```
//!
//! Synchronous and pure: uses only `scan2twin-geom`. Where the model samples
//! come from is a [`fit::sources::SampleSource`]; the SQLite library that
//! implements it sits above, in `scan2twin-twin`.

pub mod align;
pub mod fit;
pub mod register;
pub mod segment;
pub mod track;

pub use align::{AlignParams, SiteAlignment};
pub use register::pipeline::RegisterParams;
pub use segment::SegmentParams;
pub use track::TrackParams;
