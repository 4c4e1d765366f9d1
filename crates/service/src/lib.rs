//! The scan2twin service: settings, the daemon (inbox watcher, job queue,
//! scheduler, worker, webhook sender), the HTTP API and the webhook alerts.
//!
//! Uses every library crate below it (twin, store, export, viz); nothing uses it
//! but the command line. Inside, the arrows point one way:
//!
//! ```text
//! alerts, schedule (pure settings and rules) ◄─ config (gathers every section)
//!     ◄─ state (the shared Hub) ◄─ api (the router) ◄─ daemon (builds and runs it all)
//! ```

pub mod alerts;
pub mod api;
pub mod config;
pub mod daemon;
pub mod schedule;
pub mod state;

pub use config::Settings;
