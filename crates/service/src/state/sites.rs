//! The sites the daemon keeps (`[[sites]]`, `config::sites`) and what each
//! one shares between the tasks and the API: its inbox, its schedule and the
//! schedule's status for `/health`. The first site is the default one (the
//! unprefixed routes address it).

use crate::config::{Settings, Site};
use crate::state::ScheduleStatus;

/// One site and its live status.
#[derive(Debug)]
pub struct SiteState {
    pub site: Site,
    /// Its scheduled rescans and overdue watch, for `/health` and `/sites`.
    pub schedule: ScheduleStatus,
}

impl SiteState {
    pub fn id(&self) -> &str {
        &self.site.id
    }
}

/// Every site, the default one first (never empty).
#[derive(Debug)]
pub struct Sites(Vec<SiteState>);

impl Sites {
    pub fn of(settings: &Settings) -> Sites {
        Sites(
            settings
                .sites()
                .into_iter()
                .map(|site| SiteState {
                    site,
                    schedule: ScheduleStatus::default(),
                })
                .collect(),
        )
    }

    /// The site the unprefixed routes address.
    pub fn default_site(&self) -> &SiteState {
        &self.0[0]
    }

    pub fn get(&self, id: &str) -> Option<&SiteState> {
        self.0.iter().find(|s| s.site.id == id)
    }

    pub fn iter(&self) -> impl Iterator<Item = &SiteState> {
        self.0.iter()
    }

    /// The ids, in the config's order (for error messages).
    pub fn ids(&self) -> Vec<&str> {
        self.0.iter().map(SiteState::id).collect()
    }
}
