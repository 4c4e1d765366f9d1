//! What one region's registration is given and what it gives back: the region
//! ([`RegionInput`], [`RegionAt`]), each candidate's placement ([`CandidateFit`]),
//! the conclusion ([`RegionOutcome`]) and where its time went ([`StageSecs`]).

use nalgebra::Isometry3;

use super::score::{decide, Fit, ScoreParams, Verdict};
use scan2twin_geom::cloud::range_images::RangeImages;
use scan2twin_geom::cloud::Aabb;

/// A region to register: an id and its box in world coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionInput {
    pub id: String,
    pub bounds: Aabb,
}

/// One candidate's best placement in a region.
#[derive(Debug, Clone, PartialEq)]
pub struct CandidateFit {
    pub model: String,
    /// Index into the bank's entries.
    pub model_index: usize,
    pub world_from_model: Isometry3<f64>,
    pub fit: Fit,
}

/// What registration concluded for one region.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionOutcome {
    pub region: String,
    pub verdict: Verdict,
    /// Candidates best first; the first is the placement unless the verdict is `Dummy`.
    /// Only candidates that reached the fine stage are scored and listed.
    pub candidates: Vec<CandidateFit>,
    /// Every model the size filter preselected for this region (best size match first).
    pub considered: Vec<String>,
    /// The closest models the size (and shape) ranking set aside, with why.
    pub set_aside: Vec<(String, String)>,
    /// How many more models in service were not tried than are listed in
    /// `set_aside` (a large library sets aside most of its models in every
    /// region); the layout says it with the last one listed.
    pub set_aside_more: usize,
    /// Models tried only because the caller asked (`also`), not preselected.
    pub asked: Vec<String>,
    /// For dummies: the observed box's pose (footprint centre on the floor, yaw) and size.
    pub box_world_from_model: Isometry3<f64>,
    pub box_extent_m: [f64; 3],
    /// Points left in the region after floor and stray removal.
    pub points: usize,
    pub seconds: f64,
    /// Where [`RegionOutcome::seconds`] went (the crop is the rest).
    pub stage_secs: StageSecs,
}

/// The stages of one region's registration, seconds each.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageSecs {
    /// Choosing the candidates from the library's descriptors.
    pub preselect: f64,
    /// The region's own pyramid at its levels.
    pub region: f64,
    /// Reading (or preparing) the candidates' prepared models.
    pub models: f64,
    /// Footprint and RANSAC guesses, coarse ICP.
    pub coarse: f64,
    /// Fine ICP and scores.
    pub fine: f64,
}

/// Where a region lies: its box, the cloud's origin, its index (for seeds).
#[derive(Clone, Copy)]
pub(crate) struct RegionAt<'a> {
    pub bounds: &'a Aabb,
    pub cloud_origin: [f64; 3],
    pub index: u64,
    /// The scan's range images, when its stations' points are known.
    pub images: Option<&'a RangeImages>,
    /// The models to try in place of the size preselection's (a second pass
    /// over the models ranked next); `None` preselects.
    pub models: Option<&'a [usize]>,
}

impl RegionOutcome {
    /// The outcome as the size preselection alone would have given it: the
    /// models tried only because they were asked for are dropped and the
    /// verdict decided again (a new facility is not given a lost one's model).
    pub fn preselected_only(&self, score: &ScoreParams) -> RegionOutcome {
        let mut out = self.clone();
        out.candidates.retain(|c| !self.asked.contains(&c.model));
        out.considered.retain(|m| !self.asked.contains(m));
        let sorted: Vec<Fit> = out.candidates.iter().map(|c| c.fit).collect();
        out.verdict = decide(&sorted, score);
        out.asked.clear();
        out
    }
}

/// Candidates best first: score, then lower RMSE, then name.
pub(super) fn sort_fits(fits: &mut [CandidateFit]) {
    fits.sort_by(|a, b| {
        b.fit
            .score()
            .total_cmp(&a.fit.score())
            .then(a.fit.rmse_m.total_cmp(&b.fit.rmse_m))
            .then(a.model.cmp(&b.model))
    });
}

/// The outcome of a region that holds no object points: a dummy of its box.
pub fn empty_outcome(bounds: &Aabb) -> RegionOutcome {
    let c = bounds.center();
    let e = bounds.extent();
    RegionOutcome {
        region: String::new(),
        verdict: Verdict::Dummy,
        candidates: Vec::new(),
        considered: Vec::new(),
        set_aside: Vec::new(),
        set_aside_more: 0,
        asked: Vec::new(),
        box_world_from_model: Isometry3::translation(c[0], c[1], bounds.min[2]),
        box_extent_m: e,
        points: 0,
        seconds: 0.0,
        stage_secs: StageSecs::default(),
    }
}
