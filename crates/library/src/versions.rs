//! Versions: a changed file under a model's name never silently replaces a
//! model that layouts name.
//!
//! A model's *family* is the name of its first version (the file stem). When a
//! file arrives under a family that already has a model in service and its
//! bytes differ:
//!
//! - if a layout (current or history) names the model in service, the file
//!   becomes a new version named `stem@2`, `stem@3`, …; the old one is
//!   *retired* — kept with its file, samples and thumbnail so every layout that
//!   names it still resolves, but no longer a registration candidate and not in
//!   `list`/`filter`; its tags and attributes carry over (the new file's own win);
//! - if nothing names it, the new file replaces it under the same name.
//!
//! Whether a name is used is the twin store's knowledge, so the caller (the
//! daemon) passes it in.

use std::path::Path;

use super::catalogue::{Library, ModelKey, NewVersion};
use super::error::{Error, Result};
use super::import::{sha256_file, Incoming};
use super::imported::{ImportStatus, Imported};
use super::record::ModelRecord;
use super::settings::ImportSettings;
use super::sql::args;

/// The family a file belongs to: its stem.
fn family_of_file(path: &Path) -> Result<String> {
    path.file_stem()
        .and_then(|s| s.to_str())
        .filter(|s| !s.is_empty())
        .map(str::to_string)
        .ok_or_else(|| Error::BadModel {
            path: path.to_path_buf(),
            detail: "file name has no usable stem to name the model by".into(),
        })
}

/// What a versioned import did besides adding the model.
#[derive(Debug)]
pub struct VersionedImport {
    pub imported: Imported,
    /// The model it retired (new version) or removed (replaced), if any.
    pub previous: Option<ModelRecord>,
}

/// What removing a model did: `{"outcome": "removed"|"retired", <record>}`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Removal {
    pub outcome: RemovalOutcome,
    #[serde(flatten)]
    pub model: ModelRecord,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RemovalOutcome {
    /// Gone from the catalogue (no layout named it).
    Removed,
    /// Only past layouts name it: retired, kept so they still resolve.
    Retired,
}

impl Library {
    /// Removes a model unless layouts name it: refused ([`Error::InUse`], the
    /// facilities named) while the current layout places it, retired when only
    /// past layouts do, removed otherwise.
    pub fn remove_unless_used<'a>(
        &mut self,
        key: impl Into<ModelKey<'a>>,
        current_facilities: &[String],
        in_history: bool,
    ) -> Result<Removal> {
        let record = self.get(key)?;
        if !current_facilities.is_empty() {
            return Err(Error::InUse {
                model: record.name,
                facilities: current_facilities.to_vec(),
            });
        }
        if in_history {
            return Ok(Removal {
                outcome: RemovalOutcome::Retired,
                model: self.retire(ModelKey::Id(record.id))?,
            });
        }
        Ok(Removal {
            outcome: RemovalOutcome::Removed,
            model: self.remove(ModelKey::Id(record.id))?,
        })
    }

    /// The model in service of a family (`stem`), if any.
    pub fn current_of_family(&self, family: &str) -> Result<Option<ModelRecord>> {
        let row = self.read(|c| {
            Ok(c.query_opt(
                "SELECT id FROM models WHERE retired = 0 AND (family = ?1 OR (family IS NULL AND name = ?1))
                 ORDER BY version DESC LIMIT 1",
                args![family],
            )?)
        })?;
        row.map(|r| self.get(ModelKey::Id(r.int(0)?))).transpose()
    }

    /// Imports `path` under its stem as a family: new model, new version or
    /// replacement (see the module doc). `in_use(name)` says whether a layout
    /// names a model.
    pub fn import_versioned(
        &mut self,
        path: &Path,
        settings: &ImportSettings,
        in_use: &dyn Fn(&str) -> bool,
    ) -> Result<VersionedImport> {
        let family = family_of_file(path)?;
        let previous = self.current_of_family(&family)?;
        let Some(previous) = previous else {
            let imported = self.import_file(path, settings)?;
            return Ok(VersionedImport {
                imported,
                previous: None,
            });
        };
        let (tags, attributes) = settings.tags_and_attributes_over(&previous)?;
        let sha256 = sha256_file(path)?;
        if let Some(done) = self.already_present(&sha256, &settings.tags)? {
            return Ok(VersionedImport {
                imported: done,
                previous: None,
            });
        }
        let incoming = Incoming {
            path,
            sha256: &sha256,
            model: settings.read_model(path)?,
            tags: &tags,
            attributes: &attributes,
        };
        let (imported, previous) = if in_use(&previous.name) {
            self.add_version(family, previous, incoming)?
        } else {
            self.replace(previous.id, family, incoming)?
        };
        Ok(VersionedImport {
            imported,
            previous: Some(previous),
        })
    }

    /// Stores `incoming` as the next version of `family` (`stem@N`) and retires
    /// `previous`, superseded by it; returns the new entry and the retired one.
    fn add_version(
        &mut self,
        family: String,
        previous: ModelRecord,
        incoming: Incoming<'_>,
    ) -> Result<(Imported, ModelRecord)> {
        let number = self.last_version(&family)? + 1;
        let name = format!("{family}@{number}");
        let version = NewVersion {
            number,
            family: family.clone(),
        };
        let mut imported = self.store(incoming, Some((name.clone(), version)))?;
        self.change(|c| {
            Ok(c.execute(
                "UPDATE models SET retired = 1, superseded_by = ?2, family = ?3 WHERE id = ?1",
                args![previous.id, &name, &family],
            )?)
        })?;
        imported.status = ImportStatus::NewVersion;
        tracing::info!(model = %name, retired = %previous.name, "a changed file of a model in use became a new version");
        let previous = self.get(ModelKey::Id(previous.id))?;
        Ok((imported, previous))
    }

    /// The highest version number of a family (0 when it has none).
    fn last_version(&self, family: &str) -> Result<u32> {
        let n = self
            .read(|c| {
                Ok(c.query_one(
                    "SELECT COALESCE(MAX(version), 0) FROM models WHERE family = ?1 OR name = ?1",
                    args![family],
                )?)
            })?
            .int(0)?;
        Ok(n.clamp(0, u32::MAX as i64) as u32)
    }

    /// Retires a model: kept for the layouts that name it, no longer a candidate.
    pub fn retire<'a>(&mut self, key: impl Into<ModelKey<'a>>) -> Result<ModelRecord> {
        let id = self.get(key)?.id;
        self.change(|c| Ok(c.execute("UPDATE models SET retired = 1 WHERE id = ?1", args![id])?))?;
        self.get(ModelKey::Id(id))
    }
}

