//! The model bank over the SQLite library: the engine's [`SampleSource`]
//! implemented on the catalogue (its finest stored samples, and the
//! preparations stored beside them), and every model's shape descriptor read
//! from the catalogue in one query when the bank opens — the only per-model
//! cost a registration run pays for the whole library. A model imported before
//! descriptors existed, or with one of another format, gets one computed from
//! its samples and stored, once.

use std::collections::BTreeMap;
use std::sync::Mutex;

use scan2twin_engine::register::bank::{
    ModelBank, ModelEntry, ModelSamples, SampleSource, SourceError,
};
use scan2twin_geom::model::descriptor::ShapeDescriptor;
use scan2twin_geom::model::PreparedRow;
use scan2twin_library::{Library, ModelRecord};

/// A bank of every model in `library`, retired versions included (tracked,
/// never proposed).
pub fn bank_from_library(library: Library) -> Result<ModelBank, scan2twin_library::Error> {
    let records = library.list_all()?;
    let entries = records.iter().map(ModelEntry::from_record).collect();
    let shapes = shapes_from_library(&library, &records)?;
    let in_service = records.iter().map(|r| !r.retired).collect();
    Ok(
        ModelBank::new(entries, Box::new(LibrarySamples(Mutex::new(library))))
            .with_in_service(in_service)
            .with_shapes(shapes),
    )
}

/// Samples from the model library (its finest stored spacing), and the
/// preparations stored beside them.
pub struct LibrarySamples(pub Mutex<Library>);

/// Why the library could not give a model's samples or a stored preparation.
/// The bank's [`SampleSource`] carries it as [`SourceError::Other`].
#[derive(Debug, thiserror::Error)]
pub(crate) enum SamplesError {
    /// A thread panicked while it held the library.
    #[error("library lock poisoned")]
    Poisoned,
    #[error(transparent)]
    Library(#[from] scan2twin_library::Error),
    /// The catalogue lists the model but holds no samples of it.
    #[error("model {0:?} has no stored samples")]
    NoSamples(String),
}

impl LibrarySamples {
    fn with<T>(
        &self,
        f: impl FnOnce(&Library) -> scan2twin_library::Result<T>,
    ) -> Result<T, SamplesError> {
        let lib = self.0.lock().map_err(|_| SamplesError::Poisoned)?;
        Ok(f(&lib)?)
    }

    fn samples_of(&self, name: &str) -> Result<ModelSamples, SamplesError> {
        let found = self.with(|lib| {
            let Some(finest) = finest_spacing_m(lib, name)? else {
                return Ok(None);
            };
            lib.samples(name, finest).map(Some)
        })?;
        let s = found.ok_or_else(|| SamplesError::NoSamples(name.to_string()))?;
        Ok(ModelSamples {
            points: s.points,
            normals: s.normals,
        })
    }
}

/// The finest spacing stored for `name`.
fn finest_spacing_m(lib: &Library, name: &str) -> scan2twin_library::Result<Option<f64>> {
    Ok(lib.sample_spacings_m(name)?.first().copied())
}

impl SampleSource for LibrarySamples {
    fn keeps_preparations(&self) -> bool {
        true
    }

    fn samples(&self, name: &str) -> Result<ModelSamples, SourceError> {
        self.samples_of(name).map_err(SourceError::other)
    }

    fn identity(&self, name: &str) -> Result<String, SourceError> {
        self.with(|lib| {
            let sha256 = lib.get(name)?.sha256;
            let spacing_um = finest_spacing_m(lib, name)?
                .map_or(0, scan2twin_geom::model::samples::spacing_key_um);
            Ok(format!("sha256={sha256} spacing_um={spacing_um}"))
        })
        .map_err(SourceError::other)
    }

    fn stored_preparation(
        &self,
        name: &str,
        levels_key: u8,
    ) -> Result<Option<PreparedRow>, SourceError> {
        self.with(|lib| lib.prepared_data(name, levels_key))
            .map_err(SourceError::other)
    }

    fn stored_stamp(
        &self,
        name: &str,
        levels_key: u8,
    ) -> Result<Option<(u32, String)>, SourceError> {
        self.with(|lib| lib.prepared_stamp(name, levels_key))
            .map_err(SourceError::other)
    }

