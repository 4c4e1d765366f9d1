//! The candidate models of a registration run, prepared once.
//!
//! A [`ModelEntry`] is what the library says about one model's size and
//! footprint; its precomputed surface samples come from a [`SampleSource`] only
//! when the model becomes a candidate. The [`ModelBank`] turns each candidate into
//! voxel pyramids with KD-trees on first use and keeps them, so every region and
//! every hypothesis reuses the same trees ("build each KD-tree once"). A source
//! that keeps preparations (the library) is asked for a stored one first, and
//! given every one built ([`super::stored`]): `library import` prepares each
//! model once ([`ModelBank::prepare_all`]), so a bank opened later only reads them.

use std::collections::BTreeMap;
use std::sync::atomic::AtomicUsize;
use std::sync::{Arc, Mutex};

use super::descriptor::{describe, Descriptor};
use super::features::{FeatureIndex, Fpfh, FpfhParams};
pub use super::prepared::Levels;
use super::prepared::{PreparedCloud, Pyramid};
mod preparing;
mod shapes;

pub use super::sources::{MemorySamples, ModelSamples, SampleSource, SourceError};
pub use preparing::{PreparationCounts, PrepareError};
use scan2twin_geom::model::descriptor::ShapeDescriptor;
use scan2twin_geom::model::ModelRecord;

/// What registration needs to know about a library model (model frame, metres, z up).
#[derive(Debug, Clone)]
pub struct ModelEntry {
    pub name: String,
    /// Footprint length ≥ width, and height, metres.
    pub length_m: f64,
    pub width_m: f64,
    pub height_m: f64,
    /// Direction of the footprint's length side from +x, degrees.
    pub footprint_yaw_deg: f64,
    /// Bounds in the model frame.
    pub min: [f64; 3],
    pub max: [f64; 3],
    /// A point-cloud model (a scanned object): it shows only the sides it was
    /// scanned from, so scoring does not count what it never saw against it.
    pub partial: bool,
}

impl ModelEntry {
    /// The entry for a library record.
    pub fn from_record(r: &ModelRecord) -> ModelEntry {
        ModelEntry {
            name: r.name.clone(),
            length_m: r.length_m,
            width_m: r.width_m,
            height_m: r.height_m,
            footprint_yaw_deg: r.footprint_yaw_deg,
            min: r.bounds.min,
            max: r.bounds.max,
            partial: r.triangles == 0,
        }
    }
}

impl ModelEntry {
    /// What scoring needs to know of a partial model: its bounds (module doc of
    /// [`super::score`]); `None` for a mesh.
    pub fn partial_bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        self.partial.then_some((self.min, self.max))
    }

    /// Diagonal of the model's box, metres.
    pub fn diagonal_m(&self) -> f64 {
        (self.length_m.powi(2) + self.width_m.powi(2) + self.height_m.powi(2)).sqrt()
    }

    /// Centre of the model's box in its own frame, metres.
    pub fn box_centre_m(&self) -> [f64; 3] {
        std::array::from_fn(|k| 0.5 * (self.min[k] + self.max[k]))
    }
}

/// A model prepared at one set of levels.
#[derive(Debug)]
pub struct PreparedModel {
    pub entry: Arc<ModelEntry>,
    pub levels: Levels,
    /// One level per voxel size of `levels`.
    pub pyramid: Pyramid,
    /// FPFH of the coarse level, for RANSAC hypotheses.
    pub features: Vec<Fpfh>,
    /// Their KD-tree, built once for every region they are matched against.
    pub feature_index: FeatureIndex,
    /// The upright footprint rectangle and height of the coarse level (model
    /// frame, standing on the model's base): the footprint hypotheses' anchor.
    pub footprint: Descriptor,
}

impl PreparedModel {
    fn new(entry: Arc<ModelEntry>, levels: Levels, pyramid: Pyramid, features: Vec<Fpfh>) -> Self {
        let footprint = describe(
            pyramid.levels.first().map_or(&[][..], |l| &l.points),
            entry.min[2],
        );
        PreparedModel {
            feature_index: FeatureIndex::build(&features),
            entry,
            levels,
            pyramid,
            features,
            footprint,
        }
    }
}

/// All models of a run; samples are loaded and pyramids built lazily, then cached.
pub struct ModelBank {
    entries: Vec<Arc<ModelEntry>>,
    /// Per entry: a candidate for new regions. Retired versions are kept so
    /// facilities placed with them are still tracked, but are never proposed.
    in_service: Vec<bool>,
    source: Box<dyn SampleSource>,
    /// Per entry: its stored shape descriptor, read for every model when the
    /// bank opens (one query); `None` ranks by size only.
    shapes: Vec<Option<ShapeDescriptor>>,
    prepared: Mutex<BTreeMap<(usize, u8), Arc<PreparedModel>>>,
    /// Models whose samples could not be had, with why: said once, not retried.
    unusable: Mutex<BTreeMap<usize, Unusable>>,
    /// Per entry, once asked: its turn symmetry (degrees), if any.
    symmetry: Mutex<BTreeMap<usize, Option<f64>>>,
    /// [`PreparationCounts`]: loaded, computed, stale.
    counts: [AtomicUsize; 3],
}

/// A model that cannot be registered: its samples are missing or unreadable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("model {model} cannot be used: {reason}")]
pub struct Unusable {
    pub model: String,
    pub reason: String,
}

