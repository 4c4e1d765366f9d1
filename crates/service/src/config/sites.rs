//! `[[sites]]` (issue 32): the plants (or halls) one daemon keeps, each with
//! its own scan inbox and schedule. Every scan, layout version, facility,
//! change, event, audit entry and plan belongs to one site; the HTTP API
//! addresses a site as `/api/v1/sites/{site}/…`.
//!
//! Without `[[sites]]` the daemon keeps one site, `default`, whose inbox is
//! `[inbox] dir` and whose schedule is `[schedule]`: a single-plant setup
//! changes nothing. With `[[sites]]` the first one listed is the default site
//! (the one the unprefixed routes address); a site without `inbox` watches
//! `<data_dir>/inbox/<id>`, and one without `schedule` runs `[schedule]` (its
//! command gets `SCAN2TWIN_SITE` and the site's `SCAN2TWIN_INBOX`).
//!
//! A store written before sites holds one site, `default`: keep its history by
//! naming one site `default`. A token may be limited to sites
//! (`[[server.tokens]] sites = [...]`, checked here against the site ids).

use std::collections::BTreeSet;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::Settings;
use crate::schedule::ScheduleSettings;
use scan2twin_store::{check_site_id, DEFAULT_SITE};

/// One `[[sites]]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SiteSettings {
    /// The site's id: lowercase letters, digits and `-`, e.g. `"augsburg-hall-3"`.
    pub id: String,
    /// The site's scan inbox. Default `<data_dir>/inbox/<id>`.
    #[serde(default)]
    pub inbox: Option<PathBuf>,
    /// The site's scheduled rescans and overdue watch (the keys of
    /// `[schedule]`). Default: `[schedule]`.
    #[serde(default)]
    pub schedule: Option<ScheduleSettings>,
}

/// A site as the daemon runs it: every default filled in.
#[derive(Debug, Clone, PartialEq)]
pub struct Site {
    pub id: String,
    /// The folder watched for this site's scans.
    pub inbox: PathBuf,
    pub schedule: ScheduleSettings,
}

impl Settings {
    /// Every site the daemon keeps, the default one first (see the module's doc).
    pub fn sites(&self) -> Vec<Site> {
        if self.sites.is_empty() {
            return vec![Site {
                id: DEFAULT_SITE.to_string(),
                inbox: self.inbox_dir(),
                schedule: self.schedule.clone(),
            }];
        }
        self.sites
            .iter()
            .map(|s| Site {
                id: s.id.clone(),
                inbox: s
                    .inbox
                    .clone()
                    .unwrap_or_else(|| self.data_dir.join("inbox").join(&s.id)),
                schedule: s.schedule.clone().unwrap_or_else(|| self.schedule.clone()),
            })
            .collect()
    }

    /// The site the unprefixed routes and the CLI address.
    pub fn default_site(&self) -> String {
        self.sites
            .first()
            .map_or_else(|| DEFAULT_SITE.to_string(), |s| s.id.clone())
    }

    /// Why `[[sites]]` cannot be used: a bad or repeated id, or two sites
    /// sharing an inbox (the text names the `[[sites]]` entry).
    pub(super) fn check_sites(&self) -> Result<(), String> {
        let mut ids = BTreeSet::new();
        for (k, site) in self.sites.iter().enumerate() {
            check_site_id(&site.id).map_err(|e| format!("[[sites]] number {}: {e}", k + 1))?;
            if !ids.insert(site.id.as_str()) {
                return Err(format!(
                    "[[sites]] id = {:?} is listed twice: every site needs its own id",
                    site.id
                ));
            }
        }
        let known: BTreeSet<String> = self.sites().into_iter().map(|s| s.id).collect();
        for token in &self.server.tokens {
            for site in token.sites.iter().flatten() {
                if !known.contains(site) {
                    return Err(format!(
                        "[[server.tokens]] {:?}: sites names {site:?}, which is not a site of this daemon ({})",
                        token.name,
                        known.iter().cloned().collect::<Vec<_>>().join(", ")
                    ));
                }
            }
        }
        let mut inboxes = std::collections::BTreeMap::new();
        for site in self.sites() {
            if let Some(other) = inboxes.insert(site.inbox.clone(), site.id.clone()) {
                return Err(format!(
                    "[[sites]] {other:?} and {:?} share the inbox {}: a scan must say which site it is of",
                    site.id,
                    site.inbox.display()
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(toml_text: &str) -> Settings {
        toml::from_str(toml_text).unwrap()
    }

    #[test]
    fn without_sites_the_one_site_is_default_with_the_inbox_and_schedule() {
        let s = settings("data_dir = \"d\"\n[schedule]\noverdue_after = \"36h\"\n");
        let sites = s.sites();
        assert_eq!(sites.len(), 1);
        assert_eq!(sites[0].id, "default");
        assert_eq!(sites[0].inbox, PathBuf::from("d/inbox"));
        assert_eq!(sites[0].schedule.overdue_after.as_deref(), Some("36h"));
        assert_eq!(s.default_site(), "default");
        s.check_sites().unwrap();
    }

    #[test]
    fn sites_get_their_inbox_and_schedule_or_the_defaults() {
        let s = settings(
            r#"
data_dir = "d"
[schedule]
overdue_after = "36h"
[[sites]]
id = "augsburg-hall-3"
inbox = "/srv/in/a"
schedule = { cron = "0 2 * * *", command = "true" }
[[sites]]
id = "pilsen"
"#,
        );
        let sites = s.sites();
        assert_eq!(s.default_site(), "augsburg-hall-3");
        assert_eq!(sites[0].inbox, PathBuf::from("/srv/in/a"));
        assert_eq!(sites[0].schedule.cron.as_deref(), Some("0 2 * * *"));
        assert_eq!(sites[0].schedule.overdue_after, None);
        assert_eq!(sites[1].inbox, PathBuf::from("d/inbox/pilsen"));
        assert_eq!(sites[1].schedule.overdue_after.as_deref(), Some("36h"));
        s.check_sites().unwrap();
    }

    #[test]
    fn bad_repeated_and_sharing_sites_are_refused_by_name() {
        let bad = settings("[[sites]]\nid = \"Hall_3\"\n");
        let err = bad.check_sites().unwrap_err();
        assert!(
            err.contains("[[sites]] number 1") && err.contains("'H'"),
            "{err}"
        );
        let twice = settings("[[sites]]\nid = \"a\"\n[[sites]]\nid = \"a\"\n");
        let err = twice.check_sites().unwrap_err();
        assert!(err.contains("\"a\" is listed twice"), "{err}");
        let shared = settings(
            "[[sites]]\nid = \"a\"\ninbox = \"x\"\n[[sites]]\nid = \"b\"\ninbox = \"x\"\n",
        );
        let err = shared.check_sites().unwrap_err();
        assert!(err.contains("share the inbox x"), "{err}");
        let token = settings(
            "[[sites]]\nid = \"a\"\n[[server.tokens]]\nname = \"anna\"\nrole = \"viewer\"\ntoken_sha256 = \"00\"\nsites = [\"b\"]\n",
        );
        let err = token.check_sites().unwrap_err();
        assert!(err.contains("\"anna\"") && err.contains("\"b\""), "{err}");
    }
}
