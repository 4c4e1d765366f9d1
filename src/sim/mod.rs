//! The terrestrial-laser-scan simulator.
// Placeholder: being written.
