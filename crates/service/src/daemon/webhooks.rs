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
//!
//! Daemons sharing a store share the outbox: a loop takes its receiver's due
//! deliveries under a lease on the receiver (the store's `deliveries.rs`,
//! `[worker] lease_secs`), so one daemon at a time sends to a receiver — in
//! order, never one delivery twice in parallel — and the pause after a
//! failure holds for all of them. The lease is renewed by every mark and,
//! before a POST, when `renew_every_secs` passed since; a loop that finds it
//! lost stops its batch (the new holder sends what is left), and one whose
//! daemon died is taken over once the lease ended, its unmarked delivery
//! sent again (at least once). A POST starts with at least `lease_secs -
//! renew_every_secs` of its lease left, so keep `[delivery] timeout_secs`
//! below that and a POST never outlives the lease it was started under.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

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
    let worker = &hub.settings.worker;
    if params.timeout_secs + worker.renew_every_secs >= worker.lease_secs {
        tracing::warn!(
            timeout_secs = params.timeout_secs,
            renew_every_secs = worker.renew_every_secs,
            lease_secs = worker.lease_secs,
            "[delivery] timeout_secs plus [worker] renew_every_secs is not below [worker] lease_secs: with several daemons on one store, a slow POST may outlive its receiver's lease and be sent twice at once"
        );
    }
    let slots = Arc::new(Semaphore::new(params.concurrency));
    let sender = super::leader::holder(&hub, "webhooks");
    let mut loops = JoinSet::new();
    for hook in hub.settings.webhooks.clone() {
        let span = tracing::info_span!("webhook", url = %redacted(&hook.url));
        let receiver = Receiver {
            hub: hub.clone(),
            client: client.clone(),
            hook,
            slots: slots.clone(),
            sender: sender.clone(),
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
    /// This daemon's name in the receiver's lease (`NAME:webhooks`).
    sender: String,
}

/// How one attempt ended for the loop.
enum Attempt {
    /// Marked delivered (or the mark failed: it stays pending, sent again).
    Sent,
    /// Failed: the receiver pauses this long.
    Failed(Duration),
    /// Another daemon holds the receiver now: this batch stops here.
    LeaseLost,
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
        // Stopping: another daemon may take the receiver at once.
        let (url, me) = (self.hook.url.clone(), self.sender.clone());
        if let Err(e) = self.hub.db(move |s| s.release_receiver(&url, &me)).await {
            tracing::warn!(error = %e, "could not end the receiver's lease; it runs out");
        }
    }

    /// Sends what is due while this daemon holds the receiver; `Some(pause)`
    /// after a failure. Returns at once when another daemon holds it.
    async fn drain(&self, shutdown: &watch::Receiver<bool>) -> Option<Duration> {
        let poll = self.hub.settings.delivery.poll();
        loop {
            let (url, me) = (self.hook.url.clone(), self.sender.clone());
            let lease_secs = self.hub.settings.worker.lease_secs;
            let claimed = self
                .hub
                .db(move |s| s.claim_deliveries(&url, &me, lease_secs, BATCH))
                .await;
            let batch = match claimed {
                Ok(Some(batch)) if !batch.is_empty() => batch,
                Ok(_) => return None, // nothing due, or another daemon sends it
                Err(e) => {
                    tracing::error!(error = %e, "cannot read the outbox");
                    return Some(poll);
                }
            };
            let mut renewed = Instant::now();
            for delivery in batch {
                if *shutdown.borrow() {
                    return None;
                }
                match self.deliver(delivery, &mut renewed).await {
                    Attempt::Sent => {}
                    Attempt::Failed(pause) => return Some(pause),
                    Attempt::LeaseLost => return None,
                }
            }
        }
    }

    /// One attempt under the receiver's lease (renewed first when
    /// `renew_every_secs` passed since `renewed`).
    async fn deliver(&self, delivery: Delivery, renewed: &mut Instant) -> Attempt {
        let span = tracing::info_span!("delivery", event = %delivery.event.id, attempt = delivery.attempts + 1);
        async move {
            let sent = match self.slots.acquire().await {
                Ok(_permit) => {
                    if !self.renew_if_due(renewed).await {
                        return Attempt::LeaseLost;
                    }
                    self.post(&delivery).await
                }
                Err(_) => Err(SendError::Transport("the sender is closing".into())),
            };
            match sent {
                Ok(()) => self.delivered(&delivery, renewed).await,
                Err(why) => self.failed(&delivery, why).await,
            }
        }
        .instrument(span)
        .await
    }

    /// Renews the receiver's lease when `renew_every_secs` passed since
    /// `renewed`; false when another daemon holds it now.
    async fn renew_if_due(&self, renewed: &mut Instant) -> bool {
        let worker = &self.hub.settings.worker;
        if renewed.elapsed().as_secs_f64() < worker.renew_every_secs {
            return true;
        }
        let (url, me, lease_secs) = (
            self.hook.url.clone(),
            self.sender.clone(),
            worker.lease_secs,
        );
        match self
            .hub
            .db(move |s| s.renew_receiver(&url, &me, lease_secs))
            .await
        {
            Ok(true) => {
                *renewed = Instant::now();
                true
            }
            Ok(false) => {
                tracing::warn!(sender = %self.sender, "the receiver's lease was lost (it ran out and another daemon took the receiver): it sends the rest");
                false
            }
            // The lease still stands until it runs out; the mark renews it.
            Err(e) => {
                tracing::warn!(error = %e, "could not renew the receiver's lease");
                true
            }
        }
    }

    /// Records a delivery the receiver took.
    async fn delivered(&self, delivery: &Delivery, renewed: &mut Instant) -> Attempt {
        self.hub
            .metrics
            .webhook_deliveries
            .fetch_add(1, Ordering::Relaxed);
        tracing::info!("delivered");
        let (seq, url, me) = (
            delivery.event.seq,
            self.hook.url.clone(),
            self.sender.clone(),
        );
        let lease_secs = self.hub.settings.worker.lease_secs;
        match self
            .hub
            .db(move |s| s.mark_delivered_leased(seq, &url, &me, lease_secs))
            .await
        {
            Ok(true) => {
                *renewed = Instant::now();
                Attempt::Sent
            }
            Ok(false) => {
                tracing::warn!(sender = %self.sender, "delivered, but another daemon took the receiver meanwhile: it may send this again (at least once)");
                Attempt::LeaseLost
            }
            Err(e) => {
                // It stays pending and is sent again: at least once.
                tracing::error!(error = %e, "could not mark a delivery done");
                Attempt::Sent
            }
        }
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
    async fn failed(&self, delivery: &Delivery, why: SendError) -> Attempt {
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
        let (me, lease_secs) = (self.sender.clone(), self.hub.settings.worker.lease_secs);
        match self
            .hub
            .db(move |s| s.mark_failed_leased(seq, &url, &me, &error, next.as_deref(), lease_secs))
            .await
        {
            Ok(true) => {}
            Ok(false) => return Attempt::LeaseLost,
            Err(e) => tracing::error!(error = %e, "could not record a failed delivery"),
        }
        Attempt::Failed(delay)
    }
}
