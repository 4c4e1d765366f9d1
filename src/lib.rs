//! scan2twin keeps a factory's as-is layout current from laser scans.
//!
//! Data flows one way through the modules, each owning one step:
//!
//! ```text
//! scan file ─► io (read any format, in chunks) ─► ingest (voxels on the fly) ─► cloud (PointCloud, voxel, normals, crop)
//!           ─► align (a rescan into the site frame of the last layout)
//!           ─► segment (structure out, clusters → regions)
//!           ─► register (candidates from library → coarse → fine → score)
//!           ─► track (previous layout: re-register from last poses, keep facility ids)
//!           ─► layout (placements, diff)
//! models    ─► mesh (CAD files to triangles, surface samples) ─► library (SQLite catalogue)
//! sim: a terrestrial-laser-scan simulator producing scans with ground truth.
//! ```
//!
//! Geometry code is synchronous and pure: it takes parameters with documented
//! defaults and returns a result that says what went wrong instead of panicking.

pub mod alerts;
pub mod align;
pub mod api;
pub mod cloud;
pub mod config;
pub mod daemon;
pub mod export;
pub mod footprint;
pub mod ingest;
pub mod io;
pub mod layout;
pub mod library;
pub mod mesh;
pub mod register;
pub mod rng;
pub mod scanned;
pub mod segment;
pub mod sim;
pub mod sqlite;
pub mod store;
pub mod track;
pub mod twin;
pub mod units;
pub mod viz;
