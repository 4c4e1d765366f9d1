//! [`RegisterParams`]: everything a registration run can be told (`[register]`
//! in the config), gathered from the settings of each of its steps.

use super::candidates::CandidateParams;
use super::refine::Schedule;
use super::region::RegionParams;
use super::score::ScoreParams;
use crate::fit::icp::Dof;
use scan2twin_geom::cloud::noise::{surface_noise_m, NoiseParams};
use scan2twin_geom::cloud::PointCloud;

/// Everything a registration run can be told.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RegisterParams {
    /// Four (upright machines, default) or six degrees of freedom (`dof = 4|6`).
    pub dof: Dof,
    pub seed: u64,
    pub region: RegionParams,
    pub candidates: CandidateParams,
    pub score: ScoreParams,
    /// How many of the initial hypotheses (scored as they stand) get coarse ICP. Default 6.
    pub coarse_hypotheses: usize,
    /// How many of the best coarse results get the fine stages. Default 2.
    pub refine_hypotheses: usize,
    /// Region features matched against each candidate's, at most. Default 300.
    pub max_features: usize,
    /// Candidates whose coarse fitness is below this share of the region's best
    /// coarse fitness are not refined. Default 0.8.
    pub refine_share: f64,
    /// Every region is registered with this model only (a bank index; the
    /// CLI's `--model NAME`, see [`scan2twin_twin::Twin::force_model`]). Default none.
    #[serde(skip)]
    pub forced_model: Option<usize>,
    /// Models set aside by size listed per region, at most. Default 5.
    pub max_set_aside: usize,
    /// Two segmented regions that no model fits alone, at most this far apart
    /// on the plan, are registered once more as one (metres; 0 = never;
    /// [`super::fragments`]). Default 0.5.
    pub join_fragments_m: f64,
    /// How much less of its points the joined fragments' model may explain than
    /// a placed part's model explains of that part's (share of points). Default 0.02.
    pub join_fitness_slack: f64,
    /// The numbers of the coarse and fine phases.
    pub schedule: Schedule,
    /// The search of a region loose in 6 DOF ([`super::loose`]).
    pub loose: LooseParams,
}

impl Default for RegisterParams {
    fn default() -> Self {
        RegisterParams {
            dof: Dof::Four,
            seed: 1,
            region: RegionParams::default(),
            candidates: CandidateParams::default(),
            score: ScoreParams::default(),
            coarse_hypotheses: 6,
            refine_hypotheses: 2,
            refine_share: 0.8,
            max_features: 300,
            forced_model: None,
            max_set_aside: 5,
            join_fragments_m: 0.5,
            join_fitness_slack: 0.02,
            schedule: Schedule::default(),
            loose: LooseParams::default(),
        }
    }
}

impl RegisterParams {
    /// These settings for registering `cloud`: the score learns the scan's
    /// noise ([`ScoreParams::scan_noise_m`]), measured once — settings that
    /// already carry a figure keep it.
    pub fn for_scan(&self, cloud: &PointCloud) -> RegisterParams {
        let mut params = *self;
        if params.score.scan_noise_m.is_none() {
            params.score.scan_noise_m = surface_noise_m(cloud, &NoiseParams::default());
            tracing::debug!(noise_m = ?params.score.scan_noise_m, "the scan's surface noise");
        }
        params
    }
}

/// The numbers of the search of a loose region (`[register.loose]`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LooseParams {
    /// A region is loose when what it holds is this many times the diagonal
    /// of its largest candidate (ratio). Default 1.5.
    pub loose_ratio: f64,
    /// Models searched for in one loose region, at most. Default 16.
    pub max_candidates: usize,
    /// Distinct places per candidate kept, at most. Default 3.
    pub places_per_candidate: usize,
    /// Places (of all candidates, those the model lies on best) cropped and
    /// registered, at most. Default 4.
    pub max_places: usize,
    /// Two places closer than this share of the model's diagonal are one
    /// (share). Default 0.25.
    pub same_place_share: f64,
    /// The crop around a place: the model's box as it stands there, grown by
    /// this share of its diagonal on every side (2 cm for a 37 cm carton;
    /// share). Default 0.05.
    pub crop_margin_share: f64,
}

impl Default for LooseParams {
    fn default() -> Self {
        LooseParams {
            loose_ratio: 1.5,
            max_candidates: 16,
            places_per_candidate: 3,
            max_places: 4,
            same_place_share: 0.25,
            crop_margin_share: 0.05,
        }
    }
}
