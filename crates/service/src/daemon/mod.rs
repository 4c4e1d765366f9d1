//! `scan2twin serve`: the long-running twin.
//!
//! ```text
//! inbox ─► intake (complete files only) ─► store queue ─► worker ─► twin::process
//! (one inbox and intake per site, `[[sites]]`; the worker takes every site's
//! scans in arrival order, each against its own site's last layout)
//!                                    POST /scans ─┘          └─► store (one transaction) ─► events
//! api (axum) reads and edits the store; SSE subscribers get the committed events;
//! webhooks (the sender) drains the outbox; schedule runs rescans, overdue watches for silence;
//! retention removes old scan files (history stays); disk_guard holds scans in the inbox;
//! leader: what one daemon of several on one store runs alone (job leases).
//! models inbox ─► models_intake ─► library (new model, version or replacement) ─► events
//! ```
//!
//! The listener binds first and answers while start-up finishes what a crash
//! interrupted (see [`intake::recover`]) and warms the model bank (`/readyz`
//! says `warming` until then, `state::readiness`); SIGTERM
//! or Ctrl-C stops taking new scans and requests, lets the scan in progress
//! finish and commit, then closes the store. Under systemd (`Type=notify`)
//! [`notify`] says `READY=1` once every task runs, pings the watchdog and says
//! `STOPPING=1` when the signal comes.
//!
//! The daemon is the top of the service: it builds the shared [`Hub`]
//! (`state`), the HTTP router (`api`) and runs the tasks; `api` and `alerts`
//! never reach back into it.

mod disk_guard;
mod gauges;
pub mod intake;
mod leader;
mod memory;
pub mod models_intake;
mod notify;
mod overdue;
mod retention;
pub mod schedule;
pub mod webhooks;
pub mod worker;

use std::net::SocketAddr;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use tokio::net::TcpListener;
use tokio::sync::watch;
use tokio::task::JoinHandle;

use crate::config::{Keys, Settings};
use crate::schedule::Schedule;
use crate::state::readiness::Phase;
pub use crate::state::DataDirs;
use crate::state::Hub;
use intake::InboxWatch;
use scan2twin_store::Store;
use scan2twin_twin::Twin;

/// Why the daemon refused to start with these settings.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct StartError(pub String);

/// Runs the daemon until SIGTERM or Ctrl-C. `on_ready` is called with the
/// address actually listened on (port 0 picks one) once requests are served:
/// the listener binds first, so `/livez` answers and `/readyz` says `warming`
/// while the daemon recovers from its last stop and warms the model bank.
pub async fn serve(settings: Settings, on_ready: impl FnOnce(SocketAddr, &DataDirs)) -> Result<()> {
    let (addr, plans, keys) = check(&settings)?;
    let listener = TcpListener::bind(addr)
        .await
        .with_context(|| format!("listening on {addr}"))?;
    let local = listener.local_addr()?;
    let notifier = Arc::new(notify::Notifier::from_env());
    notifier.status("starting: recovering, then warming the model bank");
    notifier.start_watchdog();
    let hub = open(settings, keys).await?;
    let (stop, stopped) = watch::channel(false);
    let server = serve_http(&hub, listener, &stopped);
    tracing::info!(%local, data = %hub.dirs.data.display(), "serving; starting up");
    on_ready(local, &hub.dirs);

    let tasks = match start_up(&hub, plans, server, &stopped).await {
        Ok(tasks) => tasks,
        Err((e, server)) => {
            let _ = stop.send(true);
            let _ = tokio::time::timeout(std::time::Duration::from_secs(5), server).await;
            return Err(e);
        }
    };
    notifier.ready();
    wait_for_signal().await;
    notifier.stopping();
    tracing::info!("stopping: the scan in progress is finished first");
    let _ = stop.send(true);
    tasks.join().await;
    drop(hub);
    tracing::info!("stopped");
    Ok(())
}

/// Recovery, warm-up, then every task: the daemon is `running` (ready) after it.
/// On failure the server task is handed back, to be stopped.
async fn start_up(
    hub: &Arc<Hub>,
    plans: SitePlans,
    server: Server,
    stopped: &watch::Receiver<bool>,
) -> std::result::Result<Tasks, (anyhow::Error, Server)> {
    if let Err(e) = intake::recover(hub).await {
        return Err((e.context("recovering after the last stop"), server));
    }
    leader::take_back(hub).await;
    hub.readiness.enter(Phase::Warming);
    warm_up(hub).await;
    let tasks = Tasks::start(hub, plans, server, stopped)?;
    hub.readiness.enter(Phase::Running);
    tracing::info!("started: every task runs (GET /readyz says whether the twin is ready)");
    Ok(tasks)
}

