//! The model library: a SQLite catalogue of CAD models with metadata and filter.
// Placeholder: being written.
