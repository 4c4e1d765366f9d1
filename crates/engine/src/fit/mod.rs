//! The registration core that [`crate::register`], [`crate::align`] and
//! [`crate::track`] all use: clouds made ready to align, the aligners, and the
//! models they are aligned to.
//!
//! * [`prepared`]: downsampled clouds with KD-tree and normals, built once, reused,
//!   and the [`prepared::Levels`] of a coarse-to-fine pyramid.
//! * [`icp`]: point-to-plane ICP and GICP, robust, coarse to fine, 4 or 6 DOF.
//! * [`features`]: FPFH descriptors and mutual-nearest correspondences.
//! * [`descriptor`]: the upright footprint and height of a view or a model, and
//!   its [`extent_profile`] at every yaw.
//! * [`symmetry`]: how far a motion moves a model's surface, and its turn symmetry.
//! * [`bank`]: the candidate models prepared once; their samples come from a
//!   [`sources::SampleSource`], their stored preparations are [`stored`].
//!
//! Nothing here knows regions, segmentation or layouts: those are the callers'.

pub mod bank;
pub mod descriptor;
pub mod extent_profile;
pub mod features;
pub mod icp;
pub mod prepared;
pub mod sources;
pub mod stored;
pub mod symmetry;
