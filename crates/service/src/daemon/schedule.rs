//! `[schedule]`: scheduled rescans and the `overdue` watch.
//!
//! A cron expression (croner: 5 fields, or 6 with seconds first; UTC) runs the
//! configured command through `sh -c` with a timeout; the command is expected
//! to trigger the scanner or fetch a scan into the inbox (it gets
//! `SCAN2TWIN_INBOX`, `SCAN2TWIN_DATA_DIR` and `SCAN2TWIN_SITE` in its
//! environment), and its
//! output is logged. Independently, the overdue watch ([`super::overdue`])
//! says when no scan arrived for `overdue_after`. Both show in `/health`
//! ([`crate::state::ScheduleStatus`]).
//! Runs never overlap: a tick that comes while the command still runs is skipped.
//! Each site (`[[sites]]`) has its own schedule task: its command fills that
//! site's inbox, and its overdue watch counts only that site's scans.
//!
//! Several daemons on one store run each scheduled command once: a run is
//! made under the site's `schedule` job lease ([`super::leader::run_alone`]),
//! so the daemon whose timer fires first runs it and the others skip that
//! occurrence (their `/health` counts only their own runs).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use croner::Cron;
use time::OffsetDateTime;
use tokio::sync::watch;

use crate::schedule::Schedule;
use crate::state::{Hub, RunReport, ScheduleStatus};
use scan2twin_store::format_time;

/// The status `/health` shows of `site`'s schedule.
fn status<'h>(hub: &'h Hub, site: &str) -> &'h ScheduleStatus {
    &hub.sites
        .get(site)
        .unwrap_or_else(|| hub.sites.default_site())
        .schedule
}

/// Runs `site`'s schedule until `shutdown` turns true.
pub async fn run(hub: Arc<Hub>, site: String, schedule: Schedule, shutdown: watch::Receiver<bool>) {
    status(&hub, &site).update(|v| {
        v.enabled = true;
        v.cron = schedule.cron.as_ref().map(|(c, _)| c.pattern.to_string());
        v.overdue_after = schedule.overdue_after.as_ref().map(|(_, t)| t.clone());
    });
    let cron_task = schedule.cron.clone().map(|(cron, command)| {
        tokio::spawn(run_cron(
            hub.clone(),
            site.clone(),
            cron,
            command,
            schedule.command_timeout,
            shutdown.clone(),
        ))
    });
    if let Some((after, _)) = schedule.overdue_after {
        super::overdue::watch(&hub, &site, after, status(&hub, &site), shutdown).await;
    }
    if let Some(task) = cron_task {
        if let Err(e) = task.await {
            tracing::error!(error = %e, "the scheduler panicked");
        }
    }
}

async fn run_cron(
    hub: Arc<Hub>,
    site: String,
    cron: Cron,
    command: String,
    timeout: Duration,
    mut shutdown: watch::Receiver<bool>,
) {
    loop {
        let now = chrono::Utc::now();
        let next = match cron.find_next_occurrence(&now, false) {
            Ok(t) => t,
            Err(e) => {
                tracing::error!(error = %e, "the cron pattern has no next run; the schedule stops");
                return;
            }
        };
        status(&hub, &site).update(|v| {
            v.next_run = Some(next.to_rfc3339_opts(chrono::SecondsFormat::Millis, true))
        });
        let wait = (next - now).to_std().unwrap_or(Duration::ZERO);
        tokio::select! {
            _ = shutdown.changed() => return,
            _ = tokio::time::sleep(wait) => {}
        }
        let run = super::leader::run_alone(
            &hub,
            "schedule",
            &site,
            run_command(&hub, &site, &command, timeout),
        );
        let report = tokio::select! {
            _ = shutdown.changed() => return,
            r = run => r,
        };
        let Some(report) = report else {
            continue; // another daemon runs this occurrence
        };
        status(&hub, &site).update(|v| {
            v.runs += 1;
            v.last_run = Some(report);
        });
    }
}

/// One run of the command; its output is logged, a timeout kills its process group.
#[tracing::instrument(name = "scheduled_rescan", skip(hub, command, timeout))]
async fn run_command(hub: &Hub, site: &str, command: &str, timeout: Duration) -> RunReport {
    let inbox = hub
        .sites
        .get(site)
        .map_or_else(|| hub.dirs.inbox.clone(), |s| s.site.inbox.clone());
    let started = OffsetDateTime::now_utc();
    let clock = std::time::Instant::now();
    let mut cmd = tokio::process::Command::new("sh");
    cmd.arg("-c")
        .arg(command)
        .env("SCAN2TWIN_INBOX", absolute(&inbox))
        .env("SCAN2TWIN_DATA_DIR", absolute(&hub.dirs.data))
        .env("SCAN2TWIN_SITE", site)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .kill_on_drop(true);
    #[cfg(unix)]
    cmd.process_group(0);
    let report = |status, exit_code| RunReport {
        started: format_time(started),
        status,
        exit_code,
        duration_secs: clock.elapsed().as_secs_f64(),
    };
    let child = match cmd.spawn() {
        Ok(c) => c,
        Err(e) => {
            tracing::error!(error = %e, "the scheduled command could not start");
            return report("failed", None);
        }
    };
    let pid = child.id();
    match tokio::time::timeout(timeout, child.wait_with_output()).await {
        Ok(Ok(out)) => {
            let (stdout, stderr) = (tail(&out.stdout), tail(&out.stderr));
            let code = out.status.code();
            if out.status.success() {
                tracing::info!(exit_code = ?code, %stdout, %stderr, "scheduled command finished");
                report("ok", code)
            } else {
                tracing::warn!(exit_code = ?code, %stdout, %stderr, "scheduled command failed");
                report("failed", code)
            }
        }
        Ok(Err(e)) => {
            tracing::error!(error = %e, "waiting for the scheduled command failed");
            report("failed", None)
        }
        Err(_) => {
            kill_group(pid);
            tracing::warn!(
                timeout_secs = timeout.as_secs_f64(),
                "scheduled command timed out and was killed"
            );
            report("timeout", None)
        }
    }
}

fn absolute(p: &std::path::Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

/// The last 2 KiB of a command's output, for the log.
fn tail(bytes: &[u8]) -> String {
    let text = String::from_utf8_lossy(bytes);
    let text = text.trim();
    let start = text.len().saturating_sub(2048);
    let start = (start..text.len())
        .find(|i| text.is_char_boundary(*i))
        .unwrap_or(text.len());
    text[start..].to_string()
}

/// Kills what the shell started too (`sh -c` runs in its own process group).
fn kill_group(pid: Option<u32>) {
    #[cfg(unix)]
    if let Some(pid) = pid {
        let _ = std::process::Command::new("kill")
            .args(["-s", "KILL", "--", &format!("-{pid}")])
            .status();
    }
}
