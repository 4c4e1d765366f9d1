//! Job leases: what only one daemon of a fleet may run — a site's scheduled
//! command, retention — is claimed by name and site (`job_leases`, one row
//! per job and site) with a lease its holder renews while it runs.
//!
//! [`Store::claim_job`] takes the job when no one holds it, when its lease has
//! ended, or when `worker` holds it already (then it is a renewal): one
//! writing transaction, so of several daemons claiming at the same moment
//! exactly one gets it. The holder leaves the lease to run out after the job
//! (a daemon whose timer fired a moment later still finds it held, so a
//! scheduled run is not repeated) or ends it ([`Store::release_job`]). With
//! one daemon on SQLite the claim always succeeds: nothing changes there.

use super::lease::expiry;
use super::sql::args;
use super::{now_rfc3339, Result, Store};

/// A job held by a worker, as [`Store::job_leases`] lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JobLease {
    /// The job's name (`schedule`, `retention /srv/…/var`).
    pub job: String,
    pub site: String,
    pub worker: String,
    /// When it ends unless renewed (RFC 3339, UTC).
    pub until: String,
}

impl Store {
    /// Whether `worker` now holds job `job` of `site` for `lease_secs`: true
    /// when the job was free, its lease ended, or `worker` held it already
    /// (renewed); false while another worker holds it under a live lease.
    pub fn claim_job(
        &mut self,
        job: &str,
        site: &str,
        worker: &str,
        lease_secs: f64,
    ) -> Result<bool> {
        self.write(|c| {
            let now = now_rfc3339();
            let held = c.query_opt(
                "SELECT worker, lease_until FROM job_leases WHERE job = ?1 AND site = ?2",
                args![job, site],
            )?;
            if let Some(row) = held {
                let (holder, until) = (row.text(0)?, row.text(1)?);
                if holder != worker && until > now {
                    return Ok(false);
                }
                if holder != worker {
                    tracing::info!(job, site, expired = %holder, worker, "a job's lease ended: another worker takes the job");
                }
            }
            c.execute(
                "INSERT INTO job_leases (job, site, worker, lease_until) VALUES (?1, ?2, ?3, ?4) \
                 ON CONFLICT (job, site) DO UPDATE SET worker = excluded.worker, lease_until = excluded.lease_until",
                args![job, site, worker, expiry(lease_secs)],
            )?;
            Ok(true)
        })
    }

    /// Ends `worker`'s lease on job `job` of `site`; false when it did not hold it.
    pub fn release_job(&mut self, job: &str, site: &str, worker: &str) -> Result<bool> {
        let n = self.with_conn(|c| {
            Ok(c.execute(
                "DELETE FROM job_leases WHERE job = ?1 AND site = ?2 AND worker = ?3",
                args![job, site, worker],
            )?)
        })?;
        Ok(n == 1)
    }

    /// Every job held by a worker (live or expired), by job and site.
    pub fn job_leases(&mut self) -> Result<Vec<JobLease>> {
        let rows = self.with_conn(|c| {
            Ok(c.query(
                "SELECT job, site, worker, lease_until FROM job_leases ORDER BY job, site",
                &[],
            )?)
        })?;
        rows.iter()
            .map(|r| {
                Ok(JobLease {
                    job: r.text(0)?,
                    site: r.text(1)?,
                    worker: r.text(2)?,
                    until: r.text(3)?,
                })
            })
            .collect()
    }
}
