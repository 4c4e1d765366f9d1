//! The models inbox (the paper's watched import folder): CAD files dropped into
//! `<data_dir>/models-inbox/` (`[inbox] models_dir`) are imported into the
//! library, the way scans are taken from the scan inbox.
//!
//! A file counts once it is complete (renamed in or closed, then unchanged for
//! `[inbox] stable_ms`; files present at start-up are picked up by the sweep).
//! Its settings are the folder's `_import.toml` and its own `NAME.toml`
//! ([`scan2twin_library::sidecar`]); both are read, not imported. The file moves
//! into the library's own store, `<[library] files>/<sha256 prefix>/NAME`
//! (default `<data_dir>/models`; a fleet's shared folder)
//! (its `NAME.toml` with it), and is imported there; a changed file under
//! the name of a model that layouts use becomes a new version
//! ([`scan2twin_library::versions`]). A file that cannot be imported (unreadable,
//! bad sidecar) moves to `<data_dir>/quarantine/models/` with
//! `NAME.reason.txt`. Each outcome is an event: `model_imported` with
//! `"model": {"id", "name", "version", "status", "previous"?}` or `model_failed`
//! with `"model": {"file", "error"}`. A new model's registration preparation
//! is stored as `library import` stores it.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use serde_json::json;
use tokio::sync::watch;

use super::intake::{self, InboxWatch};
use crate::state::dirs::move_file;
use crate::state::Hub;
use scan2twin_library::sidecar::{is_sidecar, settings_for};
use scan2twin_library::{ImportSettings, ImportStatus, VersionedImport};

/// Whether a name in the models inbox is a model candidate (sidecars and
/// `.reason.txt` notes are not).
fn is_model_candidate(path: &Path) -> bool {
    intake::is_candidate(path)
        && !is_sidecar(path)
        && !path
            .file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.ends_with(".reason.txt"))
}

/// Imports complete files from the models inbox until `shutdown` turns true.
pub async fn run(hub: Arc<Hub>, watch: InboxWatch, shutdown: watch::Receiver<bool>) {
    let inbox = hub.dirs.models_inbox.clone();
    let stable = Duration::from_millis(hub.settings.inbox.stable_ms);
    intake::drain(
        &inbox,
        watch,
        stable,
        is_model_candidate,
        shutdown,
        |path| take(&hub, path),
    )
    .await;
    tracing::info!("models inbox stopped");
}

