//! `[schedule]`: scheduled rescans and the `overdue` watch.
//!
//! A cron expression (croner: 5 fields, or 6 with seconds first; UTC) runs the
//! configured command through `sh -c` with a timeout; the command is expected
//! to trigger the scanner or fetch a scan into the inbox (it gets
//! `SCAN2TWIN_INBOX` and `SCAN2TWIN_DATA_DIR` in its environment), and its
//! output is logged. Independently, when no scan arrived for `overdue_after`,
//! an `overdue` event goes through the outbox like every other event (so SSE
//! and the webhooks that want it get it), and again after each further
//! `overdue_after` of silence. Both show in `/health` ([`ScheduleStatus`]).
//! Runs never overlap: a tick that comes while the command still runs is skipped.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use croner::parser::{CronParser, Seconds};
use croner::Cron;
use serde::{Deserialize, Serialize};
use time::OffsetDateTime;
use tokio::sync::watch;

use super::hub::Hub;
use crate::store::{format_time, normalise_time};

/// The `[schedule]` table; every key optional.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScheduleSettings {
    /// When to run `command`, e.g. `"0 2 * * *"` (02:00 UTC daily) or
    /// `"*/10 * * * * *"` (every 10 s). Default none.
    pub cron: Option<String>,
    /// Shell command run at each `cron` tick (`sh -c`). Default none.
    pub command: Option<String>,
    /// A run still going after this long is killed, seconds. Default 600.
    pub command_timeout_secs: f64,
    /// Emit `overdue` when no scan arrived for this long: numbers with a unit
    /// `s`, `m`, `h` or `d`, e.g. `"36h"`, `"1h30m"`, `"90s"`. Default none (off).
    pub overdue_after: Option<String>,
}

impl Default for ScheduleSettings {
    fn default() -> Self {
        ScheduleSettings {
            cron: None,
            command: None,
            command_timeout_secs: 600.0,
            overdue_after: None,
        }
    }
}

/// Why `[schedule]` cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ScheduleError {
    #[error("[schedule] cron = {pattern:?}: {detail}")]
    Cron { pattern: String, detail: String },
    #[error("[schedule] overdue_after = {0:?}: expected numbers with units s, m, h or d, e.g. \"36h\" or \"1h30m\"")]
    Duration(String),
    #[error("[schedule] {0}")]
    Incomplete(&'static str),
}

/// The checked schedule.
#[derive(Debug, Clone)]
pub struct Schedule {
    pub cron: Option<(Cron, String)>,
    pub command_timeout: Duration,
    pub overdue_after: Option<(Duration, String)>,
}

impl Schedule {
    /// `None` when nothing is scheduled.
    pub fn from_settings(s: &ScheduleSettings) -> Result<Option<Schedule>, ScheduleError> {
        let cron = match (&s.cron, &s.command) {
            (Some(pattern), Some(command)) => {
                let cron = CronParser::builder()
                    .seconds(Seconds::Optional)
                    .build()
                    .parse(pattern)
                    .map_err(|e| ScheduleError::Cron {
                        pattern: pattern.clone(),
                        detail: e.to_string(),
                    })?;
                Some((cron, command.clone()))
            }
            (None, None) => None,
            (Some(_), None) => {
                return Err(ScheduleError::Incomplete("cron is set but command is not"))
            }
            (None, Some(_)) => {
                return Err(ScheduleError::Incomplete("command is set but cron is not"))
            }
        };
        if !(s.command_timeout_secs.is_finite() && s.command_timeout_secs > 0.0) {
            return Err(ScheduleError::Incomplete(
                "command_timeout_secs must be a positive number",
            ));
        }
        let overdue_after = match &s.overdue_after {
            Some(text) => Some((
                parse_duration(text).ok_or_else(|| ScheduleError::Duration(text.clone()))?,
                text.clone(),
            )),
            None => None,
        };
        if cron.is_none() && overdue_after.is_none() {
            return Ok(None);
        }
        Ok(Some(Schedule {
            cron,
            command_timeout: Duration::from_secs_f64(s.command_timeout_secs),
            overdue_after,
        }))
    }
}

