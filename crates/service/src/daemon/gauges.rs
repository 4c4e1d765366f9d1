//! Samples the figures `/metrics` shows but no request should wait for: the
//! free disk where the data folder is, the twin database's size and when the
//! oldest waiting scan arrived — now,
//! then every [`SAMPLE_EVERY`] until the daemon stops.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use tokio::sync::watch;

use crate::state::Hub;

/// How often the gauges are sampled (a Prometheus scrape interval is 15–60 s).
const SAMPLE_EVERY: Duration = Duration::from_secs(15);

pub async fn run(hub: Arc<Hub>, mut shutdown: watch::Receiver<bool>) {
    loop {
        sample(&hub).await;
        tokio::select! {
            _ = shutdown.changed() => break,
            _ = tokio::time::sleep(SAMPLE_EVERY) => {}
        }
    }
}

async fn sample(hub: &Arc<Hub>) {
    let data = hub.dirs.data.clone();
    if let Ok(Ok(free)) =
        tokio::task::spawn_blocking(move || crate::state::disk::free_bytes(&data)).await
    {
        let free = i64::try_from(free).unwrap_or(i64::MAX);
        hub.metrics.disk_free_bytes.store(free, Ordering::Relaxed);
    }
    match hub
        .db(|s| Ok((s.size_bytes()?, s.oldest_queued_at()?)))
        .await
    {
        Ok((bytes, oldest)) => {
            hub.metrics.store_bytes.store(bytes, Ordering::Relaxed);
            let unix = oldest.as_deref().map_or(0, unix_secs);
            hub.metrics.queue_oldest_unix.store(unix, Ordering::Relaxed);
        }
        Err(e) => tracing::debug!(error = %e, "the store's size could not be read"),
    }
}

/// Unix seconds of a store time (at least 1, so it is never taken for "none").
fn unix_secs(text: &str) -> i64 {
    time::OffsetDateTime::parse(text, &time::format_description::well_known::Rfc3339)
        .map_or(1, |t| t.unix_timestamp().max(1))
}
