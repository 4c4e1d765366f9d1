//! Registration of models to scan regions.
// Placeholder: being written.