/// The HTTP server's task.
type Server = JoinHandle<std::io::Result<()>>;

/// Serves the API on `listener` until the shutdown signal turns true.
fn serve_http(hub: &Arc<Hub>, listener: TcpListener, stopped: &watch::Receiver<bool>) -> Server {
    let mut server_stop = stopped.clone();
    let app = crate::api::router(hub.clone());
    tokio::spawn(async move {
        axum::serve(listener, app)
            .with_graceful_shutdown(async move {
                let _ = server_stop.wait_for(|s| *s).await;
            })
            .await
    })
}

/// Each site's checked schedule, by site id (sites without one are left out).
type SitePlans = Vec<(String, Schedule)>;

/// The settings the daemon cannot start without: the address to listen on
/// (a token unless it is a loopback one), the tokens, each site's schedule, the webhooks.
fn check(settings: &Settings) -> Result<(SocketAddr, SitePlans, Keys)> {
    let addr: SocketAddr = settings.server.listen.parse().map_err(|_| {
        StartError(format!(
            "[server] listen = {:?} is not an address:port",
            settings.server.listen
        ))
    })?;
    let keys = Keys::load(&settings.server).map_err(|e| StartError(e.to_string()))?;
    if !addr.ip().is_loopback() && !keys.any() {
        bail!(StartError(format!(
            "refusing to listen on {addr} without [server] token (SCAN2TWIN_SERVER_TOKEN) or [[server.tokens]]: anyone on the network could change the twin"
        )));
    }
    let mut plans = Vec::new();
    for site in settings.sites() {
        let plan = Schedule::from_settings(&site.schedule).map_err(|e| {
            StartError(match settings.sites.is_empty() {
                true => e.to_string(),
                false => format!("[[sites]] {:?}: {e}", site.id),
            })
        })?;
        plans.extend(plan.map(|p| (site.id, p)));
    }
    crate::alerts::check(&settings.webhooks, &settings.delivery)
        .map_err(|e| StartError(e.to_string()))?;
    Ok((addr, plans, keys))
}

/// The data folders and the store (recovery and warm-up follow once the listener serves).
async fn open(settings: Settings, keys: Keys) -> Result<Arc<Hub>> {
    let dirs = DataDirs::of(&settings).map_err(|e| StartError(format!("[library]: {e}")))?;
    dirs.create().context("creating the data folders")?;
    let url = settings
        .store_url()
        .map_err(|e| StartError(format!("[store]: {e}")))?;
    // Both drivers block (PostgreSQL's on a runtime of its own): off the runtime.
    let store = tokio::task::spawn_blocking(move || Store::open_url(&url))
        .await
        .context("opening the store")??;
    tracing::info!(store = %store.location(), backend = store.backend_name(), "store opened");
    let hub = Hub::new(store, dirs, settings, keys);
    for site in hub.sites.iter() {
        std::fs::create_dir_all(&site.site.inbox).with_context(|| {
            format!(
                "creating site {:?}'s inbox {}",
                site.id(),
                site.site.inbox.display()
            )
        })?;
    }
    warn_unknown_sites(&hub).await;
    Ok(hub)
}

/// Sites the store holds rows of that the config does not name: their data
/// stays but is not served (a renamed site, or `[[sites]]` added to a
/// single-site store without a `default` site).
async fn warn_unknown_sites(hub: &Arc<Hub>) {
    let stored = match hub.db(|s| s.stored_sites()).await {
        Ok(stored) => stored,
        Err(e) => return tracing::error!(error = %e, "could not list the stored sites"),
    };
    for site in stored.iter().filter(|s| hub.sites.get(s).is_none()) {
        tracing::warn!(site = %site, configured = ?hub.sites.ids(), "the store holds scans of a site the config does not name; they are not served (add it to [[sites]])");
    }
}

/// The daemon's running tasks; each stops when the shutdown signal turns true.
struct Tasks {
    /// One inbox watcher per site.
    intake: Vec<JoinHandle<Result<()>>>,
    models: JoinHandle<()>,
    worker: JoinHandle<()>,
    webhooks: JoinHandle<()>,
    retention: JoinHandle<()>,
    gauges: JoinHandle<()>,
    /// One scheduler per site that has a schedule.
    schedule: Vec<JoinHandle<()>>,
    server: Server,
}

