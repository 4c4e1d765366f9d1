//! What `[schedule]` says: the settings and the checked plan (a cron pattern
//! with its command, the overdue watch). The tasks that carry it out are in
//! `daemon::schedule`; what they report for `/health` is in `state`.

use std::time::Duration;

use croner::parser::{CronParser, Seconds};
use croner::Cron;
use serde::{Deserialize, Serialize};

/// The `[schedule]` table; every key optional.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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

/// `"36h"`, `"1h30m"`, `"1h 30m"`, `"90s"`, `"1.5d"`: one or more number-unit
/// pairs, as `humantime` reads them (which also takes `"2days"`, `"1week"`, …);
/// a zero length is refused.
pub fn parse_duration(text: &str) -> Option<Duration> {
    let text = text.trim();
    // A number is written against its unit, as it always was here: "36 hours"
    // stays an error (humantime alone would take it).
    let mut after_digit_space = false;
    let mut last_digit = false;
    for c in text.chars() {
        if c.is_alphabetic() && after_digit_space {
            return None;
        }
        after_digit_space = c.is_whitespace() && (last_digit || after_digit_space);
        last_digit = c.is_ascii_digit();
    }
    humantime::parse_duration(text)
        .ok()
        .filter(|d| !d.is_zero())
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
