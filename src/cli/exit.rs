//! Exit codes: which kind of failure an error chain is.

use std::fmt;

/// A usage problem the argument parser cannot see (conflicting options, a bad value).
#[derive(Debug)]
pub struct UsageError(pub String);

impl fmt::Display for UsageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// 2 for bad usage, 3 when an input file is missing or unreadable, else 1.
pub fn exit_code(err: &anyhow::Error) -> i32 {
    for cause in err.chain() {
        if cause.is::<UsageError>() {
            return 2;
        }
        if cause.is::<scan2twin::io::Error>() {
            return 3;
        }
    }
    1
}