impl Tasks {
    /// Watches every site's inbox and the models inbox (before the daemon
    /// says it is ready, so nothing dropped after that is missed; what was
    /// dropped before, the first sweep finds), then starts every task beside the server.
    fn start(
        hub: &Arc<Hub>,
        plans: SitePlans,
        server: Server,
        stopped: &watch::Receiver<bool>,
    ) -> std::result::Result<Tasks, (anyhow::Error, Server)> {
        let watches = site_watches(hub).and_then(|inboxes| {
            let models =
                InboxWatch::watch(&hub.dirs.models_inbox).context("watching the models inbox")?;
            Ok((inboxes, models))
        });
        let (inbox_watches, models_watch) = match watches {
            Ok(w) => w,
            Err(e) => return Err((e, server)),
        };
        let intake = inbox_watches
            .into_iter()
            .map(|(site, w)| tokio::spawn(intake::run(hub.clone(), site, w, stopped.clone())))
            .collect();
        let schedule = plans
            .into_iter()
            .map(|(site, s)| tokio::spawn(schedule::run(hub.clone(), site, s, stopped.clone())))
            .collect();
        Ok(Tasks {
            intake,
            models: tokio::spawn(models_intake::run(
                hub.clone(),
                models_watch,
                stopped.clone(),
            )),
            worker: tokio::spawn(worker::run(hub.clone(), stopped.clone())),
            webhooks: tokio::spawn(webhooks::run(hub.clone(), stopped.clone())),
            retention: tokio::spawn(retention::run(hub.clone(), stopped.clone())),
            gauges: tokio::spawn(gauges::run(hub.clone(), stopped.clone())),
            schedule,
            server,
        })
    }

    /// Waits for each task to finish (the worker's scan in progress first), logging failures.
    async fn join(self) {
        for intake in self.intake {
            match intake.await {
                Ok(Err(e)) => tracing::error!(error = %e, "an inbox watcher failed"),
                Err(e) => tracing::error!(error = %e, "an inbox watcher panicked"),
                Ok(Ok(())) => {}
            }
        }
        if let Err(e) = self.models.await {
            tracing::error!(error = %e, "the models inbox panicked");
        }
        if let Err(e) = self.worker.await {
            tracing::error!(error = %e, "the worker panicked");
        }
        if let Err(e) = self.webhooks.await {
            tracing::error!(error = %e, "the webhook sender panicked");
        }
        if let Err(e) = self.retention.await {
            tracing::error!(error = %e, "retention panicked");
        }
        if let Err(e) = self.gauges.await {
            tracing::error!(error = %e, "the metrics sampler panicked");
        }
        for task in self.schedule {
            if let Err(e) = task.await {
                tracing::error!(error = %e, "the scheduler panicked");
            }
        }
        // Open SSE streams would hold the server; they end with the process.
        let _ = tokio::time::timeout(std::time::Duration::from_secs(5), self.server).await;
    }
}

/// Each site's inbox watch, with the site's id and folder.
#[allow(clippy::type_complexity)]
fn site_watches(hub: &Hub) -> Result<Vec<((String, std::path::PathBuf), InboxWatch)>> {
    hub.sites
        .iter()
        .map(|s| {
            let watch = InboxWatch::watch(&s.site.inbox)
                .with_context(|| format!("watching site {:?}'s inbox", s.id()))?;
            Ok(((s.id().to_string(), s.site.inbox.clone()), watch))
        })
        .collect()
}

/// Builds the model bank before the first scan arrives, when the library exists.
async fn warm_up(hub: &Arc<Hub>) {
    let h = hub.clone();
    let opened = tokio::task::spawn_blocking(move || {
        let twin = Twin::open(&h.dirs.library, h.settings.twin_params())?;
        let t = std::time::Instant::now();
        let prepared = twin.warm_up();
        tracing::info!(
            prepared,
            secs = t.elapsed().as_secs_f64(),
            "model bank warmed up"
        );
        if let Ok(mut slot) = h.twin.write() {
            *slot = Some(twin);
        }
        Ok::<_, scan2twin_twin::Error>(())
    })
    .await;
    match opened {
        Ok(Ok(())) => {
            tracing::info!(library = %hub.dirs.library, "model library loaded")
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
