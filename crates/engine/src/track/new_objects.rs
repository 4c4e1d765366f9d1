//! What a rescan's new objects are before they become facilities
//! (`[track.new_objects]`): a person standing in an aisle, anything below a
//! stated size, or the building seen again where the last site map saw it
//! (`super::building`), never is one; everything else new is `pending` until the next
//! scan that sees its place sees it again (a cart or a pallet stack is often
//! gone by then).

/// Which new objects are transients, and whether new objects wait for a
/// second sighting.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NewObjectParams {
    /// A new object no library model explains (a dummy) that is this tall (m) …
    /// Default [1.2, 2.1].
    pub person_height_m: [f64; 2],
    /// … and no longer than this on either side of its footprint is a person,
    /// never a facility (m). Default 1.0.
    pub person_max_side_m: f64,
    /// A new dummy whose longest side is shorter than this is never a facility (m). Default 0.25.
    pub min_side_m: f64,
    /// New objects are `pending` (change `appeared`) until seen again; false
    /// adds them at once, as before. Default true.
    pub pending: bool,
    /// A new dummy with at least this share of its points (those in the site
    /// map's height band, outside every previous facility) where the last
    /// scan's site map saw the building (a cell occupied, or next to one) is
    /// the building seen again — a wall a drifting map bent —, never a
    /// facility (`track/building.rs`). Above 1 turns it off. Default 0.5.
    pub building_share: f64,
    /// … judged only on at least this many such points. Default 200.
    pub building_min_points: usize,
}

impl Default for NewObjectParams {
    fn default() -> Self {
        NewObjectParams {
            person_height_m: [1.2, 2.1],
            person_max_side_m: 1.0,
            min_side_m: 0.25,
            pending: true,
            building_share: 0.5,
            building_min_points: 200,
        }
    }
}

impl NewObjectParams {
    /// Why a new dummy of box `extent_m` (length, width, height) is not a
    /// facility, if it is not.
    pub fn transient(&self, extent_m: [f64; 3]) -> Option<&'static str> {
        let long = extent_m[0].max(extent_m[1]);
        let [lo, hi] = self.person_height_m;
        if (lo..=hi).contains(&extent_m[2]) && long <= self.person_max_side_m {
            return Some("person-sized");
        }
        (long < self.min_side_m).then_some("below the smallest facility")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn people_and_crumbs_are_transients_machines_are_not() {
        let p = NewObjectParams::default();
        assert_eq!(p.transient([0.55, 0.4, 1.75]), Some("person-sized"));
        assert_eq!(
            p.transient([0.2, 0.1, 0.3]),
            Some("below the smallest facility")
        );
        assert_eq!(p.transient([1.2, 0.8, 1.0]), None); // a cart
        assert_eq!(p.transient([0.6, 0.6, 2.4]), None); // a tall cabinet
    }
}
