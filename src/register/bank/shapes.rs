//! The bank's shape descriptors ([`crate::library::descriptor`]): every
//! model's read from the catalogue in one query when the bank opens — the
//! only per-model cost a registration run pays for the whole library. A model
//! imported before descriptors existed, or with one of another format, gets
//! one computed from its samples and stored, once.

use std::collections::BTreeMap;

use super::ModelBank;
use crate::library::descriptor::ShapeDescriptor;
use crate::library::{Library, ModelRecord};

/// Per record, its descriptor; missing or stale ones computed and stored.
/// A model whose descriptor cannot be had ranks by size only (said once, as a warning).
pub(super) fn from_library(
    library: &Library,
    records: &[ModelRecord],
) -> Result<Vec<Option<ShapeDescriptor>>, crate::library::Error> {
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

/// The descriptor of a record from its finest stored samples (as import makes it).
fn compute(library: &Library, r: &ModelRecord) -> Result<ShapeDescriptor, String> {
    let spacing = library
        .sample_spacings_m(r.name.as_str())
        .map_err(|e| e.to_string())?
        .first()
        .copied()
        .ok_or("it has no stored samples")?;
    let samples = library
        .samples(r.name.as_str(), spacing)
        .map_err(|e| e.to_string())?;
    Ok(ShapeDescriptor::of_points(&samples.points, r.bounds.min[2]))
}

impl ModelBank {
    /// Computes every entry's descriptor from the source's samples: for
    /// banks over memory (tests); a library bank reads them stored.
    pub fn with_shapes_from_samples(mut self) -> ModelBank {
        self.shapes = self
            .entries
            .iter()
            .map(|e| {
                let s = self.source.samples(&e.name).ok()?;
                Some(ShapeDescriptor::of_points(&s.points, e.min[2]))
            })
            .collect();
        self
    }
}

#[cfg(test)]
mod tests {
    use crate::library::descriptor::ShapeDescriptor;
    use crate::library::{ImportSettings, Library};
    use crate::register::bank::ModelBank;

    type Stored = Vec<(String, Result<ShapeDescriptor, String>)>;

    fn bank_shapes(db: &std::path::Path) -> Vec<(String, Option<ShapeDescriptor>)> {
        let bank = ModelBank::from_library(Library::open(db).unwrap()).unwrap();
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
            ("rack", crate::mesh::parametric::rack()),
            ("bench", crate::mesh::parametric::workbench()),
        ] {
            let file = dir.path().join(format!("{name}.stl"));
            crate::mesh::stl_write::write_stl(&file, &mesh).unwrap();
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
        let found: i64 = lib
            .conn
            .pragma_query_value(None, "user_version", |r| r.get(0))
            .unwrap();
        assert_eq!(found, crate::library::migrations::latest_version());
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
