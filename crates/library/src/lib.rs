//! The model library (the paper's module): a catalogue of CAD models with
//! the metadata the filter needs and precomputed registration samples.
//!
//! It owns the catalogue (default [`DEFAULT_DB`], `var/library.sqlite`; for a
//! fleet, a PostgreSQL database every worker shares, its large blobs in the
//! shared folder `[library] files`) and everything stored in it. Reading
//! model files is [`scan2twin_geom::mesh`]'s job; choosing and placing
//! candidates is registration's. It may use the geometry crate and
//! `scan2twin-sql` (the SQL plumbing it shares with the twin's store: URLs
//! and passwords, opening and connecting, the SQL surface, the migration
//! runners, test databases), nothing above.
//!
//! - [`location`]: `[library]` — which database (`sqlite://…`, `postgres://…`),
//!   the shared folder, the password (never shown).
//! - `backend`: the connection behind a handle; `backend_sqlite` (foreign
//!   keys, [`migrations`]) and `backend_pg` (its own migrations and schema,
//!   blobs as files of the shared folder); `sql`: the small SQL surface, with
//!   the large blobs only the catalogue has.
//! - [`catalogue`]: the handle, all SQL, list/get/tag/remove/samples, and the
//!   library's version counter ([`Library::version`]) that warm banks poll.
//! - [`migrations`]: SQLite's schema as an append-only list of steps (`PRAGMA user_version`).
//! - [`import`]: files and folders into the catalogue, one outcome per file.
//! - [`settings`]: how to read the files of one import; [`imported`]: what each file became.
//! - [`metadata`]: pure geometry — footprint rectangle, height, volumes, area.
//! - [`samples`]: area-weighted, voxel-thinned surface samples with normals.
//! - [`descriptor`]: a compact shape descriptor per model (slice occupancy profile) for preselection.
//! - [`filter`]: the JSON filter `{"filters": [...], "tags": [...], "attributes": {...}, "limit": n}`.
//! - [`attributes`]: planner attributes per model (`type`, `layer`, `colour`, …).
//! - [`reimport`]: files already catalogued (`force`), unit and size warnings.
//! - [`versions`]: a changed file under a name in use becomes a new version.
//! - [`sidecar`]: `NAME.toml` / `_import.toml` import settings beside model files.
//! - [`thumbnail`]: a rendered PNG per model, made at import.
//! - [`convert`]: models out as STL or GLB, metres, z or y up.
//!
//! ```no_run
//! use scan2twin_library::{Filter, ImportSettings, Library};
//! # fn main() -> Result<(), scan2twin_library::Error> {
//! let mut lib = Library::open("var/library.sqlite".as_ref())?;
//! for outcome in lib.import(&["models/".into()], &ImportSettings::default(), |_| {}) {
//!     if let Err(e) = outcome.result { eprintln!("{e}"); }
//! }
//! let shelves = lib.filter(&Filter::from_json(r#"{"filters": [{"criterion": "length", "value": 3.9, "tolerance": 0.05}]}"#)?)?;
//! let samples = lib.samples(shelves[0].model.name.as_str(), 0.02)?;
//! # Ok(()) }
//! ```

pub mod attributes;
mod backend;
mod backend_pg;
mod backend_sqlite;
pub mod catalogue;
pub mod convert;
pub mod error;
pub mod filter;
pub mod import;
pub mod imported;
pub mod location;
pub mod migrations;
pub mod reimport;
pub mod settings;
pub mod shape;
pub mod sidecar;
mod sql;
pub mod testing;
pub mod thumbnail;
mod unit_checks;
pub mod versions;
mod walk;

// The pure model geometry lives in the geometry crate (the engine reads it
// without SQLite); the library keeps its old paths.
pub use scan2twin_geom::model::PreparedRow;
pub use scan2twin_geom::model::{descriptor, metadata, record, samples};

pub use catalogue::{Library, LibraryParams, ModelKey, DEFAULT_DB};
pub use error::{Error, Result};
pub use filter::{Criterion, Filter, FilterMatch, Measure};
pub use import::ImportProgress;
pub use imported::{ImportOutcome, ImportStatus, Imported};
pub use location::{mask_password, LibraryLocation, LibrarySettings, PgLibrary};
pub use metadata::{Footprint, ModelMetrics};
pub use record::ModelRecord;
pub use samples::{SampleParams, Samples};
pub use settings::ImportSettings;
pub use versions::{Removal, RemovalOutcome, VersionedImport};
