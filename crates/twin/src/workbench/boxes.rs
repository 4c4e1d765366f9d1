//! One box of a scan registered against the library on demand: the paper's
//! region "drawn by two points" and a facility's re-registration
//! (`POST /regions`, `POST /facilities/{id}/register`).
//!
//! The box goes through the engine's own region registration (the same
//! candidates, coarse and fine stages and score as a first scan's regions), so
//! what a person is offered is what the pipeline would have placed. A filter
//! narrows the models: with one model the box is registered with that model
//! only (the CLI's `--model`); with several, they are tried whatever the size
//! preselection says and only they are answered. The candidates come back
//! ranked (score = fitness × coverage, then lower RMSE); nothing is stored.

use std::time::Instant;

use super::super::Twin;
use scan2twin_engine::register::pipeline::{
    register_regions, register_regions_with, RegionInput, RegionOutcome,
};
use scan2twin_engine::register::score::{decide, Fit, Verdict};
use scan2twin_geom::cloud::range_images::{self, RangeImages};
use scan2twin_geom::cloud::{Aabb, PointCloud};
use scan2twin_geom::layout::Pose;

/// What to register: a box and which models may stand in it.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxQuery {
    /// The box's id in logs and in the new facility's `region` (e.g. `W1`).
    pub id: String,
    /// Two opposite corners in any order, metres, site frame.
    pub corners: [[f64; 3]; 2],
    /// The only models that may be answered (library names); `None`: every
    /// model the size preselection proposes. One name registers with it only.
    pub models: Option<Vec<String>>,
    /// Relative size tolerance of the preselection (0.15 = ±15 %); `None`
    /// keeps the twin's `[register.candidates] tolerance`.
    pub tolerance: Option<f64>,
}

/// One candidate model placed in the box.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxCandidate {
    pub model: String,
    /// Row-major 4×4 rigid transform, metres.
    pub world_from_model: [[f64; 4]; 4],
    pub rmse_m: f64,
    pub fitness: f64,
    pub coverage: f64,
    /// What candidates are ranked by: fitness × coverage.
    pub score: f64,
    /// The model's length, width, height (m).
    pub extent_m: [f64; 3],
}

/// What the box's registration gave.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxRegistration {
    /// The box as an axis-aligned box (corners sorted).
    pub bounds: Aabb,
    /// `placed`, `uncertain` or `dummy` (nothing fits), as a first scan decides.
    pub verdict: Verdict,
    /// Best first.
    pub candidates: Vec<BoxCandidate>,
    /// Every model the preselection (or the filter) put forward.
    pub considered: Vec<String>,
    /// Object points left in the box after floor and stray removal.
    pub points: usize,
    /// Where a dummy of the box would stand (footprint centre on the floor).
    pub box_world_from_model: [[f64; 4]; 4],
    pub box_extent_m: [f64; 3],
    pub seconds: f64,
}

/// Why a box could not be registered.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WorkbenchError {
    #[error("the box's corners must be finite numbers (metres), got {0:?}")]
    NotFinite([[f64; 3]; 2]),
    #[error("the box from {0:?} to {1:?} is flat: every side must be longer than 1 cm")]
    Flat([f64; 3], [f64; 3]),
    #[error("tolerance {0} is not a share between 0 and 10 (0.15 = ±15 %)")]
    BadTolerance(f64),
    #[error("no model {0:?} in the library")]
    UnknownModel(String),
    #[error("the filter leaves no model of the library to try")]
    NoModels,
}

impl BoxQuery {
    /// The box, checked: finite, every side above 1 cm.
    pub fn bounds(&self) -> Result<Aabb, WorkbenchError> {
        let [a, b] = self.corners;
        if a.iter().chain(&b).any(|v| !v.is_finite()) {
            return Err(WorkbenchError::NotFinite(self.corners));
        }
        let min = std::array::from_fn(|k| a[k].min(b[k]));
        let max = std::array::from_fn(|k| a[k].max(b[k]));
        if (0..3).any(|k| max[k] - min[k] <= 0.01) {
            return Err(WorkbenchError::Flat(min, max));
        }
        Ok(Aabb { min, max })
    }
}

