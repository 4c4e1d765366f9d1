//! How to interpret the files of one import: unit, up axis, tags, attributes
//! and whether catalogued files are read again. The import, re-import,
//! versioned import and sidecar modules all take (or build) one.

use std::collections::BTreeMap;
use std::path::Path;

use scan2twin_geom::mesh::{read_model, ImportOptions, ModelFile};
use scan2twin_geom::units::{LengthUnit, UpAxis};

use super::catalogue::normalise_tags;
use super::error::Result;
use super::record::ModelRecord;

/// How to interpret the files of one import.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImportSettings {
    /// The files' length unit; `None`: what each file declares, else metres.
    pub unit: Option<LengthUnit>,
    /// The files' up axis; `None`: what each file declares, else z.
    pub up: Option<UpAxis>,
    /// Tags given to every imported model.
    pub tags: Vec<String>,
    /// Planner attributes given to every imported model (see [`super::attributes`]).
    pub attributes: BTreeMap<String, String>,
    /// Read files again that are already catalogued (another unit or up axis);
    /// each replaces its entry under the same name ([`super::reimport`]).
    pub force: bool,
}

impl ImportSettings {
    /// Reads the model file at `path` with these settings' unit and up axis.
    pub(crate) fn read_model(&self, path: &Path) -> Result<ModelFile> {
        Ok(read_model(
            path,
            &ImportOptions {
                unit: self.unit,
                up: self.up,
            },
        )?)
    }

    /// These settings' tags and attributes, checked and normalised.
    pub(crate) fn tags_and_attributes(&self) -> Result<(Vec<String>, BTreeMap<String, String>)> {
        let tags = normalise_tags(&self.tags)?;
        let attributes = super::attributes::normalise(&self.attributes)?;
        Ok((tags, attributes))
    }

    /// The tags and attributes of `existing` with these settings' added (the
    /// settings' attributes win key by key), checked and normalised.
    pub(crate) fn tags_and_attributes_over(
        &self,
        existing: &ModelRecord,
    ) -> Result<(Vec<String>, BTreeMap<String, String>)> {
        let mut tags = existing.tags.clone();
        tags.extend(self.tags.iter().cloned());
        let tags = normalise_tags(&tags)?;
        let mut attributes = existing.attributes.clone();
        attributes.extend(super::attributes::normalise(&self.attributes)?);
        Ok((tags, attributes))
    }
}
