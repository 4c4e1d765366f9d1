//! Why a scan could not be processed, and whether it is the file's fault.

use std::io::ErrorKind;
use std::path::PathBuf;

/// A scan that failed. [`Error::is_bad_input`] tells the daemon whether to
/// quarantine the file (it will never work) or to retry later (the library,
/// the disk or the database was the problem).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The scan file cannot be read as a scan.
    #[error(transparent)]
    Read(#[from] scan2twin_geom::io::Error),
    #[error("{}: the scan holds no points", .0.display())]
    NoPoints(PathBuf),
    #[error("{}: no model library there (create one with `scan2twin library import`)", .0.display())]
    NoLibrary(PathBuf),
    #[error("{}: the model library holds no models (add some with `scan2twin library import`)", .0.display())]
    EmptyLibrary(PathBuf),
    #[error(transparent)]
    Library(#[from] scan2twin_library::Error),
    #[error("{}: the library has no model {model:?} (see `scan2twin library list`)", .library.display())]
    UnknownModel { library: PathBuf, model: String },
    /// Two distinct poses put the scan into the site frame about equally well.
    #[error("{}: the scan cannot be aligned to the site unambiguously (two distinct poses explain it about equally; the best explains {:.0} % of its points above the floor); rescan with more of the hall in view, or give the scan in the site frame", .file.display(), .explained * 100.0)]
    Ambiguous { file: PathBuf, explained: f64 },
    /// No alignment hypothesis was confirmed by tracking.
    #[error("{}: the scan cannot be aligned to the site: under every pose tried, at most {tracked} of the last layout's {facilities} facilities were found where they stood; give the scan in the site frame, or rescan with more of the hall in view", .file.display())]
    NotAligned {
        file: PathBuf,
        tracked: usize,
        facilities: usize,
    },
}

impl Error {
    /// The scan file itself is at fault: retrying cannot help.
    pub fn is_bad_input(&self) -> bool {
        match self {
            Error::Read(scan2twin_geom::io::Error::Io { source, .. }) => matches!(
                source.kind(),
                ErrorKind::NotFound | ErrorKind::UnexpectedEof | ErrorKind::InvalidData
            ),
            Error::Read(_) => true,
            Error::NoPoints(_) | Error::Ambiguous { .. } | Error::NotAligned { .. } => true,
            Error::NoLibrary(_)
            | Error::EmptyLibrary(_)
            | Error::Library(_)
            | Error::UnknownModel { .. } => false,
        }
    }
}
