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
