//! Files already in the catalogue: a SHA-256 that is catalogued is normally
//! reported as already present; with [`ImportSettings::force`] the file is read
//! again (another unit or up axis) and replaces its entry under the same name.
//! Without it, a unit that differs from the stored one is said, not ignored.

use std::collections::BTreeMap;
use std::path::Path;

use super::catalogue::{normalise_tags, Library, ModelKey, NewVersion};
use super::error::Result;
use super::import::{ImportSettings, ImportStatus, Imported};
use super::record::ModelRecord;
use crate::mesh::{read_model, ImportOptions};

impl Library {
    /// Reads `path` again and puts it in place of `existing` (same name and
    /// version; its tags and attributes kept, the given ones added). The file
    /// is read before anything is removed, so a file that fails keeps its entry.
    pub(crate) fn reimport(
        &mut self,
        path: &Path,
        sha256: &str,
        existing: ModelRecord,
        settings: &ImportSettings,
    ) -> Result<Imported> {
        let model = read_model(
            path,
            &ImportOptions {
                unit: settings.unit,
                up: settings.up,
            },
        )?;
        let mut tags = existing.tags.clone();
        tags.extend(settings.tags.iter().cloned());
        let tags = normalise_tags(&tags)?;
        let mut attributes: BTreeMap<String, String> = existing.attributes.clone();
        attributes.extend(super::attributes::normalise(&settings.attributes)?);
        let family = self
            .family_of(existing.id)?
            .unwrap_or_else(|| existing.name.clone());
        let removed = self.remove(ModelKey::Id(existing.id))?;
        let version = NewVersion {
            number: removed.version,
            family,
        };
        let mut imported = self.store(
            path,
            sha256,
            model,
            &tags,
            &attributes,
            Some((removed.name.clone(), version)),
        )?;
        imported.status = ImportStatus::Replaced;
        tracing::info!(file = %path.display(), model = %removed.name, unit = %imported.model.unit, "re-imported");
        Ok(imported)
    }

    fn family_of(&self, id: i64) -> Result<Option<String>> {
        self.conn
            .query_row("SELECT family FROM models WHERE id = ?1", [id], |r| {
                r.get::<_, Option<String>>(0)
            })
            .map_err(|e| self.sql_err(e))
    }
}

/// Says so when a file already catalogued is imported with another unit than
/// the one stored (the stored one stays; `force` re-reads the file).
pub(crate) fn warn_if_unit_differs(path: &Path, existing: &ModelRecord, settings: &ImportSettings) {
    let Some(unit) = settings.unit else {
        return;
    };
    if (unit.metres() - existing.unit_m).abs() > 1e-9 * existing.unit_m.abs() {
        tracing::warn!(
            "{}: already in the library as {:?} (id {}) with unit {}; unit {} not applied (re-import with --force to read it again)",
            path.display(),
            existing.name,
            existing.id,
            existing.unit,
            unit.as_str()
        );
    }
}

/// The largest extent a model may have before its unit is suspect, metres.
pub const MAX_PLAUSIBLE_EXTENT_M: f64 = 100.0;
/// The smallest largest extent a model may have before its unit is suspect, metres.
pub const MIN_PLAUSIBLE_EXTENT_M: f64 = 0.005;

/// Warns when a model comes out absurdly large or small: a factory object
/// between 5 mm and 100 m across, else its unit is probably wrong.
pub(crate) fn warn_if_implausible_size(path: &Path, extent_m: [f64; 3], unit: &str) {
    let largest_m = extent_m.iter().copied().fold(0.0_f64, f64::max);
    if !largest_m.is_finite() {
        return;
    }
    let hint = if largest_m > MAX_PLAUSIBLE_EXTENT_M {
        "larger than any factory object"
    } else if largest_m < MIN_PLAUSIBLE_EXTENT_M {
        "smaller than any factory object"
    } else {
        return;
    };
    tracing::warn!(
        "{}: the model is {largest_m:.4} m across with unit {unit}, {hint}: the unit is probably wrong (give --unit mm|cm|m|in|ft)",
        path.display()
    );
}
