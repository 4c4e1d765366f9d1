//! Fixed-size point records, the shared machinery of the record-based readers
//! (PLY, PCD, text): the file's bytes ([`bytes`]), scalar types and their
//! conversions ([`scalar`]), typed strided columns decoded into points
//! ([`points`]), whitespace tokens of ascii bodies ([`Tokens`]) and the
//! [`RecordChunker`] that cuts decoded blocks into chunks.
//!
//! It sits below the format modules, which describe their records in its terms
//! and own only their headers; it knows no format.

pub(crate) mod bytes;
mod chunker;
pub(crate) mod points;
pub(crate) mod scalar;
mod tokens;

pub(crate) use chunker::{station_ranges, RecordChunker};
pub(crate) use tokens::Tokens;
