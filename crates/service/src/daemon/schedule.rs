//! `[schedule]`: scheduled rescans and the `overdue` watch.
//!
//! A cron expression (croner: 5 fields, or 6 with seconds first; UTC) runs the
//! configured command through `sh -c` with a timeout; the command is expected
//! to trigger the scanner or fetch a scan into the inbox (it gets
//! `SCAN2TWIN_INBOX`, `SCAN2TWIN_DATA_DIR` and `SCAN2TWIN_SITE` in its
//! environment), and its
//! output is logged. Independently, when no scan arrived for `overdue_after`,
//! an `overdue` event goes through the outbox like every other event (so SSE
//! and the webhooks that want it get it), and again after each further
//! `overdue_after` of silence. Both show in `/health` ([`crate::state::ScheduleStatus`]).
//! Runs never overlap: a tick that comes while the command still runs is skipped.
//! Each site (`[[sites]]`) has its own schedule task: its command fills that
//! site's inbox, and its overdue watch counts only that site's scans.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use croner::Cron;
use time::OffsetDateTime;
use tokio::sync::watch;

use crate::schedule::Schedule;
use crate::state::{Hub, RunReport, ScheduleStatus};
use scan2twin_store::{format_time, normalise_time};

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
        watch_overdue(&hub, &site, after, shutdown).await;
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
        let report = tokio::select! {
            _ = shutdown.changed() => return,
            r = run_command(&hub, &site, &command, timeout) => r,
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

/// Emits `overdue` for `site` after each `after` without a scan of it arriving.
async fn watch_overdue(
    hub: &Arc<Hub>,
    site: &str,
    after: Duration,
    mut shutdown: watch::Receiver<bool>,
) {
    let mut events = hub.events.subscribe();
    let started = OffsetDateTime::now_utc();
    let id = site.to_string();
    let (last_scan, last_overdue) = hub
        .db(move |s| {
            let mut s = s.site(&id);
            Ok((
                s.scans()?.into_iter().map(|r| r.received_at).max(),
                s.last_event_of("overdue")?.map(|e| e.time),
            ))
        })
        .await
        .unwrap_or_default();
    let parse = |t: &str| {
        normalise_time(t).and_then(|n| {
            OffsetDateTime::parse(&n, &time::format_description::well_known::Rfc3339).ok()
        })
    };
    let mut last_arrival = last_scan.as_deref().and_then(parse).unwrap_or(started);
    // A restart does not repeat an overdue already sent for this silence.
    let mut last_emitted = last_overdue
        .as_deref()
        .and_then(parse)
        .filter(|t| *t > last_arrival);
    let status = status(hub, site);
    status.update(|v| v.last_scan_at = last_scan.clone());
    let mut tick = tokio::time::interval(
        Duration::from_millis(500)
            .min(after / 4)
            .max(Duration::from_millis(10)),
    );
    loop {
        tokio::select! {
            _ = shutdown.changed() => return,
            event = events.recv() => {
                if let Ok(e) = event {
                    if e.kind == "scan_queued" && e.site == site {
                        last_arrival = OffsetDateTime::now_utc();
                        last_emitted = None;
                        status.update(|v| { v.overdue = false; v.last_scan_at = Some(e.time.clone()); });
                    }
                }
            }
            _ = tick.tick() => {
                let since = last_emitted.unwrap_or(last_arrival).max(last_arrival);
                if OffsetDateTime::now_utc() - since >= after {
                    tracing::warn!(site, last_scan = ?status.view().last_scan_at, "no scan arrived in time: overdue");
                    hub.emit(site, "overdue", None).await;
                    last_emitted = Some(OffsetDateTime::now_utc());
                    status.update(|v| { v.overdue = true; v.overdue_events += 1; });
                }
            }
        }
    }
}
