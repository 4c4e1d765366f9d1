//! How the bank gets a model prepared: a current stored preparation read
//! from the source, else one built from samples and given to the source to
//! keep ([`crate::fit::stored`]), with counts of which happened.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use super::{fpfh_params, Levels, ModelBank, ModelEntry, PreparedModel};
use crate::fit::features::fpfh;
use crate::fit::prepared::{PrepareParams, Pyramid};
use crate::fit::sources::SourceError;
use crate::fit::stored::{self, DecodeError};
use scan2twin_geom::cloud::normals::NormalParams;
use scan2twin_geom::model::PreparedRow;

/// Why a model cannot be prepared: said as the reason it is set aside.
#[derive(Debug, thiserror::Error)]
pub enum PrepareError {
    /// The source gave no points.
    #[error("it has no surface samples")]
    NoSamples,
    /// The source could not give the samples.
    #[error("its samples could not be loaded ({0})")]
    Samples(SourceError),
    /// What was stored does not decode.
    #[error("its preparation does not read back ({0})")]
    ReadBack(DecodeError),
}

/// How a bank's models were prepared: what [`ModelBank::preparation_counts`] says.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PreparationCounts {
    /// Read from the source's stored preparations.
    pub loaded: usize,
    /// Built from samples (and stored, when the source keeps preparations).
    pub computed: usize,
    /// Stored preparations found but not used: another format or parameters,
    /// or unreadable (each of those was then computed).
    pub stale: usize,
}

impl ModelBank {
    /// Makes sure the source holds a current preparation of every model at
    /// the levels its own size gives and one step coarser and finer
    /// ([`Levels::stored_for_size`]), building (in parallel) and storing only
    /// those it lacks or holds stale: what `library import` runs, so a bank
    /// opened later reads them. Stored ones are checked, not read. Returns
    /// how many models now have all of them; [`ModelBank::preparation_counts`] says
    /// how many were built.
    pub fn store_preparations(&self) -> usize {
        use rayon::prelude::*;
        if !self.source.keeps_preparations() {
            return 0;
        }
        let jobs: Vec<(usize, Levels)> = (0..self.entries.len())
            .flat_map(|i| {
                Levels::stored_for_size(self.entries[i].diagonal_m())
                    .into_iter()
                    .map(move |l| (i, l))
            })
            .collect();
        let ready: Vec<(usize, bool)> = jobs
            .into_par_iter()
            .map(|(i, levels)| {
                let entry = &self.entries[i];
                let current = self.params_text(entry, levels).is_some_and(|params| {
                    matches!(
                        self.source.stored_stamp(&entry.name, levels.key),
                        Ok(Some((format, p))) if format == stored::FORMAT_VERSION && p == params
                    )
                });
                // Built here for storing only: not kept in this bank's memory.
                let built = current
                    || match self.prepare(entry, levels) {
                        Ok(_) => true,
                        Err(e) => {
                            tracing::warn!(model = %entry.name, problem = %e, "no registration preparation stored");
                            false
                        }
                    };
                (i, built)
            })
            .collect();
        (0..self.entries.len())
            .filter(|&i| ready.iter().filter(|r| r.0 == i).all(|r| r.1))
            .count()
    }

    /// What a preparation of `entry` at `levels` is stored with; `None` when
    /// the source keeps none (or cannot say what identifies the samples).
    fn params_text(&self, entry: &ModelEntry, levels: Levels) -> Option<String> {
        if !self.source.keeps_preparations() {
            return None;
        }
        match self.source.identity(&entry.name) {
            Ok(id) => Some(stored::params_text(
                &levels,
                &PrepareParams::default(),
                &fpfh_params(levels),
                &id,
            )),
            Err(e) => {
                tracing::warn!(model = %entry.name, problem = %e, "stored preparations not consulted");
                None
            }
        }
    }

    /// How this bank's models were prepared so far.
    pub fn preparation_counts(&self) -> PreparationCounts {
        let get = |c: &AtomicUsize| c.load(Ordering::Relaxed);
        PreparationCounts {
            loaded: get(&self.counts[0]),
            computed: get(&self.counts[1]),
            stale: get(&self.counts[2]),
        }
    }