impl std::fmt::Debug for ModelBank {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ModelBank")
            .field("entries", &self.entries.len())
            .finish()
    }
}

impl ModelBank {
    pub fn new(entries: Vec<ModelEntry>, source: Box<dyn SampleSource>) -> Self {
        ModelBank {
            in_service: vec![true; entries.len()],
            shapes: vec![None; entries.len()],
            entries: entries.into_iter().map(Arc::new).collect(),
            source,
            prepared: Mutex::new(BTreeMap::new()),
            unusable: Mutex::new(BTreeMap::new()),
            symmetry: Mutex::new(BTreeMap::new()),
            counts: Default::default(),
        }
    }

    /// The bank with which entries may be proposed for new regions (`false`:
    /// a retired version, tracked but never proposed), one flag per entry.
    pub fn with_in_service(mut self, in_service: Vec<bool>) -> Self {
        self.in_service = in_service;
        self
    }

    /// The bank with each entry's stored shape descriptor (`None`: ranked by size only).
    pub fn with_shapes(mut self, shapes: Vec<Option<ShapeDescriptor>>) -> Self {
        self.shapes = shapes;
        self
    }

    /// Whether entry `index` may be proposed for a new region (not a retired version).
    pub fn in_service(&self, index: usize) -> bool {
        self.in_service.get(index).copied().unwrap_or(false)
    }

    pub fn entries(&self) -> &[Arc<ModelEntry>] {
        &self.entries
    }

    /// Per entry, its shape descriptor when known (see [`shapes`]).
    pub fn shapes(&self) -> &[Option<ShapeDescriptor>] {
        &self.shapes
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Model `index` prepared at `levels` (read from the source's stored
    /// preparation, else built from samples and stored, on first request), or
    /// why it cannot be: the first failure is logged as a warning and
    /// remembered, so a broken model is said once and every caller can say why
    /// it was skipped.
    pub fn prepared(&self, index: usize, levels: Levels) -> Result<Arc<PreparedModel>, Unusable> {
        let key = (index, levels.key);
        if let Some(p) = self
            .prepared
            .lock()
            .map(|m| m.get(&key).cloned())
            .ok()
            .flatten()
        {
            return Ok(p);
        }
        let entry = self.entries.get(index).cloned().ok_or_else(|| Unusable {
            model: format!("#{index}"),
            reason: "no such entry in the model bank".into(),
        })?;
        if let Some(known) = self
            .unusable
            .lock()
            .ok()
            .and_then(|m| m.get(&index).cloned())
        {
            return Err(known);
        }
        let prepared = match self.prepare(&entry, levels) {
            Ok(p) => Arc::new(p),
            Err(e) => {
                let why = Unusable {
                    model: entry.name.clone(),
                    reason: e.to_string(),
                };
                tracing::warn!(model = %entry.name, problem = %why.reason, "model skipped as a candidate and for tracking");
                if let Ok(mut m) = self.unusable.lock() {
                    m.insert(index, why.clone());
                }
                return Err(why);
            }
        };
        if let Ok(mut m) = self.prepared.lock() {
            m.entry(key).or_insert_with(|| prepared.clone());
        }
        Ok(prepared)
    }

    /// Prepares every model at the levels its own size gives (those tracking
    /// and machine-sized regions use), in parallel; what `library import` and
    /// the daemon's warm-up run. Returns how many models could be prepared.
    pub fn prepare_all(&self) -> usize {
        use rayon::prelude::*;
        (0..self.entries.len())
            .into_par_iter()
            .filter(|&i| {
                let levels = Levels::for_size(self.entries[i].diagonal_m());
                self.prepared(i, levels).is_ok()
            })
            .count()
    }

    /// The turn (degrees) about the vertical axis through entry `index`'s box
    /// centre that leaves its surface the same within 1 % of its diagonal (5 mm
    /// to 2 cm), measured on its prepared samples and remembered; `None` when
    /// only a full turn does, or the model cannot be prepared.
    pub fn turn_symmetry_deg(&self, index: usize) -> Option<f64> {
        if let Some(known) = self
            .symmetry
            .lock()
            .ok()
            .and_then(|m| m.get(&index).copied())
        {
            return known;
        }
        let entry = self.entries.get(index)?.clone();
        let model = self
            .prepared(index, Levels::for_size(entry.diagonal_m()))
            .ok()?;
        let centre = entry.box_centre_m();
        let tolerance_m = (0.01 * entry.diagonal_m()).clamp(0.005, 0.02);
        let found = super::symmetry::turn_symmetry_deg(
            &model.pyramid.levels[1],
            &model.pyramid.levels[2],
            centre,
            tolerance_m,
        );
        if let Ok(mut m) = self.symmetry.lock() {
            m.insert(index, found);
        }
        found
    }
}

/// FPFH on the coarse level with a radius of five of its voxels (Open3D's
/// tutorial ratio, which the paper follows): features only have to propose
/// hypotheses, and the coarse level keeps them cheap.
pub fn fpfh_params(levels: Levels) -> FpfhParams {
    FpfhParams {
        radius_m: levels.voxels_m[0] * 5.0,
        max_neighbours: 100,
    }
}

/// The level used for scoring (the finest).
pub fn finest(p: &Pyramid) -> Option<&PreparedCloud> {
    p.levels.last()
}