/// `"36h"`, `"1h30m"`, `"90s"`, `"1.5d"`: one or more number-unit pairs.
pub fn parse_duration(text: &str) -> Option<Duration> {
    let mut total = 0.0f64;
    let mut rest = text.trim();
    if rest.is_empty() {
        return None;
    }
    while !rest.is_empty() {
        let split = rest.find(|c: char| !(c.is_ascii_digit() || c == '.'))?;
        let (number, tail) = rest.split_at(split);
        let value: f64 = number.parse().ok()?;
        let unit_len = tail
            .find(|c: char| !c.is_ascii_alphabetic())
            .unwrap_or(tail.len());
        let (unit, tail) = tail.split_at(unit_len);
        let scale = match unit {
            "s" => 1.0,
            "m" => 60.0,
            "h" => 3600.0,
            "d" => 86400.0,
            _ => return None,
        };
        total += value * scale;
        rest = tail.trim_start();
    }
    (total > 0.0 && total.is_finite()).then(|| Duration::from_secs_f64(total))
}

/// One finished run of the command, for `/health`.
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    pub started: String,
    /// `ok`, `failed` (non-zero exit or could not start) or `timeout`.
    pub status: &'static str,
    pub exit_code: Option<i32>,
    pub duration_secs: f64,
}

/// What `/health` shows of the schedule.
#[derive(Debug, Clone, Default, Serialize)]
pub struct StatusView {
    pub enabled: bool,
    pub cron: Option<String>,
    pub next_run: Option<String>,
    pub runs: u64,
    pub last_run: Option<RunReport>,
    pub overdue_after: Option<String>,
    pub last_scan_at: Option<String>,
    pub overdue: bool,
    pub overdue_events: u64,
}

/// Shared between the schedule tasks and the API.
#[derive(Debug, Default)]
pub struct ScheduleStatus(Mutex<StatusView>);

impl ScheduleStatus {
    pub fn view(&self) -> StatusView {
        self.0.lock().map(|v| v.clone()).unwrap_or_default()
    }

    fn update(&self, f: impl FnOnce(&mut StatusView)) {
        if let Ok(mut v) = self.0.lock() {
            f(&mut v);
        }
    }
}

/// Runs the schedule until `shutdown` turns true.
pub async fn run(hub: Arc<Hub>, schedule: Schedule, shutdown: watch::Receiver<bool>) {
    hub.schedule.update(|v| {
        v.enabled = true;
        v.cron = schedule.cron.as_ref().map(|(c, _)| c.pattern.to_string());
        v.overdue_after = schedule.overdue_after.as_ref().map(|(_, t)| t.clone());
    });
    let cron_task = schedule.cron.clone().map(|(cron, command)| {
        tokio::spawn(run_cron(
            hub.clone(),
            cron,
            command,
            schedule.command_timeout,
            shutdown.clone(),
        ))
    });
    if let Some((after, _)) = schedule.overdue_after {
        watch_overdue(&hub, after, shutdown).await;
    }
    if let Some(task) = cron_task {
        if let Err(e) = task.await {
            tracing::error!(error = %e, "the scheduler panicked");
        }
    }
}

async fn run_cron(
    hub: Arc<Hub>,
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
        hub.schedule.update(|v| {
            v.next_run = Some(next.to_rfc3339_opts(chrono::SecondsFormat::Millis, true))
        });
        let wait = (next - now).to_std().unwrap_or(Duration::ZERO);
        tokio::select! {
            _ = shutdown.changed() => return,
            _ = tokio::time::sleep(wait) => {}
        }
        let report = tokio::select! {
            _ = shutdown.changed() => return,
            r = run_command(&hub, &command, timeout) => r,
        };
        hub.schedule.update(|v| {
            v.runs += 1;
            v.last_run = Some(report);
        });
    }
}

