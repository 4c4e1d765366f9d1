//! A library model as geometry: its record, its metrics (footprint, volumes),
//! surface samples and shape descriptor, and the opaque preparations kept beside
//! it. Pure: the SQLite catalogue that stores them is `scan2twin-library`, which
//! re-exports these modules under its own name.

pub mod descriptor;
pub mod metadata;
mod prepared_row;
pub mod record;
pub mod samples;

pub use prepared_row::PreparedRow;
pub use record::ModelRecord;
