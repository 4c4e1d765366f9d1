//! Where the daemon is in its start-up, for `/readyz` and the upload gate.
//!
//! The listener binds first and answers at once; meanwhile the daemon finishes
//! what the last stop interrupted (`recovering`), builds the model bank
//! (`warming`), then starts its tasks (`running`). The phases only move
//! forward; `/readyz` reports the phase as its `startup` check, and an upload
//! arriving while the daemon recovers waits for it (`api::gate`).

use std::time::Duration;

use tokio::sync::watch;

/// A start-up phase, in the order the daemon goes through them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Phase {
    /// Scans a crash left half-received or half-processed are being put right.
    Recovering,
    /// The model bank is being built from the library.
    Warming,
    /// The inbox, the worker and the other tasks run.
    Running,
}

impl Phase {
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::Recovering => "recovering",
            Phase::Warming => "warming",
            Phase::Running => "running",
        }
    }

    /// For people: what the daemon is doing in this phase.
    pub fn describe(self) -> &'static str {
        match self {
            Phase::Recovering => {
                "recovering: finishing the scans the last stop interrupted (uploads wait)"
            }
            Phase::Warming => "warming: building the model bank; scans wait until it is ready",
            Phase::Running => "running",
        }
    }
}

/// The daemon's phase, shared by the start-up and the API; a task can wait
/// for a phase ([`Readiness::wait_for`]).
#[derive(Debug)]
pub struct Readiness {
    phase: watch::Sender<Phase>,
}

impl Default for Readiness {
    fn default() -> Self {
        Readiness {
            phase: watch::Sender::new(Phase::Recovering),
        }
    }
}

impl Readiness {
    pub fn phase(&self) -> Phase {
        *self.phase.borrow()
    }

    /// Moves to `phase` (never back to an earlier one).
    pub fn enter(&self, phase: Phase) {
        self.phase.send_if_modified(|now| {
            let later = phase > *now;
            if later {
                *now = phase;
            }
            later
        });
        tracing::debug!(phase = phase.as_str(), "start-up phase");
    }

    /// Waits until the daemon reached `phase`, at most `limit`; whether it did.
    pub async fn wait_for(&self, phase: Phase, limit: Duration) -> bool {
        let mut rx = self.phase.subscribe();
        let reached = tokio::time::timeout(limit, rx.wait_for(|now| *now >= phase))
            .await
            .is_ok_and(|r| r.is_ok());
        reached
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_only_move_forward() {
        let r = Readiness::default();
        assert_eq!(r.phase(), Phase::Recovering);
        r.enter(Phase::Warming);
        assert_eq!(r.phase(), Phase::Warming);
        r.enter(Phase::Recovering);
        assert_eq!(r.phase(), Phase::Warming);
        r.enter(Phase::Running);
        assert_eq!(r.phase(), Phase::Running);
    }

    #[tokio::test]
    async fn a_waiter_wakes_when_the_phase_is_reached() {
        let r = std::sync::Arc::new(Readiness::default());
        let short = Duration::from_millis(20);
        assert!(!r.wait_for(Phase::Warming, short).await, "still recovering");
        let waiter = {
            let r = r.clone();
            tokio::spawn(async move { r.wait_for(Phase::Warming, Duration::from_secs(10)).await })
        };
        r.enter(Phase::Running);
        assert!(waiter.await.unwrap(), "a later phase counts too");
        assert!(r.wait_for(Phase::Warming, short).await);
    }
}