    fn store_preparation(
        &self,
        name: &str,
        levels_key: u8,
        row: &PreparedRow,
    ) -> Result<(), SourceError> {
        self.with(|lib| lib.store_prepared_data(name, levels_key, row))
            .map_err(SourceError::other)
    }
}

/// Per record, its descriptor; missing or stale ones computed and stored.
/// A model whose descriptor cannot be had ranks by size only (said once, as a warning).
fn shapes_from_library(
    library: &Library,
    records: &[ModelRecord],
) -> Result<Vec<Option<ShapeDescriptor>>, scan2twin_library::Error> {
    let stored: BTreeMap<String, Result<ShapeDescriptor, String>> =
        library.descriptors()?.into_iter().collect();
    let mut computed = 0;
    let shapes = records
        .iter()
        .map(|r| match stored.get(&r.name) {
            Some(Ok(d)) => Some(*d),
            found => {
                let why = match found {
                    Some(Err(why)) => why.as_str(),
                    _ => "no stored descriptor",
                };
                let d = compute(library, r);
                match &d {
                    Ok(d) => {
                        computed += 1;
                        tracing::debug!(model = %r.name, why, "shape descriptor computed from samples");
                        if let Err(e) = library.store_descriptor(&r.name, d) {
                            tracing::warn!(model = %r.name, problem = %e, "shape descriptor not stored; computed again next start");
                        }
                    }
                    Err(e) => {
                        tracing::warn!(model = %r.name, problem = %e, "no shape descriptor: ranked by size only");
                    }
                }
                d.ok()
            }
        })
        .collect();
    if computed > 0 {
        tracing::info!(
            computed,
            models = records.len(),
            "shape descriptors computed for models imported without one"
        );
    }
    Ok(shapes)
}

/// Why a model's descriptor could not be computed.
#[derive(Debug, thiserror::Error)]
enum DescriptorError {
    #[error(transparent)]
    Library(#[from] scan2twin_library::Error),
    #[error("it has no stored samples")]
    NoSamples,
}

/// The descriptor of a record from its finest stored samples (as import makes it).
fn compute(library: &Library, r: &ModelRecord) -> Result<ShapeDescriptor, DescriptorError> {
    let spacing = library
        .sample_spacings_m(r.name.as_str())?
        .first()
        .copied()
        .ok_or(DescriptorError::NoSamples)?;
    let samples = library.samples(r.name.as_str(), spacing)?;
    Ok(ShapeDescriptor::of_points(&samples.points, r.bounds.min[2]))
}

#[cfg(test)]
mod tests {
    use super::bank_from_library;
    use scan2twin_geom::model::descriptor::ShapeDescriptor;
    use scan2twin_library::{ImportSettings, Library};

    type Stored = Vec<(String, Result<ShapeDescriptor, String>)>;

    fn bank_shapes(db: &std::path::Path) -> Vec<(String, Option<ShapeDescriptor>)> {
        let bank = bank_from_library(Library::open(db).unwrap()).unwrap();
        let names = bank.entries().iter().map(|e| e.name.clone());
        let mut out: Vec<_> = names.zip(bank.shapes().iter().copied()).collect();
        out.sort_by(|a, b| a.0.cmp(&b.0));
        out
    }

    fn sql(db: &std::path::Path, batch: &str) {
        rusqlite::Connection::open(db)
            .unwrap()
            .execute_batch(batch)
            .unwrap();
    }

    /// A catalogue written before descriptors existed (schema 3: migration 4
    /// only adds the descriptors table) opens, migrates, and gets every
    /// model's descriptor computed once and stored; one of another format is
    /// reported as such and recomputed, not used.
    #[test]
    fn a_catalogue_from_before_descriptors_gets_them_once_and_stale_ones_are_recomputed() {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("library.sqlite");
        let mut files = Vec::new();
        for (name, mesh) in [
            ("rack", scan2twin_geom::mesh::parametric::rack()),
            ("bench", scan2twin_geom::mesh::parametric::workbench()),
        ] {
            let file = dir.path().join(format!("{name}.stl"));
            scan2twin_geom::mesh::stl_write::write_stl(&file, &mesh).unwrap();
            files.push(file);
        }
        let mut lib = Library::open(&db).unwrap();
        for o in lib.import(&files, &ImportSettings::default(), |_| {}) {
            o.result.unwrap();
        }
        let fresh: Stored = lib.descriptors().unwrap();
        assert_eq!(fresh.len(), 2);
        let want: Vec<_> = fresh
            .iter()
            .map(|(n, d)| (n.clone(), Some(*d.as_ref().unwrap())))
            .collect();
        drop(lib);

        sql(&db, "DROP TABLE descriptors; PRAGMA user_version = 3;");
        let lib = Library::open(&db).unwrap();
        let found: i64 = rusqlite::Connection::open(&db)
            .unwrap()
            .pragma_query_value(None, "user_version", |r| r.get(0))
            .unwrap();
        assert_eq!(found, scan2twin_library::migrations::latest_version());
        let missing: Stored = lib.descriptors().unwrap();
        assert!(
            missing
                .iter()
                .all(|(_, d)| d.as_ref().is_err_and(|e| e.contains("no stored"))),
            "{missing:?}"
        );
        drop(lib);
        assert_eq!(bank_shapes(&db), want);
        let stored: Stored = Library::open(&db).unwrap().descriptors().unwrap();
        assert_eq!(stored, fresh);

        sql(&db, "UPDATE descriptors SET format = 1, data = x'00';");
        let stale: Stored = Library::open(&db).unwrap().descriptors().unwrap();
        assert!(
            stale
                .iter()
                .all(|(_, d)| d.as_ref().is_err_and(|e| e.contains("format 1"))),
            "{stale:?}"
        );
        assert_eq!(bank_shapes(&db), want);
        let stored: Stored = Library::open(&db).unwrap().descriptors().unwrap();
        assert_eq!(stored, fresh);
    }
}