impl Twin {
    /// Registers the box of `query` in `cloud` against the bank (module doc).
    pub fn register_box(
        &self,
        cloud: &PointCloud,
        query: &BoxQuery,
    ) -> Result<BoxRegistration, WorkbenchError> {
        let started = Instant::now();
        let bounds = query.bounds()?;
        let mut params = self.params.register.for_scan(cloud);
        if let Some(t) = query.tolerance {
            if !(0.0..=10.0).contains(&t) {
                return Err(WorkbenchError::BadTolerance(t));
            }
            params.candidates.tolerance = t;
        }
        let allowed = self.bank_indices(query.models.as_deref())?;
        let region = [RegionInput {
            id: query.id.clone(),
            bounds,
        }];
        let outcome = match allowed.as_deref() {
            Some([one]) => {
                params.forced_model = Some(*one);
                register_regions(cloud, &region, &self.bank, &params)
            }
            Some(also) => {
                let images = RangeImages::build(cloud, range_images::DEFAULT_BIN_DEG);
                register_regions_with(cloud, images.as_ref(), &region, &self.bank, &params, also)
            }
            None => register_regions(cloud, &region, &self.bank, &params),
        }
        .into_iter()
        .next();
        let Some(mut outcome) = outcome else {
            return Err(WorkbenchError::NoModels);
        };
        if let Some(allowed) = &allowed {
            let names: Vec<&str> = allowed
                .iter()
                .map(|&i| self.bank.entries()[i].name.as_str())
                .collect();
            outcome
                .candidates
                .retain(|c| names.contains(&c.model.as_str()));
            outcome.considered = names.iter().map(|n| n.to_string()).collect();
        }
        let fits: Vec<Fit> = outcome.candidates.iter().map(|c| c.fit).collect();
        outcome.verdict = decide(&fits, &params.score);
        tracing::info!(region = %query.id, candidates = outcome.candidates.len(), verdict = ?outcome.verdict,
            secs = started.elapsed().as_secs_f64(), "a box registered on request");
        Ok(self.answer(bounds, outcome, started))
    }

    /// The bank indices of `names`; `None` for no filter.
    fn bank_indices(&self, names: Option<&[String]>) -> Result<Option<Vec<usize>>, WorkbenchError> {
        let Some(names) = names else {
            return Ok(None);
        };
        if names.is_empty() {
            return Err(WorkbenchError::NoModels);
        }
        let entries = self.bank.entries();
        let mut out = Vec::with_capacity(names.len());
        for name in names {
            let i = entries
                .iter()
                .position(|e| &e.name == name)
                .ok_or_else(|| WorkbenchError::UnknownModel(name.clone()))?;
            if !out.contains(&i) {
                out.push(i);
            }
        }
        Ok(Some(out))
    }

    fn answer(&self, bounds: Aabb, outcome: RegionOutcome, started: Instant) -> BoxRegistration {
        let entries = self.bank.entries();
        let candidates = outcome
            .candidates
            .iter()
            .map(|c| BoxCandidate {
                model: c.model.clone(),
                world_from_model: Pose(c.world_from_model).to_rows(),
                rmse_m: c.fit.rmse_m,
                fitness: c.fit.fitness,
                coverage: c.fit.coverage,
                score: c.fit.score(),
                extent_m: entries
                    .get(c.model_index)
                    .map_or([0.0; 3], |e| [e.length_m, e.width_m, e.height_m]),
            })
            .collect();
        BoxRegistration {
            bounds,
            verdict: outcome.verdict,
            candidates,
            considered: outcome.considered,
            points: outcome.points,
            box_world_from_model: Pose(outcome.box_world_from_model).to_rows(),
            box_extent_m: outcome.box_extent_m,
            seconds: started.elapsed().as_secs_f64(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn query(corners: [[f64; 3]; 2]) -> BoxQuery {
        BoxQuery {
            id: "W1".into(),
            corners,
            models: None,
            tolerance: None,
        }
    }

    #[test]
    fn corners_in_any_order_make_one_box() {
        let b = query([[2.0, 5.0, 3.0], [1.0, 1.0, 0.0]]).bounds().unwrap();
        assert_eq!((b.min, b.max), ([1.0, 1.0, 0.0], [2.0, 5.0, 3.0]));
    }

    #[test]
    fn a_flat_or_broken_box_is_refused_with_its_corners() {
        let flat = query([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0]]).bounds();
        assert!(matches!(flat, Err(WorkbenchError::Flat(..))), "{flat:?}");
        let nan = query([[f64::NAN, 0.0, 0.0], [1.0, 1.0, 1.0]]).bounds();
        assert!(matches!(nan, Err(WorkbenchError::NotFinite(_))), "{nan:?}");
    }
}