/// Imports one complete file and reports the outcome as an event.
async fn take(hub: &Arc<Hub>, path: PathBuf) {
    let h = hub.clone();
    let file = path.clone();
    let outcome = tokio::task::spawn_blocking(move || import(&h, &file)).await;
    let (kind, body) = match outcome {
        Ok(Ok(done)) => {
            let m = &done.imported.model;
            tracing::info!(file = %path.display(), model = %m.name, version = m.version, status = ?done.imported.status, "model imported from the inbox");
            let mut body = json!({
                "id": m.id, "name": m.name, "version": m.version,
                "status": done.imported.status, "file": file_name(&path),
            });
            if let Some(prev) = &done.previous {
                body["previous"] = json!(prev.name);
            }
            ("model_imported", body)
        }
        Ok(Err(why)) => {
            let reason = why.to_string();
            tracing::warn!(file = %path.display(), reason = %reason, "model quarantined");
            (
                "model_failed",
                json!({"file": file_name(&path), "error": reason}),
            )
        }
        Err(e) => {
            tracing::error!(file = %path.display(), error = %e, "importing a model panicked");
            (
                "model_failed",
                json!({"file": file_name(&path), "error": e.to_string()}),
            )
        }
    };
    let webhooks = hub.webhooks_for(kind, None);
    // The library is the fleet's: the models inbox's events are the default site's.
    let site = hub.sites.default_site().id().to_string();
    match hub
        .db(move |s| s.site(&site).record_model_event(kind, &body, &webhooks))
        .await
    {
        Ok(event) => hub.publish(vec![event]),
        Err(e) => tracing::error!(error = %e, kind, "could not record a model event"),
    }
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Why a dropped model file was not imported; the text is what the log, the
/// `model_failed` event and the quarantine note say.
#[derive(Debug, thiserror::Error)]
enum IntakeError {
    /// Refused and moved to the models quarantine with this reason.
    #[error("{0}")]
    Quarantined(String),
    /// Gone or unreadable before it could be moved: nothing to quarantine.
    #[error(transparent)]
    Unreadable(#[from] scan2twin_library::Error),
    #[error("{}: cannot move into the library store: {source}", file.display())]
    Move {
        file: PathBuf,
        source: std::io::Error,
    },
}

/// Settings, move into the store, import; on failure the file is quarantined
/// and the reason returned.
fn import(hub: &Hub, file: &Path) -> Result<VersionedImport, IntakeError> {
    let name = file_name(file);
    let settings = match settings_for(file, &ImportSettings::default()) {
        Ok(s) => s,
        Err(e) => {
            return Err(IntakeError::Quarantined(quarantine(
                hub,
                file,
                &e.to_string(),
            )))
        }
    };
    // Gone or unreadable: nothing to move.
    let sha = scan2twin_library::import::sha256_file(file)?;
    let folder = hub.dirs.models.join(&sha[..16]);
    let stored = folder.join(&name);
    if let Err(source) = move_file(file, &stored) {
        return Err(IntakeError::Move {
            file: file.to_path_buf(),
            source,
        });
    }
    let sidecar = file.with_extension("toml");
    if sidecar.is_file() {
        if let Err(e) = move_file(&sidecar, &folder.join(format!("{}.toml", stem(file)))) {
            tracing::warn!(file = %sidecar.display(), error = %e, "the sidecar stays in the inbox; the model was imported with it");
        }
    }
    let result = hub.dirs.library.open().and_then(|mut lib| {
        // Asked once, for the model in service under this name; an unreadable
        // store counts as "in use", so nothing is replaced on doubt.
        let in_use = |model: &str| match hub.store.lock() {
            Ok(mut s) => s.model_use(model).map(|u| u.in_history()).unwrap_or(true),
            Err(_) => true,
        };
        lib.import_versioned(&stored, &settings, &in_use)
    });
    match result {
        Ok(done) => {
            if done.imported.status == ImportStatus::AlreadyPresent {
                let _ = std::fs::remove_dir_all(&folder);
            } else {
                store_preparations(hub);
            }
            if done.imported.status == ImportStatus::Replaced {
                if let Some(prev) = &done.previous {
                    remove_stored(hub, &prev.path);
                }
            }
            Ok(done)
        }
        Err(e) => {
            let reason = e
                .to_string()
                .replace(&stored.display().to_string(), &file.display().to_string());
            let reason = quarantine(hub, &stored, &reason);
            let _ = std::fs::remove_dir_all(&folder);
            Err(IntakeError::Quarantined(reason))
        }
    }
}

/// Stores the registration preparation of every model that lacks a current
/// one (the new model), as `library import` does, so the first scan after it
/// does not build it.
fn store_preparations(hub: &Hub) {
    match hub
        .dirs
        .library
        .open()
        .and_then(scan2twin_twin::bank_from_library)
    {
        Ok(bank) => {
            bank.store_preparations();
        }
        Err(e) => {
            tracing::warn!(error = %e, "registration preparations not stored; the first scan builds them")
        }
    }
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Removes a replaced model's file when it lives in the library's own store.
fn remove_stored(hub: &Hub, path: &Path) {
    let (Ok(store), Some(folder)) = (std::fs::canonicalize(&hub.dirs.models), path.parent()) else {
        return;
    };
    if folder.starts_with(&store) && folder != store {
        let _ = std::fs::remove_dir_all(folder);
    }
}

/// Moves `file` to the models quarantine with `NAME.reason.txt`; returns the reason.
fn quarantine(hub: &Hub, file: &Path, reason: &str) -> String {
    let name = file_name(file);
    let target = hub.dirs.models_quarantine.join(&name);
    if let Err(e) = move_file(file, &target) {
        tracing::error!(file = %file.display(), error = %e, "could not quarantine a model file");
    }
    let note = hub
        .dirs
        .models_quarantine
        .join(format!("{name}.reason.txt"));
    if let Err(e) = std::fs::write(&note, format!("{reason}\n")) {
        tracing::error!(file = %note.display(), error = %e, "could not write the quarantine reason");
    }
    reason.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sidecars_and_notes_are_not_models() {
        assert!(is_model_candidate(Path::new("/in/press.stl")));
        assert!(!is_model_candidate(Path::new("/in/press.toml")));
        assert!(!is_model_candidate(Path::new("/in/_import.toml")));
        assert!(!is_model_candidate(Path::new("/in/press.stl.part")));
        assert!(!is_model_candidate(Path::new("/in/press.stl.reason.txt")));
    }
}
