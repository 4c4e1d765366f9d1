//! Registration of models and scans: the pure, synchronous core.
//!
//! * [`prepared`]: downsampled clouds with KD-tree and normals, built once, reused;
//!   a library model's are stored beside it ([`stored`]) and read back at start.
//! * [`icp`]: point-to-plane ICP and GICP, robust, coarse to fine, 4 or 6 DOF.
//! * [`features`]: FPFH descriptors and mutual-nearest correspondences.
//! * [`coarse`]: RANSAC global registration (4-DOF with one-point samples, 6-DOF
//!   with three-point samples and prerejection) and yaw hypotheses.
//! * [`pairwise`](fn@pairwise): the two-scan pipeline on [`PointCloud`]s.
//! * [`scanned_pair`]: a scanned object into another scan of it (no shared points, clutter).
//! * [`pipeline`]: regions against the model bank ([`bank`]): candidates
//!   ([`candidates`], sized by what the view measures, [`view`], and its
//!   [`extent_profile`]), coarse hypotheses, the one pose refinement ([`refine`],
//!   which tracking runs too) and the score ([`score`]); its [`layout`]. Each region
//!   is tried again without early exits, or with models smaller than the view, when
//!   the first attempt does not hold (`attempts`); segmented fragments of one
//!   machine are registered as one ([`fragments`]).
//!
//! Everything here works on `f32` local coordinates (offsets from a cloud's
//! origin); only [`pairwise`](fn@pairwise) deals with the clouds' `f64` origins.

mod attempts;
pub mod bank;
pub mod candidates;
pub mod coarse;
pub mod extent_profile;
pub mod features;
pub mod fragments;
mod hypotheses;
pub mod icp;
pub mod layout;
mod loose;
mod main_object;
pub mod pairwise;
mod per_region;
pub mod pipeline;
pub mod prepared;
pub mod refine;
pub mod region;
pub mod scanned_pair;
pub mod score;
pub mod sources;
mod specks;
pub mod stored;
pub mod symmetry;
pub mod view;

pub use pairwise::{pairwise, PairwiseParams, PairwiseResult};
