//! `scan2twin serve`: the long-running twin.
//!
//! ```text
//! inbox ─► intake (complete files only) ─► store queue ─► worker ─► twin::process
//!                                    POST /scans ─┘          └─► store (one transaction) ─► events
//! api (axum) reads and edits the store; SSE subscribers get the committed events;
//! alerts (webhook sender) drains the outbox; schedule runs rescans, watches for overdue.
//! models inbox ─► models_intake ─► library (new model, version or replacement) ─► events
//! ```
//!
//! Start-up finishes what a crash interrupted (see [`intake::recover`]); SIGTERM
//! or Ctrl-C stops taking new scans and requests, lets the scan in progress
//! finish and commit, then closes the store.

pub mod dirs;
pub mod hub;
pub mod intake;
pub mod metrics;
pub mod models_intake;
pub mod schedule;
pub mod worker;

use std::net::SocketAddr;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use tokio::sync::watch;

use crate::config::Settings;
use crate::store::Store;
use crate::twin::Twin;
use dirs::DataDirs;
use hub::Hub;
use intake::InboxWatch;

/// Why the daemon refused to start with these settings.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct StartError(pub String);

/// Runs the daemon until SIGTERM or Ctrl-C. `on_ready` is called with the
/// address actually listened on (port 0 picks one) once requests are served.
pub async fn serve(settings: Settings, on_ready: impl FnOnce(SocketAddr, &DataDirs)) -> Result<()> {
    let addr: SocketAddr = settings.server.listen.parse().map_err(|_| {
        StartError(format!(
            "[server] listen = {:?} is not an address:port",
            settings.server.listen
        ))
    })?;
    if !addr.ip().is_loopback() && settings.server.token.is_none() {
        bail!(StartError(format!(
            "refusing to listen on {addr} without [server] token (SCAN2TWIN_SERVER_TOKEN): anyone on the network could change the twin"
        )));
    }
    let plan = schedule::Schedule::from_settings(&settings.schedule)
        .map_err(|e| StartError(e.to_string()))?;
    crate::alerts::check(&settings.webhooks, &settings.delivery)
        .map_err(|e| StartError(e.to_string()))?;
    let dirs = DataDirs::of(&settings);
    dirs.create().context("creating the data folders")?;
    let store = Store::open(&dirs.twin_db)?;
    let hub = Hub::new(store, dirs.clone(), settings);
    warm_up(&hub).await;
    intake::recover(&hub)
        .await
        .context("recovering after the last stop")?;

    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .with_context(|| format!("listening on {addr}"))?;
    let local = listener.local_addr()?;
    let (stop, stopped) = watch::channel(false);
    let inbox_watch = intake::InboxWatch::start(&hub).context("watching the inbox")?;
    let models_watch =
        InboxWatch::watch(&hub.dirs.models_inbox).context("watching the models inbox")?;
    let intake_task = tokio::spawn(intake::run(hub.clone(), inbox_watch, stopped.clone()));
    let models_task = tokio::spawn(models_intake::run(
        hub.clone(),
        models_watch,
        stopped.clone(),
    ));
    let worker_task = tokio::spawn(worker::run(hub.clone(), stopped.clone()));
    let sender_task = tokio::spawn(crate::alerts::run(hub.clone(), stopped.clone()));
    let schedule_task = plan.map(|s| tokio::spawn(schedule::run(hub.clone(), s, stopped.clone())));
    let mut server_stop = stopped.clone();
    let app = crate::api::router(hub.clone());
    let server = tokio::spawn(async move {
        axum::serve(listener, app)
            .with_graceful_shutdown(async move {
                let _ = server_stop.wait_for(|s| *s).await;
            })
            .await
    });
    tracing::info!(%local, data = %dirs.data.display(), "serving");
    on_ready(local, &dirs);

    wait_for_signal().await;
    tracing::info!("stopping: the scan in progress is finished first");
    let _ = stop.send(true);
    match intake_task.await {
        Ok(Err(e)) => tracing::error!(error = %e, "the inbox watcher failed"),
        Err(e) => tracing::error!(error = %e, "the inbox watcher panicked"),
        Ok(Ok(())) => {}
    }
    if let Err(e) = models_task.await {
        tracing::error!(error = %e, "the models inbox panicked");
    }
    if let Err(e) = worker_task.await {
        tracing::error!(error = %e, "the worker panicked");
    }
    if let Err(e) = sender_task.await {
        tracing::error!(error = %e, "the webhook sender panicked");
    }
    if let Some(task) = schedule_task {
        if let Err(e) = task.await {
            tracing::error!(error = %e, "the scheduler panicked");
        }
    }
    // Open SSE streams would hold the server; they end with the process.
    let _ = tokio::time::timeout(std::time::Duration::from_secs(5), server).await;
    drop(hub);
    tracing::info!("stopped");
    Ok(())
}

/// Builds the model bank before the first scan arrives, when the library exists.
async fn warm_up(hub: &Arc<Hub>) {
    let h = hub.clone();
    let opened = tokio::task::spawn_blocking(move || {
        let twin = Twin::open(&h.dirs.library_db, h.settings.twin_params())?;
        let t = std::time::Instant::now();
        let prepared = twin.warm_up();
        tracing::info!(
            prepared,
            secs = t.elapsed().as_secs_f64(),
            "model bank warmed up"
        );
        if let Ok(mut slot) = h.twin.lock() {
            *slot = Some(twin);
        }
        Ok::<_, crate::twin::Error>(())
    })
    .await;
    match opened {
        Ok(Ok(())) => {
            tracing::info!(library = %hub.dirs.library_db.display(), "model library loaded")
        }
        Ok(Err(e)) => {
            tracing::warn!(error = %e, "scans wait in the queue until the library holds models")
        }
        Err(e) => tracing::error!(error = %e, "loading the library failed"),
    }
}

async fn wait_for_signal() {
    let ctrl_c = tokio::signal::ctrl_c();
    #[cfg(unix)]
    {
        let mut term =
            match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
                Ok(s) => s,
                Err(e) => {
                    tracing::error!(error = %e, "cannot listen for SIGTERM; Ctrl-C only");
                    let _ = ctrl_c.await;
                    return;
                }
            };
        tokio::select! {
            _ = ctrl_c => {}
            _ = term.recv() => {}
        }
    }
    #[cfg(not(unix))]
    {
        let _ = ctrl_c.await;
    }
}