    /// The stored preparation of `entry` when the source keeps one made by
    /// this code with these parameters; else built from samples and stored.
    /// The error says why the model's samples cannot be had.
    pub(super) fn prepare(
        &self,
        entry: &Arc<ModelEntry>,
        levels: Levels,
    ) -> Result<PreparedModel, PrepareError> {
        let (prep, fp) = (PrepareParams::default(), fpfh_params(levels));
        let params = self.params_text(entry, levels);
        if let Some(params) = &params {
            if let Some(p) = self.load(entry, levels, params) {
                return Ok(p);
            }
        }
        let started = std::time::Instant::now();
        let samples = match self.source.samples(&entry.name) {
            Ok(s) if !s.points.is_empty() => s,
            Ok(_) => return Err(PrepareError::NoSamples),
            Err(e) => return Err(PrepareError::Samples(e)),
        };
        // A point model's normals are estimated: outward from its centre, as
        // a scanner facing the object orients a region's.
        let prep = match samples.normals {
            Some(_) => prep,
            None => PrepareParams {
                normals: NormalParams {
                    outward_from: Some(centroid(&samples.points)),
                    ..prep.normals
                },
                ..prep
            },
        };
        let pyramid = Pyramid::build(
            &samples.points,
            samples.normals.as_deref(),
            &levels.voxels_m,
            &prep,
        );
        let features = fpfh(&pyramid.levels[0], &fp);
        self.counts[1].fetch_add(1, Ordering::Relaxed);
        tracing::debug!(
            model = %entry.name,
            samples = samples.points.len(),
            levels = ?pyramid.levels.iter().map(|l| l.len()).collect::<Vec<_>>(),
            secs = started.elapsed().as_secs_f64(),
            "prepared model"
        );
        let Some(params) = params else {
            return Ok(PreparedModel::new(entry.clone(), levels, pyramid, features));
        };
        let row = PreparedRow {
            format: stored::FORMAT_VERSION,
            params,
            data: stored::encode(&pyramid, &features),
        };
        if let Err(e) = self.source.store_preparation(&entry.name, levels.key, &row) {
            tracing::warn!(model = %entry.name, problem = %e, "preparation not stored; the next start prepares it again");
        }
        // What is stored is quantised: registering with what a later start
        // reads keeps the first run's result the same as every later one's.
        let (pyramid, features) = stored::decode(&row.data).map_err(PrepareError::ReadBack)?;
        Ok(PreparedModel::new(entry.clone(), levels, pyramid, features))
    }

    /// The source's stored preparation, if it was made by this code with
    /// `params`; one that was not is said (and counted) as stale.
    fn load(&self, entry: &Arc<ModelEntry>, levels: Levels, params: &str) -> Option<PreparedModel> {
        let started = std::time::Instant::now();
        let row = match self.source.stored_preparation(&entry.name, levels.key) {
            Ok(row) => row?,
            Err(e) => {
                tracing::warn!(model = %entry.name, problem = %e, "stored preparation unreadable; prepared again");
                return None;
            }
        };
        if row.format != stored::FORMAT_VERSION || row.params != params {
            self.counts[2].fetch_add(1, Ordering::Relaxed);
            tracing::info!(
                model = %entry.name,
                stored_format = row.format,
                format = stored::FORMAT_VERSION,
                same_params = row.params == params,
                "stored preparation was made by other code or parameters; prepared again"
            );
            return None;
        }
        match stored::decode(&row.data) {
            Ok((pyramid, features)) => {
                self.counts[0].fetch_add(1, Ordering::Relaxed);
                tracing::debug!(model = %entry.name, bytes = row.data.len(), secs = started.elapsed().as_secs_f64(), "stored preparation read");
                Some(PreparedModel::new(entry.clone(), levels, pyramid, features))
            }
            Err(e) => {
                self.counts[2].fetch_add(1, Ordering::Relaxed);
                tracing::warn!(model = %entry.name, problem = %e, "stored preparation unreadable; prepared again");
                None
            }
        }
    }
}

/// The mean of `points` (zero for none).
fn centroid(points: &[[f32; 3]]) -> [f32; 3] {
    let n = points.len().max(1) as f64;
    let mut sum = [0.0f64; 3];
    for p in points {
        for k in 0..3 {
            sum[k] += p[k] as f64;
        }
    }
    sum.map(|v| (v / n) as f32)
}
