//! The webhook sender task (what `alerts` describes, carried out): one loop per configured receiver, at most
//! `[delivery] concurrency` POSTs in flight over all of them.
//!
//! Each receiver gets its due deliveries one at a time, oldest first, so a
//! working receiver sees events in order. After a failed attempt that receiver
//! pauses for the delivery's backoff (a receiver that is down is not hammered
//! with its whole backlog), while the others carry on. Nothing here is on the
//! scan path: the worker only writes outbox rows, so a slow or dead receiver
//! never delays a scan. On shutdown no new POST starts; one in flight finishes
//! (bounded by `timeout_secs`) — cut short, it would be sent again after the
//! restart anyway.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use reqwest::header::CONTENT_TYPE;
use tokio::sync::{watch, Semaphore};
use tokio::task::JoinSet;
use tracing::Instrument;

use crate::alerts::{redacted, sign, DeliveryParams, Error, WebhookSettings};
use crate::state::Hub;
use scan2twin_store::{format_time, Delivery};

/// Deliveries read from the outbox per round and receiver.
const BATCH: usize = 32;

/// Why one POST did not count as delivered.
#[derive(Debug, thiserror::Error)]
enum SendError {
    #[error("{0}")]
    Transport(String),
    #[error("the receiver answered {0}")]
    Status(reqwest::StatusCode),
}

/// Drains the outbox until `shutdown` turns true.
pub async fn run(hub: Arc<Hub>, shutdown: watch::Receiver<bool>) {
    if hub.settings.webhooks.is_empty() {
        return;
    }
    let params = hub.settings.delivery.clone();
    let client = match client(&params) {
        Ok(c) => c,
        Err(e) => {
            tracing::error!(error = %e, "webhooks are not sent");
            return;
        }
    };
    let slots = Arc::new(Semaphore::new(params.concurrency));
    let mut loops = JoinSet::new();
    for hook in hub.settings.webhooks.clone() {
        let span = tracing::info_span!("webhook", url = %redacted(&hook.url));
        let receiver = Receiver {
            hub: hub.clone(),
            client: client.clone(),
            hook,
            slots: slots.clone(),
        };
        loops.spawn(receiver.run(shutdown.clone()).instrument(span));
    }
    while let Some(done) = loops.join_next().await {
        if let Err(e) = done {
            tracing::error!(error = %e, "a webhook sender panicked");
        }
    }
    tracing::info!("webhook sender stopped");
}

fn client(params: &DeliveryParams) -> Result<reqwest::Client, Error> {
    reqwest::Client::builder()
        .timeout(params.timeout())
        .connect_timeout(params.timeout())
        .redirect(reqwest::redirect::Policy::none())
        .user_agent(concat!("scan2twin/", env!("CARGO_PKG_VERSION")))
        .build()
        .map_err(|e| Error::Client(e.to_string()))
}

/// One configured receiver and what it needs to be served.
struct Receiver {
    hub: Arc<Hub>,
    client: reqwest::Client,
    hook: WebhookSettings,
    slots: Arc<Semaphore>,
}

impl Receiver {
    async fn run(self, mut shutdown: watch::Receiver<bool>) {
        // Every committed event wakes the loop; the poll catches retries coming due.
        let mut wake = self.hub.events.subscribe();
        let poll = self.hub.settings.delivery.poll();
        loop {
            if *shutdown.borrow() {
                break;
            }
            let pause = self.drain(&shutdown).await;
            tokio::select! {
                _ = shutdown.changed() => break,
                _ = tokio::time::sleep(pause.unwrap_or(poll)) => {}
                _ = wake.recv(), if pause.is_none() => {}
            }
        }
    }

    /// Sends what is due; `Some(pause)` after a failure.
    async fn drain(&self, shutdown: &watch::Receiver<bool>) -> Option<Duration> {
        loop {
            let url = self.hook.url.clone();
            let due = match self
                .hub
                .db(move |s| s.due_deliveries_for(&url, BATCH))
                .await
            {
                Ok(d) => d,
                Err(e) => {
                    tracing::error!(error = %e, "cannot read the outbox");
                    return Some(self.hub.settings.delivery.poll());
                }
            };
            let full = due.len() == BATCH;
            for delivery in due {
                if *shutdown.borrow() {
                    return None;
                }
                if let Some(pause) = self.deliver(delivery).await {
                    return Some(pause);
                }
            }
            if !full {
                return None;
            }
        }
    }

    /// One attempt; `Some(backoff)` when it failed.
    async fn deliver(&self, delivery: Delivery) -> Option<Duration> {
        let span = tracing::info_span!("delivery", event = %delivery.event.id, attempt = delivery.attempts + 1);
        async move {
            let sent = match self.slots.acquire().await {
                Ok(_permit) => self.post(&delivery).await,
                Err(_) => Err(SendError::Transport("the sender is closing".into())),
            };
            let (seq, url) = (delivery.event.seq, self.hook.url.clone());
            match sent {
                Ok(()) => {
                    self.hub
                        .metrics
                        .webhook_deliveries
                        .fetch_add(1, Ordering::Relaxed);
                    tracing::info!("delivered");
                    if let Err(e) = self.hub.db(move |s| s.mark_delivered(seq, &url)).await {
                        // It stays pending and is sent again: at least once.
                        tracing::error!(error = %e, "could not mark a delivery done");
                    }
                    None
                }
                Err(why) => Some(self.failed(&delivery, why).await),
            }
        }
        .instrument(span)
        .await
    }

    async fn post(&self, delivery: &Delivery) -> Result<(), SendError> {
        let body = delivery.event.body.clone();
        let mut request = self
            .client
            .post(&self.hook.url)
            .header(CONTENT_TYPE, "application/json")
            .header("X-Scan2twin-Event", &delivery.event.id);
        if let Some(secret) = &self.hook.secret {
            request = request.header(
                "X-Scan2twin-Signature",
                sign::signature(secret, body.as_bytes()),
            );
        }
        let response = request
            .body(body)
            .send()
            .await
            .map_err(|e| SendError::Transport(e.without_url().to_string()))?;
        let status = response.status();
        // Read (and drop) the answer so the connection can be reused.
        let _ = response.bytes().await;
        if status.is_success() {
            Ok(())
        } else {
            Err(SendError::Status(status))
        }
    }

    /// Records a failed attempt: the next one after the backoff, or dead.
    async fn failed(&self, delivery: &Delivery, why: SendError) -> Duration {
        let params = &self.hub.settings.delivery;
        self.hub
            .metrics
            .webhook_failures
            .fetch_add(1, Ordering::Relaxed);
        let failures = u32::try_from(delivery.attempts + 1).unwrap_or(u32::MAX);
        let delay = params.delay_after(failures);
        let next = if failures >= params.max_attempts {
            tracing::error!(error = %why, failures, "webhook delivery given up: the receiver never took it");
            None
        } else {
            tracing::warn!(error = %why, retry_in_secs = delay.as_secs_f64(), "webhook delivery failed; will retry");
            let at = time::OffsetDateTime::now_utc() + delay;
            Some(format_time(at))
        };
        let (seq, url, error) = (delivery.event.seq, self.hook.url.clone(), why.to_string());
        if let Err(e) = self
            .hub
            .db(move |s| s.mark_failed_attempt(seq, &url, &error, next.as_deref()))
            .await
        {
            tracing::error!(error = %e, "could not record a failed delivery");
        }
        delay
    }
}