#[cfg(test)]
mod tests {
    use crate::testing::both::{on_both, Db};

    on_both!(a_changed_file_in_use_is_a_new_version_and_unused_ones_are_replaced);

    use super::*;
    use crate::catalogue::LibraryParams;
    use crate::SampleParams;

    fn stl(path: &Path, size: [f32; 3]) {
        let mesh = scan2twin_geom::mesh::primitives::corner_box(size);
        scan2twin_geom::mesh::stl_write::write_stl(path, &mesh).unwrap();
    }

    fn a_changed_file_in_use_is_a_new_version_and_unused_ones_are_replaced(db: &Db) {
        let dir = tempfile::tempdir().unwrap();
        let params = LibraryParams {
            samples: SampleParams {
                spacings_m: vec![0.1],
                ..Default::default()
            },
        };
        let mut lib = db.open(params);
        let (a, b, c) = (
            dir.path().join("a/press.stl"),
            dir.path().join("b/press.stl"),
            dir.path().join("c/press.stl"),
        );
        for (p, s) in [(&a, 1.0), (&b, 2.0), (&c, 3.0)] {
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            stl(p, [s, 1.0, 1.0]);
        }
        let settings = ImportSettings::default();
        let first = lib.import_versioned(&a, &settings, &|_| false).unwrap();
        assert_eq!(first.imported.model.name, "press");
        lib.set_attributes(
            "press",
            &[("layer".to_string(), Some("Press shop".to_string()))].into(),
        )
        .unwrap();
        // Unused: replaced in place, attributes kept.
        let second = lib.import_versioned(&b, &settings, &|_| false).unwrap();
        assert_eq!(second.imported.status, ImportStatus::Replaced);
        assert_eq!(second.imported.model.name, "press");
        assert!((second.imported.model.length_m - 2.0).abs() < 1e-6);
        assert_eq!(second.imported.model.attributes["layer"], "Press shop");
        // In use: a new version; the old one stays resolvable but retired.
        let third = lib
            .import_versioned(&c, &settings, &|n| n == "press")
            .unwrap();
        assert_eq!(third.imported.status, ImportStatus::NewVersion);
        assert_eq!(third.imported.model.name, "press@2");
        assert_eq!(third.imported.model.version, 2);
        assert_eq!(third.imported.model.attributes["layer"], "Press shop");
        let old = lib.get("press").unwrap();
        assert!(old.retired);
        assert_eq!(old.superseded_by.as_deref(), Some("press@2"));
        assert!((old.length_m - 2.0).abs() < 1e-6);
        let names: Vec<String> = lib.list().unwrap().into_iter().map(|m| m.name).collect();
        assert_eq!(names, ["press@2"]);
        assert_eq!(lib.list_all().unwrap().len(), 2);
        assert!(lib.samples("press", 0.1).is_ok());
    }
}
