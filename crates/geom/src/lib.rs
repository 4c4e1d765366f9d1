//! The geometry core of scan2twin: what a scan and a model *are*, with no
//! services (no async runtime, no SQL, no viewer).
//!
//! ```text
//! scan file ─► io (read any format, in chunks) ─► ingest (voxels on the fly) ─► cloud (PointCloud, voxel, normals, crop)
//! model file ─► mesh (CAD files to triangles) ─► model (metrics, samples, descriptor)
//! layout: placements (world_from_model), facility ids, diff
//! ```
//!
//! Every crate above may use this one; it uses none of them.

pub mod cloud;
pub mod footprint;
pub mod ingest;
pub mod io;
pub mod layout;
pub mod mesh;
pub mod model;
pub mod rng;
pub mod units;

pub use cloud::PointCloud;
pub use layout::{diff, Change, Diff, DiffParams, Layout, Placement};
