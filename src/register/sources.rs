//! Where a [`super::bank::ModelBank`] gets a model's surface samples — and,
//! when the source keeps them, its stored preparations ([`super::stored`]):
//! the model library, or memory in tests.

use std::collections::BTreeMap;
use std::sync::Mutex;

use crate::library::{Library, PreparedRow};

/// Surface samples of a model (model frame), with normals for meshes.
#[derive(Debug, Clone, Default)]
pub struct ModelSamples {
    pub points: Vec<[f32; 3]>,
    pub normals: Option<Vec<[f32; 3]>>,
}

/// Where a bank gets a model's samples from: the library, or memory in tests.
pub trait SampleSource: Send + Sync {
    /// The densest stored samples of `name`; an error message naming the model otherwise.
    fn samples(&self, name: &str) -> Result<ModelSamples, String>;

    /// Whether the source keeps preparations ([`SampleSource::store_preparation`]).
    fn keeps_preparations(&self) -> bool {
        false
    }

    /// What identifies the samples of `name` (the model file's hash, the
    /// spacing): stored with a preparation, so re-sampled models are prepared
    /// again. Empty for sources that keep no preparations.
    fn identity(&self, _name: &str) -> Result<String, String> {
        Ok(String::new())
    }

    /// The stored preparation of `name` at `levels_key`; `None` when there is
    /// none, or the source keeps none.
    fn stored_preparation(
        &self,
        _name: &str,
        _levels_key: u8,
    ) -> Result<Option<PreparedRow>, String> {
        Ok(None)
    }

    /// The format and parameters of the stored preparation of `name` at
    /// `levels_key`, without reading its data.
    fn stored_stamp(&self, _name: &str, _levels_key: u8) -> Result<Option<(u32, String)>, String> {
        Ok(None)
    }

    /// Keeps a preparation for the next start; a source that keeps none ignores it.
    fn store_preparation(
        &self,
        _name: &str,
        _levels_key: u8,
        _row: &PreparedRow,
    ) -> Result<(), String> {
        Ok(())
    }
}

/// Samples held in memory, by model name.
#[derive(Debug, Default)]
pub struct MemorySamples(pub BTreeMap<String, ModelSamples>);

impl SampleSource for MemorySamples {
    fn samples(&self, name: &str) -> Result<ModelSamples, String> {
        self.0
            .get(name)
            .cloned()
            .ok_or_else(|| format!("no samples for model {name:?}"))
    }
}

/// Samples from the model library (its finest stored spacing), and the
/// preparations stored beside them.
pub struct LibrarySamples(pub Mutex<Library>);

impl LibrarySamples {
    fn with<T>(&self, f: impl FnOnce(&Library) -> crate::library::Result<T>) -> Result<T, String> {
        let lib = self
            .0
            .lock()
            .map_err(|_| "library lock poisoned".to_string())?;
        f(&lib).map_err(|e| e.to_string())
    }
}

/// The finest spacing stored for `name`.
fn finest_spacing_m(lib: &Library, name: &str) -> crate::library::Result<Option<f64>> {
    Ok(lib.sample_spacings_m(name)?.first().copied())
}

impl SampleSource for LibrarySamples {
    fn keeps_preparations(&self) -> bool {
        true
    }

    fn samples(&self, name: &str) -> Result<ModelSamples, String> {
        let found = self.with(|lib| {
            let Some(finest) = finest_spacing_m(lib, name)? else {
                return Ok(None);
            };
            lib.samples(name, finest).map(Some)
        })?;
        let s = found.ok_or_else(|| format!("model {name:?} has no stored samples"))?;
        Ok(ModelSamples {
            points: s.points,
            normals: s.normals,
        })
    }

    fn identity(&self, name: &str) -> Result<String, String> {
        self.with(|lib| {
            let sha256 = lib.get(name)?.sha256;
            let spacing_um =
                finest_spacing_m(lib, name)?.map_or(0, crate::library::samples::spacing_key_um);
            Ok(format!("sha256={sha256} spacing_um={spacing_um}"))
        })
    }

    fn stored_preparation(
        &self,
        name: &str,
        levels_key: u8,
    ) -> Result<Option<PreparedRow>, String> {
        self.with(|lib| lib.prepared_data(name, levels_key))
    }

    fn stored_stamp(&self, name: &str, levels_key: u8) -> Result<Option<(u32, String)>, String> {
        self.with(|lib| lib.prepared_stamp(name, levels_key))
    }

    fn store_preparation(
        &self,
        name: &str,
        levels_key: u8,
        row: &PreparedRow,
    ) -> Result<(), String> {
        self.with(|lib| lib.store_prepared_data(name, levels_key, row))
    }
}
