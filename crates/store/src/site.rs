//! Sites (issue 32): every scan, layout version, facility, change, event,
//! audit entry and plan belongs to one site — a plant or a hall, named by an
//! id such as `augsburg-hall-3` (`[[sites]]` in the config).
//!
//! The store takes the site explicitly: [`Store::site`] hands out a
//! [`SiteStore`], a handle on one site whose methods read and write only that
//! site's rows (`store.site("augsburg-hall-3").current_layout()`). What is the
//! fleet's, not a site's, stays on [`Store`]: the queue's recovery and its
//! oldest scan across sites ([`Store::claim_next`]), scans by their id (ids
//! are unique across sites), webhook deliveries, metrics counts, and where a
//! library model is used.
//!
//! A store written before sites existed holds one site, [`DEFAULT_SITE`]
//! (`default`): its migration gives every row that site. Ids stay unique
//! across the store — scans `S-…`, events `E-…`, plans — and so do layout
//! version numbers: one sequence for every site, so a site's versions increase
//! in the order they were made but need not be consecutive (a single site's
//! are 1, 2, 3, … as before). Facility ids (`F-0001`) are per site.

use super::{Result, Store};

/// The site every row of a store written before sites belongs to, and the
/// one site of a config without `[[sites]]`.
pub const DEFAULT_SITE: &str = "default";

/// Why a site id cannot be used: the text says what is wrong with it.
pub fn check_site_id(id: &str) -> std::result::Result<(), String> {
    if id.is_empty() || id.len() > 63 {
        return Err(format!("site id {id:?} must be 1 to 63 characters long"));
    }
    let allowed = |c: char| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-';
    if let Some(bad) = id.chars().find(|c| !allowed(*c)) {
        return Err(format!(
            "site id {id:?} holds {bad:?}: only lowercase letters, digits and '-' are allowed"
        ));
    }
    if id.starts_with('-') || id.ends_with('-') {
        return Err(format!("site id {id:?} must not start or end with '-'"));
    }
    Ok(())
}

/// One site's part of the store: every method reads and writes that site's rows only.
pub struct SiteStore<'s> {
    pub(crate) store: &'s mut Store,
    pub(crate) site: &'s str,
}

impl std::fmt::Debug for SiteStore<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SiteStore")
            .field("location", &self.store.location)
            .field("site", &self.site)
            .finish()
    }
}

impl Store {
    /// The handle on one site's rows (the site needs no row of its own: a
    /// site with nothing stored reads as empty).
    pub fn site<'s>(&'s mut self, site: &'s str) -> SiteStore<'s> {
        SiteStore { store: self, site }
    }

    /// Every site that has a scan, a layout version or an event, sorted (to
    /// warn about stored sites the config no longer names).
    pub fn stored_sites(&mut self) -> Result<Vec<String>> {
        self.with_conn(|c| {
            Ok(c.query_texts(
                "SELECT site FROM scans UNION SELECT site FROM layout_versions UNION SELECT site FROM events ORDER BY 1",
                &[],
            )?)
        })
    }
}

/// A site's handle is also the store: what the fleet shares (a scan by its
/// id, deliveries, metrics) is reached through it too. The fleet's methods are
/// named apart from the site's (`all_scans`, `claim_any`, `scan_by_id`), so a
/// site's call never reaches every site's rows by accident.
impl std::ops::Deref for SiteStore<'_> {
    type Target = Store;
    fn deref(&self) -> &Store {
        self.store
    }
}

impl std::ops::DerefMut for SiteStore<'_> {
    fn deref_mut(&mut self) -> &mut Store {
        self.store
    }
}

impl SiteStore<'_> {
    /// The site's id.
    pub fn id(&self) -> &str {
        self.site
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn site_ids_are_lowercase_digits_and_dashes() {
        for good in ["default", "augsburg-hall-3", "p1", "a"] {
            assert_eq!(check_site_id(good), Ok(()), "{good}");
        }
        for (bad, says) in [
            ("", "1 to 63"),
            ("Augsburg", "'A'"),
            ("hall_3", "'_'"),
            ("hall 3", "' '"),
            ("-hall", "start or end"),
            ("hall/3", "'/'"),
        ] {
            let err = check_site_id(bad).unwrap_err();
            assert!(err.contains(says), "{bad}: {err}");
        }
        assert!(check_site_id(&"a".repeat(64)).is_err());
    }
}
