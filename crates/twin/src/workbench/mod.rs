//! The planner's workbench (issue 35): what a person asks of one box of the
//! last scan, on demand, rather than of a whole scan.
//!
//! * [`boxes`]: a box (drawn by hand, or a facility's) registered against the
//!   library — every candidate, the ones a filter leaves, or one model — and
//!   the ranked candidates answered, nothing stored.
//! * [`add`]: a chosen candidate (or a dummy of the box when none fits)
//!   becomes a new facility of a layout, with a `manual` change.
//! * [`scan`]: the last scan read as processing read it, in the site frame.
//! * [`deviation`]: where the placed model and the scan disagree, as a
//!   top-down grid of the scan points' distances to the model's surface.
//!
//! Every function here is synchronous and pure over the twin's bank and the
//! scan's cloud; the daemon decides which scan, which layout and who commits.

pub mod add;
pub mod boxes;
pub mod deviation;
pub mod scan;

pub use add::{add_facility, NewFacility};
pub use boxes::{BoxCandidate, BoxQuery, BoxRegistration, WorkbenchError};
pub use deviation::{deviation_map, DeviationError, DeviationMap, DeviationParams};
pub use scan::scan_in_site;
