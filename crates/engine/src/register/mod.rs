//! Registration of models and scans: the pure, synchronous core.
//!
//! The clouds, aligners and model bank it builds on are the registration core,
//! [`crate::fit`] (re-exported here under their old paths).
//!
//! * [`coarse`]: RANSAC global registration (4-DOF with one-point samples, 6-DOF
//!   with three-point samples and prerejection) and yaw hypotheses.
//! * [`pairwise`](fn@pairwise): the two-scan pipeline on [`PointCloud`]s.
//! * [`scanned_pair`]: a scanned object into another scan of it (no shared points, clutter).
//! * [`pipeline`]: regions against the model bank ([`bank`]): candidates
//!   ([`candidates`], sized by what the view measures, [`descriptor`]), coarse hypotheses, the one pose refinement ([`refine`],
//!   which tracking runs too) and the score ([`score`]); its [`layout`]. Each region
//!   is tried again without early exits, or with models smaller than the view, when
//!   the first attempt does not hold (`attempts`); segmented fragments of one
//!   machine are registered as one ([`fragments`]).
//!
//! Everything here works on `f32` local coordinates (offsets from a cloud's
//! origin); only [`pairwise`](fn@pairwise) deals with the clouds' `f64` origins.

mod attempts;
pub mod candidates;
mod choice;
mod clusters;
pub mod coarse;
pub mod fragments;
mod hypotheses;
pub mod layout;
mod loose;
mod outcome;
pub mod pairwise;
mod params;
mod per_region;
pub mod pipeline;
pub mod refine;
pub mod region;
pub mod scanned_pair;
pub mod score;

pub use crate::fit::{
    bank, descriptor, extent_profile, features, icp, prepared, sources, stored, symmetry,
};
pub use pairwise::{pairwise, PairwiseParams, PairwiseResult};
