//! What `/health` shows of the schedule: written by the schedule tasks
//! (`daemon::schedule`), read by the API.

use std::sync::Mutex;

use serde::Serialize;

/// One finished run of the command, for `/health`.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct RunReport {
    pub started: String,
    /// `ok`, `failed` (non-zero exit or could not start) or `timeout`.
    pub status: &'static str,
    pub exit_code: Option<i32>,
    pub duration_secs: f64,
}

/// What `/health` shows of the schedule.
#[derive(Debug, Clone, Default, Serialize, utoipa::ToSchema)]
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

    pub(crate) fn update(&self, f: impl FnOnce(&mut StatusView)) {
        if let Ok(mut v) = self.0.lock() {
            f(&mut v);
        }
    }
}