/// One run of the command; its output is logged, a timeout kills its process group.
#[tracing::instrument(name = "scheduled_rescan", skip_all)]
async fn run_command(hub: &Hub, command: &str, timeout: Duration) -> RunReport {
    let started = OffsetDateTime::now_utc();
    let clock = std::time::Instant::now();
    let mut cmd = tokio::process::Command::new("sh");
    cmd.arg("-c")
        .arg(command)
        .env("SCAN2TWIN_INBOX", absolute(&hub.dirs.inbox))
        .env("SCAN2TWIN_DATA_DIR", absolute(&hub.dirs.data))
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

/// Emits `overdue` after each `after` without a scan arriving.
async fn watch_overdue(hub: &Arc<Hub>, after: Duration, mut shutdown: watch::Receiver<bool>) {
    let mut events = hub.events.subscribe();
    let started = OffsetDateTime::now_utc();
    let (last_scan, last_overdue) = hub
        .db(|s| {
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
    hub.schedule.update(|v| v.last_scan_at = last_scan.clone());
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
                    if e.kind == "scan_queued" {
                        last_arrival = OffsetDateTime::now_utc();
                        last_emitted = None;
                        hub.schedule.update(|v| { v.overdue = false; v.last_scan_at = Some(e.time.clone()); });
                    }
                }
            }
            _ = tick.tick() => {
                let since = last_emitted.unwrap_or(last_arrival).max(last_arrival);
                if OffsetDateTime::now_utc() - since >= after {
                    tracing::warn!(last_scan = ?last_scan_text(hub), "no scan arrived in time: overdue");
                    hub.emit("overdue", None).await;
                    last_emitted = Some(OffsetDateTime::now_utc());
                    hub.schedule.update(|v| { v.overdue = true; v.overdue_events += 1; });
                }
            }
        }
    }
}

fn last_scan_text(hub: &Hub) -> Option<String> {
    hub.schedule.view().last_scan_at
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_take_units_and_sums() {
        assert_eq!(parse_duration("36h"), Some(Duration::from_secs(36 * 3600)));
        assert_eq!(parse_duration("1h30m"), Some(Duration::from_secs(5400)));
        assert_eq!(parse_duration("1h 30m"), Some(Duration::from_secs(5400)));
        assert_eq!(parse_duration("1.5d"), Some(Duration::from_secs(129600)));
        assert_eq!(parse_duration("3s"), Some(Duration::from_secs(3)));
        for bad in ["", "36", "h", "3x", "0s", "-1h", "1h30"] {
            assert_eq!(parse_duration(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn settings_are_checked_whole() {
        let none = Schedule::from_settings(&ScheduleSettings::default()).unwrap();
        assert!(none.is_none());
        let s = ScheduleSettings {
            cron: Some("*/5 * * * * *".into()),
            command: Some("true".into()),
            ..Default::default()
        };
        assert!(Schedule::from_settings(&s).unwrap().unwrap().cron.is_some());
        let bad = ScheduleSettings {
            cron: Some("every day".into()),
            command: Some("true".into()),
            ..Default::default()
        };
        assert!(Schedule::from_settings(&bad)
            .unwrap_err()
            .to_string()
            .contains("every day"));
        let half = ScheduleSettings {
            cron: Some("0 2 * * *".into()),
            ..Default::default()
        };
        assert!(Schedule::from_settings(&half).is_err());
        let overdue = ScheduleSettings {
            overdue_after: Some("36h".into()),
            ..Default::default()
        };
        let s = Schedule::from_settings(&overdue).unwrap().unwrap();
        assert_eq!(s.overdue_after.map(|(d, _)| d.as_secs()), Some(36 * 3600));
        let wrong = ScheduleSettings {
            overdue_after: Some("36 hours".into()),
            ..Default::default()
        };
        assert!(Schedule::from_settings(&wrong).is_err());
    }
}
