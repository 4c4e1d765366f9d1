//! The application state: what the daemon's tasks, the API and the webhook
//! sender share — the store, the warm twin, live events, settings, the data
//! folders, metrics, the schedule's status and the scan queue's door.
//!
//! It sits below `api` and `daemon` (both take an `Arc<Hub>`) and above
//! `config`, so neither of them needs the other to reach the shared state.

use std::sync::{Arc, Mutex, RwLock};

use tokio::sync::{broadcast, Notify};

pub mod dirs;
pub mod disk;
pub mod floor_cache;
pub mod http_metrics;
pub mod metrics;
pub mod process;
pub mod progress;
pub mod queue;
pub mod readiness;
pub mod schedule_status;
pub mod sites;

pub use dirs::DataDirs;
pub use metrics::Metrics;
pub use schedule_status::{RunReport, ScheduleStatus, StatusView};
pub use sites::{SiteState, Sites};

use crate::config::{Keys, Settings};
use scan2twin_geom::layout::Change;
use scan2twin_store::{SiteStore, Store, StoredEvent};
use scan2twin_twin::Twin;

/// Shared by the intake, the worker and the API. Cloning the `Arc` is shallow.
pub struct Hub {
    /// The twin database; every call goes through [`Hub::db`] (off the runtime).
    pub store: Mutex<Store>,
    /// The warm twin (`None` until the library exists and holds models). The
    /// worker holds it for writing only to open it or refresh its library, and
    /// for reading while it processes a scan, so an edit's re-fit (a reader)
    /// never waits behind a whole scan.
    pub twin: RwLock<Option<Twin>>,
    /// The API tokens (digests only).
    pub keys: Keys,
    /// Every committed event, for `GET /events` subscribers.
    pub events: broadcast::Sender<StoredEvent>,
    /// Wakes the worker when a scan was queued.
    pub queued: Notify,
    pub dirs: DataDirs,
    pub settings: Settings,
    pub metrics: Metrics,
    /// The sites (`[[sites]]`, the default one first), each with its
    /// schedule's status for `/health`.
    pub sites: Sites,
    /// The floors of the scans exports, KPIs and comparisons last read.
    pub floor_cache: floor_cache::FloorCache,
    /// The start-up phase, for `/readyz` (the listener answers before warm-up).
    pub readiness: readiness::Readiness,
    /// `[server] min_free_disk_gb`: new scans wait while the disk is below it.
    pub disk: disk::DiskGuard,
}

/// Why a store call from async code failed.
#[derive(Debug, thiserror::Error)]
pub enum DbError {
    #[error(transparent)]
    Store(#[from] scan2twin_store::Error),
    #[error("the store is unavailable (a task holding it panicked)")]
    Poisoned,
    #[error("store task failed: {0}")]
    Join(String),
}

impl Hub {
    pub fn new(store: Store, dirs: DataDirs, settings: Settings, keys: Keys) -> Arc<Hub> {
        let (events, _) = broadcast::channel(1024);
        let floor_cache = floor_cache::FloorCache::new(settings.server.export_cache_entries);
        let sites = Sites::of(&settings);
        Arc::new(Hub {
            store: Mutex::new(store),
            twin: RwLock::new(None),
            keys,
            events,
            queued: Notify::new(),
            dirs,
            settings,
            metrics: Metrics::default(),
            sites,
            floor_cache,
            readiness: Default::default(),
            disk: Default::default(),
        })
    }

    /// Runs `f` on the store on a blocking thread, so SQLite never stalls the runtime.
    pub async fn db<T, F>(self: &Arc<Self>, f: F) -> Result<T, DbError>
    where
        T: Send + 'static,
        F: FnOnce(&mut Store) -> scan2twin_store::Result<T> + Send + 'static,
    {
        let hub = self.clone();
        // The caller's span (a request's id) on the store's log lines too.
        let span = tracing::Span::current();
        tokio::task::spawn_blocking(move || {
            let _in = span.enter();
            let mut store = hub.store.lock().map_err(|_| DbError::Poisoned)?;
            Ok(f(&mut store)?)
        })
        .await
        .map_err(|e| DbError::Join(e.to_string()))?
    }

    /// Runs `f` on one site's part of the store ([`scan2twin_store::SiteStore`]),
    /// on a blocking thread like [`Hub::db`].
    pub async fn db_at<T, F>(self: &Arc<Self>, site: &str, f: F) -> Result<T, DbError>
    where
        T: Send + 'static,
        F: FnOnce(&mut SiteStore<'_>) -> scan2twin_store::Result<T> + Send + 'static,
    {
        let site = site.to_string();
        self.db(move |s| f(&mut s.site(&site))).await
    }

    /// The webhooks (by URL) that want an event.
    pub fn webhooks_for(&self, kind: &str, change: Option<&Change>) -> Vec<String> {
        self.settings
            .webhooks
            .iter()
            .filter(|w| w.wants(kind, change))
            .map(|w| w.url.clone())
            .collect()
    }

    /// Hands committed events to live subscribers (none listening is fine).
    pub fn publish(&self, events: Vec<StoredEvent>) {
        for e in events {
            let _ = self.events.send(e);
        }
    }

    /// Records who did what outside the layout (an upload, a library change)
    /// and publishes its `audit` event. The call it records has happened: a
    /// failure here is logged as lost data, not answered.
    pub async fn audit(
        self: &Arc<Self>,
        site: &str,
        by: Option<String>,
        action: &'static str,
        target: String,
        detail: serde_json::Value,
    ) {
        let webhooks = self.webhooks_for("audit", None);
        let site = site.to_string();
        let recorded = self
            .db(move |s| {
                s.site(&site)
                    .record_audit(by.as_deref(), action, &target, &detail, &webhooks)
            })
            .await;
        match recorded {
            Ok((_, event)) => self.publish(vec![event]),
            Err(e) => tracing::error!(error = %e, action, "could not record an audit entry"),
        }
    }

    /// Records a standalone event of a site (queued, started, failed) and publishes it.
    pub async fn emit(self: &Arc<Self>, site: &str, kind: &'static str, scan: Option<String>) {
        let webhooks = self.webhooks_for(kind, None);
        let site = site.to_string();
        match self
            .db(move |s| s.site(&site).record_event(kind, scan.as_deref(), &webhooks))
            .await
        {
            Ok(event) => self.publish(vec![event]),
            Err(e) => tracing::error!(error = %e, kind, "could not record an event"),
        }
    }
}
