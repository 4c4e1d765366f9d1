//! The scan queue's door: a complete file (from the inbox or an upload) gets a
//! scan row, moves to its own folder and joins the queue.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::dirs::move_file;
use super::{DbError, Hub};

/// Why a file could not join the queue.
#[derive(Debug, thiserror::Error)]
pub enum AcceptError {
    #[error(transparent)]
    Db(#[from] DbError),
    #[error("{}: {source}", file.display())]
    File {
        file: PathBuf,
        source: std::io::Error,
    },
}

/// Takes a complete file into `site`'s twin: scan row, move, queue. Returns
/// the scan id. `name` is the scan's file name (default: the file's own).
pub async fn accept(
    hub: &Arc<Hub>,
    site: &str,
    file: &Path,
    name: Option<&str>,
    source: &'static str,
) -> Result<String, AcceptError> {
    let file_name = name
        .or_else(|| file.file_name().and_then(|n| n.to_str()))
        .unwrap_or("scan")
        .to_string();
    let file_error = |source| AcceptError::File {
        file: file.to_path_buf(),
        source,
    };
    let bytes = std::fs::metadata(file).map_err(file_error)?.len();
    let dirs = hub.dirs.clone();
    let name = file_name.clone();
    let site_id = site.to_string();
    let row = hub
        .db(move |s| {
            s.site(&site_id).insert_scan(&name, source, bytes, |id| {
                dirs.scan_file(id, &name).display().to_string()
            })
        })
        .await?;
    move_file(file, Path::new(&row.path)).map_err(file_error)?;
    let id = row.id.clone();
    hub.db(move |s| s.mark_queued(&id)).await?;
    tracing::info!(scan = %row.id, site, file = %file_name, bytes, source, "scan queued");
    hub.emit(site, "scan_queued", Some(row.id.clone())).await;
    hub.queued.notify_one();
    Ok(row.id)
}
