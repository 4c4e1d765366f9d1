//! Registration measured against ground truth (the simulator's `gt.json`):
//! rough regions drawn around the true placements, the ADD-S error, and the
//! share of machines that got the right model within the error bound.
//!
//! ADD-S (Hinterstoisser et al.): the mean distance from each true surface sample
//! (the model's samples at the true pose) to the nearest placed sample (the same
//! samples at the estimated pose). It is zero for a perfect pose and, being a
//! closest-point distance, does not punish the symmetric poses of a symmetric model.

use nalgebra::{Isometry3, Point3};
use serde::Serialize;

use super::truth::TruePlacement;
use scan2twin_engine::register::pipeline::{RegionInput, RegionOutcome};
use scan2twin_engine::register::score::Verdict;
use scan2twin_geom::cloud::kdtree::KdTree;
use scan2twin_geom::cloud::Aabb;
use scan2twin_geom::rng::Rng;

/// ADD-S of `est` against `truth` over `samples` (model frame), metres.
pub fn add_s(samples: &[[f32; 3]], truth: &Isometry3<f64>, est: &Isometry3<f64>) -> f64 {
    if samples.is_empty() {
        return f64::INFINITY;
    }
    // Work relative to the true position so f32 keeps precision in a large hall.
    let origin = truth.translation.vector;
    let place = |pose: &Isometry3<f64>| -> Vec<[f32; 3]> {
        samples
            .iter()
            .map(|s| {
                let q = pose
                    .transform_point(&Point3::new(s[0] as f64, s[1] as f64, s[2] as f64))
                    .coords
                    - origin;
                [q.x as f32, q.y as f32, q.z as f32]
            })
            .collect()
    };
    let placed = place(est);
    let tree = KdTree::build(&placed);
    let truth_pts = place(truth);
    let sum: f64 = truth_pts
        .iter()
        .map(|p| {
            tree.k_nearest(p, 1)
                .first()
                .map_or(f64::INFINITY, |n| (n.distance_sq_m2 as f64).sqrt())
        })
        .sum();
    sum / truth_pts.len() as f64
}

/// Regions around the true placements, each side pushed out by a random
/// 5–30 cm (`margin_m`), as a person drawing boxes by hand would.
pub fn rough_regions(truth: &[TruePlacement], margin_m: [f64; 2], seed: u64) -> Vec<RegionInput> {
    truth
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let mut rng = Rng::derive(seed, k as u64);
            let mut lo = t.world_min_m;
            let mut hi = t.world_max_m;
            for a in 0..3 {
                lo[a] -= rng.range(margin_m[0], margin_m[1]);
                hi[a] += rng.range(margin_m[0], margin_m[1]);
            }
            RegionInput {
                id: t.facility.clone(),
                bounds: Aabb::from_corners(lo, hi),
            }
        })
        .collect()
}

/// One machine's result.
#[derive(Debug, Clone, Serialize)]
pub struct MachineResult {
    pub facility: String,
    pub true_model: String,
    pub chosen_model: Option<String>,
    pub add_s_m: Option<f64>,
    /// Right model and ADD-S within the bound.
    pub correct: bool,
    pub seconds: f64,
}

/// All machines of one run.
#[derive(Debug, Clone, Serialize)]
pub struct Evaluation {
    pub machines: Vec<MachineResult>,
    pub correct: usize,
}

impl Evaluation {
    pub fn success_rate(&self) -> f64 {
        if self.machines.is_empty() {
            return 0.0;
        }
        self.correct as f64 / self.machines.len() as f64
    }
}

/// Compares outcomes (in the order of `truth`) with the truth. `samples_of`
/// gives a model's surface samples (model frame) for ADD-S.
pub fn evaluate(
    outcomes: &[RegionOutcome],
    truth: &[TruePlacement],
    max_add_s_m: f64,
    samples_of: impl Fn(&str) -> Option<Vec<[f32; 3]>>,
) -> Evaluation {
    let mut machines = Vec::new();
    for (o, t) in outcomes.iter().zip(truth) {
        let best = o.candidates.first().filter(|_| o.verdict != Verdict::Dummy);
        let true_pose = scan2twin_geom::layout::Pose::from_rows(&t.world_from_model).0;
        let add = best
            .filter(|b| b.model == t.model)
            .and_then(|b| samples_of(&b.model).map(|s| add_s(&s, &true_pose, &b.world_from_model)));
        let correct = add.is_some_and(|a| a <= max_add_s_m);
        machines.push(MachineResult {
            facility: t.facility.clone(),
            true_model: t.model.clone(),
            chosen_model: best.map(|b| b.model.clone()),
            add_s_m: add,
            correct,
            seconds: o.seconds,
        });
    }
    let correct = machines.iter().filter(|m| m.correct).count();
    Evaluation { machines, correct }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    #[test]
    fn add_s_is_zero_for_the_true_pose_and_grows_with_the_error() {
        let mut rng = Rng::new(2);
        let samples: Vec<[f32; 3]> = (0..2000)
            .map(|_| {
                [
                    rng.range(0.0, 2.0) as f32,
                    rng.range(0.0, 1.0) as f32,
                    rng.range(0.0, 1.5) as f32,
                ]
            })
            .collect();
        let truth = Isometry3::from_parts(
            Translation3::new(10.0, 5.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3),
        );
        assert!(add_s(&samples, &truth, &truth) < 1e-6);
        let off = Isometry3::translation(0.05, 0.0, 0.0) * truth;
        let e = add_s(&samples, &truth, &off);
        assert!(e > 0.005 && e <= 0.05 + 1e-6, "{e}");
    }
}
