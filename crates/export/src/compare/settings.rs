//! The `[compare]` section of the config file: when a facility counts as where
//! the plan puts it, and how far the matcher looks for it. Defaults live here.

use serde::{Deserialize, Serialize};

/// Every comparison setting, with its default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CompareSettings {
    /// A matched facility whose model origin is farther than this from the
    /// plan's (in the floor plane and in height) deviates. Default 50 mm: plans
    /// are drawn to a few centimetres, registration is good to a few millimetres.
    pub tolerance_mm: f64,
    /// A matched facility turned by more than this from the plan deviates.
    /// Default 1°.
    pub tolerance_deg: f64,
    /// A planned facility without an id (or with one the as-is layout does not
    /// know) is matched to the nearest as-is facility of its model within this
    /// distance of the footprint centres, and to one of another model (`other_model`)
    /// only when their footprints overlap. Default 3 m: farther, a planner would
    /// call it another place, so the plan's one is missing and the as-is one unplanned.
    pub match_radius_m: f64,
}

impl Default for CompareSettings {
    fn default() -> Self {
        CompareSettings {
            tolerance_mm: 50.0,
            tolerance_deg: 1.0,
            match_radius_m: 3.0,
        }
    }
}
