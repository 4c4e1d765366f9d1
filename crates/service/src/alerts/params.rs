//! `[delivery]`: how the webhook sender retries, with the defaults beside each field.

use std::time::Duration;

use serde::{Deserialize, Serialize};

/// Retry schedule and limits of webhook delivery. The `n`-th failed attempt of
/// a delivery waits `min(retry_cap_secs, retry_base_secs · 2^(n-1))` before the
/// next; the `max_attempts`-th failure marks it dead (logged as an error).
/// With the defaults that is 5 s, 10 s, 20 s, … 1 h, 1 h, …: about 2.6 days of
/// trying before a notification is given up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DeliveryParams {
    /// Whole-request timeout of one POST, seconds. Default 10.
    pub timeout_secs: f64,
    /// Wait after the first failure, seconds. Default 5.
    pub retry_base_secs: f64,
    /// Longest wait between two attempts, seconds. Default 3600.
    pub retry_cap_secs: f64,
    /// Attempts before a delivery is given up. Default 72.
    pub max_attempts: u32,
    /// POSTs in flight at once over all receivers (each receiver gets one at a time). Default 4.
    pub concurrency: usize,
    /// How often the outbox is looked at without a new event, seconds. Default 1.
    pub poll_secs: f64,
}

impl Default for DeliveryParams {
    fn default() -> Self {
        DeliveryParams {
            timeout_secs: 10.0,
            retry_base_secs: 5.0,
            retry_cap_secs: 3600.0,
            max_attempts: 72,
            concurrency: 4,
            poll_secs: 1.0,
        }
    }
}

/// Why `[delivery]` values cannot work.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamsError {
    #[error("{name} = {value} must be a positive number of seconds")]
    NotPositive { name: &'static str, value: f64 },
    #[error("max_attempts and concurrency must be at least 1")]
    Zero,
}

impl DeliveryParams {
    /// Why these values cannot work, if they cannot.
    pub fn check(&self) -> Result<(), ParamsError> {
        let positive = [
            ("timeout_secs", self.timeout_secs),
            ("retry_base_secs", self.retry_base_secs),
            ("retry_cap_secs", self.retry_cap_secs),
            ("poll_secs", self.poll_secs),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0 && v < 1e9) {
                return Err(ParamsError::NotPositive { name, value: v });
            }
        }
        if self.max_attempts == 0 || self.concurrency == 0 {
            return Err(ParamsError::Zero);
        }
        Ok(())
    }

    /// The wait after the `failures`-th failed attempt (1-based).
    pub fn delay_after(&self, failures: u32) -> Duration {
        let exp = failures.saturating_sub(1).min(60) as i32;
        let secs = (self.retry_base_secs * 2f64.powi(exp)).min(self.retry_cap_secs);
        Duration::from_secs_f64(secs.max(0.0))
    }

    pub fn timeout(&self) -> Duration {
        Duration::from_secs_f64(self.timeout_secs)
    }

    pub fn poll(&self) -> Duration {
        Duration::from_secs_f64(self.poll_secs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_from_the_base_up_to_the_cap() {
        let p = DeliveryParams::default();
        let secs: Vec<f64> = (1..=12).map(|n| p.delay_after(n).as_secs_f64()).collect();
        assert_eq!(&secs[..4], &[5.0, 10.0, 20.0, 40.0]);
        assert_eq!(secs[10], 3600.0);
        assert_eq!(p.delay_after(1000).as_secs_f64(), 3600.0);
        let total: f64 = (1..p.max_attempts)
            .map(|n| p.delay_after(n).as_secs_f64())
            .sum();
        assert!(
            (2.5..2.7).contains(&(total / 86400.0)),
            "{total} s of retrying"
        );
    }

    #[test]
    fn nonsense_values_are_refused() {
        assert!(DeliveryParams::default().check().is_ok());
        let p = DeliveryParams {
            retry_base_secs: 0.0,
            ..Default::default()
        };
        assert!(p
            .check()
            .unwrap_err()
            .to_string()
            .contains("retry_base_secs"));
        let p = DeliveryParams {
            concurrency: 0,
            ..Default::default()
        };
        assert!(p.check().is_err());
    }
}
