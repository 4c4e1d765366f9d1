//! Files already in the catalogue: a SHA-256 that is catalogued is normally
//! reported as already present; with [`ImportSettings::force`] the file is read
//! again (another unit or up axis) and replaces its entry under the same name.
//! Without it, a unit that differs from the stored one is said, not ignored.

use std::path::Path;

use super::catalogue::{Library, ModelKey, NewVersion};
use super::error::Result;
use super::import::Incoming;
use super::imported::{ImportStatus, Imported};
use super::record::ModelRecord;
use super::settings::ImportSettings;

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
        let model = settings.read_model(path)?;
        let (tags, attributes) = settings.tags_and_attributes_over(&existing)?;
        let family = self
            .family_of(existing.id)?
            .unwrap_or_else(|| existing.name.clone());
        let incoming = Incoming {
            path,
            sha256,
            model,
            tags: &tags,
            attributes: &attributes,
        };
        let (imported, removed) = self.replace(existing.id, family, incoming)?;
        tracing::info!(file = %path.display(), model = %removed.name, unit = %imported.model.unit, "re-imported");
        Ok(imported)
    }

    /// Removes the model `id` and stores `incoming` under its name and version
    /// number (in `family`); returns the new entry and the removed one.
    pub(crate) fn replace(
        &mut self,
        id: i64,
        family: String,
        incoming: Incoming<'_>,
    ) -> Result<(Imported, ModelRecord)> {
        let removed = self.remove(ModelKey::Id(id))?;
        let version = NewVersion {
            number: removed.version,
            family,
        };
        let mut imported = self.store(incoming, Some((removed.name.clone(), version)))?;
        imported.status = ImportStatus::Replaced;
        Ok((imported, removed))
    }

    fn family_of(&self, id: i64) -> Result<Option<String>> {
        let row = self.read(|c| {
            Ok(c.query_one(
                "SELECT family FROM models WHERE id = ?1",
                crate::sql::args![id],
            )?)
        })?;
        Ok(row.opt_text(0)?)
    }
}
