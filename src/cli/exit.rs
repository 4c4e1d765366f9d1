//! Exit codes: which kind of failure an error chain is.

use std::fmt;

use scan2twin::library;

/// A usage problem the argument parser cannot see (conflicting options, a bad value).
#[derive(Debug)]
pub struct UsageError(pub String);

impl fmt::Display for UsageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// An input file that is unreadable or invalid, already reported (e.g. one file of a batch).
#[derive(Debug)]
pub struct BadInput(pub String);

impl fmt::Display for BadInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}

fn is_bad_twin_input(cause: &(dyn std::error::Error + 'static)) -> bool {
    match cause.downcast_ref::<scan2twin::twin::Error>() {
        Some(e) => {
            e.is_bad_input()
                || matches!(
                    e,
                    scan2twin::twin::Error::NoLibrary(_) | scan2twin::twin::Error::EmptyLibrary(_)
                )
        }
        None => false,
    }
}

/// 2 for bad usage, 3 when an input file is missing, unreadable or invalid, else 1.
pub fn exit_code(err: &anyhow::Error) -> i32 {
    for cause in err.chain() {
        if cause.is::<UsageError>() {
            return 2;
        }
        if cause.is::<scan2twin::daemon::StartError>() {
            return 2;
        }
        if cause.is::<BadInput>()
            || cause.is::<scan2twin::twin::Error>() && is_bad_twin_input(cause)
            || cause.is::<scan2twin::io::Error>()
            || cause.is::<scan2twin::config::Error>()
            || cause.is::<scan2twin::sim::scene::SceneError>()
        {
            return 3;
        }
        if let Some(e) = cause.downcast_ref::<library::Error>() {
            return match e {
                library::Error::Read(_)
                | library::Error::Io { .. }
                | library::Error::BadModel { .. }
                | library::Error::Filter(_)
                | library::Error::SchemaTooNew { .. }
                | library::Error::Database { .. } => 3,
                library::Error::BadTag(_) => 2,
                _ => 1,
            };
        }
    }
    1
}
