//! Facility ids (`F-0001`, …): the one place they are written and read.
//! Ids are stable across rescans and never reused: a new facility gets one
//! past the highest id ever issued.

/// The number of a facility id: `F-0042` is 42.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct FacilityId(pub u32);

impl FacilityId {
    /// Reads `F-nnnn`; `None` for ids of another shape (a person's own ids).
    pub fn parse(text: &str) -> Option<FacilityId> {
        let digits = text.strip_prefix("F-")?;
        if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        digits.parse().ok().map(FacilityId)
    }

    /// One past the highest of `ids` (`F-0001` when there are none of this shape).
    pub fn next_after<'a>(ids: impl IntoIterator<Item = &'a str>) -> FacilityId {
        let highest = ids
            .into_iter()
            .filter_map(FacilityId::parse)
            .map(|f| f.0)
            .max()
            .unwrap_or(0);
        FacilityId(highest + 1)
    }
}

impl std::fmt::Display for FacilityId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "F-{:04}", self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip_and_the_next_is_past_the_highest() {
        assert_eq!(FacilityId(7).to_string(), "F-0007");
        assert_eq!(FacilityId(12345).to_string(), "F-12345");
        assert_eq!(FacilityId::parse("F-0042"), Some(FacilityId(42)));
        assert_eq!(FacilityId::parse("F-"), None);
        assert_eq!(FacilityId::parse("press-1"), None);
        assert_eq!(FacilityId::parse("F-+3"), None);
        assert_eq!(
            FacilityId::next_after(["F-0002", "lathe", "F-0010"]),
            FacilityId(11)
        );
        assert_eq!(FacilityId::next_after([]), FacilityId(1));
    }
}
