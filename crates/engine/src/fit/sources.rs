//! Where a [`super::bank::ModelBank`] gets a model's surface samples — and,
//! when the source keeps them, its stored preparations ([`super::stored`]):
//! the model library (`scan2twin-twin` implements it over the SQLite
//! catalogue), or memory in tests.

use std::collections::BTreeMap;

use scan2twin_geom::model::PreparedRow;

/// Why a [`SampleSource`] could not answer.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    /// The source holds no samples of the model.
    #[error("no samples for model {0:?}")]
    NoSamples(String),
    /// The source's own failure (the library's), with its message.
    #[error(transparent)]
    Other(Box<dyn std::error::Error + Send + Sync>),
}

impl SourceError {
    /// The source's own failure `e`, said as `e` says it.
    pub fn other(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        SourceError::Other(Box::new(e))
    }
}

/// Surface samples of a model (model frame), with normals for meshes.
#[derive(Debug, Clone, Default)]
pub struct ModelSamples {
    pub points: Vec<[f32; 3]>,
    pub normals: Option<Vec<[f32; 3]>>,
}

/// Where a bank gets a model's samples from: the library, or memory in tests.
pub trait SampleSource: Send + Sync {
    /// The densest stored samples of `name`; an error naming the model otherwise.
    fn samples(&self, name: &str) -> Result<ModelSamples, SourceError>;

    /// Whether the source keeps preparations ([`SampleSource::store_preparation`]).
    fn keeps_preparations(&self) -> bool {
        false
    }

    /// What identifies the samples of `name` (the model file's hash, the
    /// spacing): stored with a preparation, so re-sampled models are prepared
    /// again. Empty for sources that keep no preparations.
    fn identity(&self, _name: &str) -> Result<String, SourceError> {
        Ok(String::new())
    }

    /// The stored preparation of `name` at `levels_key`; `None` when there is
    /// none, or the source keeps none.
    fn stored_preparation(
        &self,
        _name: &str,
        _levels_key: u8,
    ) -> Result<Option<PreparedRow>, SourceError> {
        Ok(None)
    }

    /// The format and parameters of the stored preparation of `name` at
    /// `levels_key`, without reading its data.
    fn stored_stamp(
        &self,
        _name: &str,
        _levels_key: u8,
    ) -> Result<Option<(u32, String)>, SourceError> {
        Ok(None)
    }

    /// Keeps a preparation for the next start; a source that keeps none ignores it.
    fn store_preparation(
        &self,
        _name: &str,
        _levels_key: u8,
        _row: &PreparedRow,
    ) -> Result<(), SourceError> {
        Ok(())
    }
}

/// Samples held in memory, by model name.
#[derive(Debug, Default)]
pub struct MemorySamples(pub BTreeMap<String, ModelSamples>);

impl SampleSource for MemorySamples {
    fn samples(&self, name: &str) -> Result<ModelSamples, SourceError> {
        self.0
            .get(name)
            .cloned()
            .ok_or_else(|| SourceError::NoSamples(name.to_string()))
    }
}
