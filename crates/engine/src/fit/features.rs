//! FPFH descriptors (Rusu, Blodow, Beetz, "Fast Point Feature Histograms (FPFH)
//! for 3D registration", ICRA 2009) and correspondences between two clouds by
//! mutual nearest neighbour in feature space.
//!
//! For a point p with normal n and each neighbour q within the radius, the
//! Darboux frame (u = n, v = (q − p) × u / ‖·‖, w = u × v) gives the pair
//! features α = v·n_q, φ = u·(q − p)/‖q − p‖, θ = atan2(w·n_q, u·n_q) (eq. 1–2),
//! with source and target of the pair chosen by the smaller angle as PCL's
//! `computePairFeatures`. Each is binned into 11 bins: the SPFH. The FPFH is the
//! SPFH of p plus the 1/distance-weighted SPFHs of its neighbours (eq. 3), each
//! 11-bin block normalised to sum 100 as in PCL. Compute it on a downsampled
//! cloud: DESIGN.md notes that FPFH over whole crops dominates Open3D's run time.

use kiddo::SquaredEuclidean;
use rayon::prelude::*;

use super::prepared::PreparedCloud;
use scan2twin_geom::cloud::kdtree::Neighbour;

/// Bins per angular feature.
const BINS: usize = 11;
/// Length of a descriptor.
pub const FPFH_LEN: usize = 3 * BINS;

/// One FPFH descriptor: three 11-bin blocks (θ, α, φ), each summing to ~100.
pub type Fpfh = [f32; FPFH_LEN];

/// Parameters of [`fpfh`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FpfhParams {
    /// Neighbourhood radius, metres; about 5 voxels of the cloud. Default 0.25.
    pub radius_m: f32,
    /// At most this many nearest neighbours within the radius. Default 100.
    pub max_neighbours: usize,
}

impl Default for FpfhParams {
    fn default() -> Self {
        FpfhParams {
            radius_m: 0.25,
            max_neighbours: 100,
        }
    }
}

fn sub(a: &[f32; 3], b: &[f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: &[f32; 3], b: &[f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// (θ, α, φ) of a point pair, as PCL's `computePairFeatures`; `None` for coincident points.
fn pair_features(p1: &[f32; 3], n1: &[f32; 3], p2: &[f32; 3], n2: &[f32; 3]) -> Option<[f32; 3]> {
    let mut dp = sub(p2, p1);
    let dist = dot(&dp, &dp).sqrt();
    if !(dist > 0.0) {
        return None;
    }
    let (mut u, mut nt) = (*n1, *n2);
    let a1 = dot(n1, &dp) / dist;
    let a2 = dot(n2, &dp) / dist;
    let phi = if a1.abs().acos() > a2.abs().acos() {
        // Swap source and target so the frame sits on the point whose normal
        // makes the smaller angle with the connecting line.
        std::mem::swap(&mut u, &mut nt);
        dp = dp.map(|c| -c);
        -a2
    } else {
        a1
    };
    let v = cross(&dp, &u);
    let vn = dot(&v, &v).sqrt();
    if !(vn > 0.0) {
        return Some([0.0, 0.0, phi]);
    }
    let v = v.map(|c| c / vn);
    let w = cross(&u, &v);
    let alpha = dot(&v, &nt);
    let theta = dot(&w, &nt).atan2(dot(&u, &nt));
    Some([theta, alpha, phi])
}

fn bin(value: f32, lo: f32, hi: f32) -> usize {
    let b = ((value - lo) / (hi - lo) * BINS as f32).floor();
    if b.is_finite() {
        (b.max(0.0) as usize).min(BINS - 1)
    } else {
        0
    }
}

/// FPFH of every point of `cloud` (input order). Points with no neighbour get
/// an all-zero descriptor.
pub fn fpfh(cloud: &PreparedCloud, params: &FpfhParams) -> Vec<Fpfh> {
    let pts = &cloud.points;
    let nrm = &cloud.normals;
    let neighbours: Vec<Vec<Neighbour>> = pts
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let mut nb =
                cloud
                    .tree
                    .k_nearest_within(p, params.max_neighbours.max(1) + 1, params.radius_m);
            nb.retain(|n| n.index != i && n.index < pts.len());
            nb
        })
        .collect();
    let spfh: Vec<Fpfh> = (0..pts.len())
        .into_par_iter()
        .map(|i| {
            let mut h = [0.0f32; FPFH_LEN];
            let nb = &neighbours[i];
            if nb.is_empty() {
                return h;
            }
            let inc = 100.0 / nb.len() as f32;
            for n in nb {
                let Some([theta, alpha, phi]) =
                    pair_features(&pts[i], &nrm[i], &pts[n.index], &nrm[n.index])
                else {
                    continue;
                };
                h[bin(theta, -std::f32::consts::PI, std::f32::consts::PI)] += inc;
                h[BINS + bin(alpha, -1.0, 1.0)] += inc;
                h[2 * BINS + bin(phi, -1.0, 1.0)] += inc;
            }
            h
        })
        .collect();
    (0..pts.len())
        .into_par_iter()
        .map(|i| {
            let mut acc = [0.0f32; FPFH_LEN];
            for n in &neighbours[i] {
                let d = n.distance_sq_m2.sqrt();
                if !(d > 0.0) {
                    continue;
                }
                let w = 1.0 / d;
                for (a, s) in acc.iter_mut().zip(&spfh[n.index]) {
                    *a += w * s;
                }
            }
            for block in acc.chunks_mut(BINS) {
                let sum: f32 = block.iter().sum();
                if sum > 0.0 {
                    block.iter_mut().for_each(|v| *v *= 100.0 / sum);
                }
            }
            for (a, s) in acc.iter_mut().zip(&spfh[i]) {
                *a += s;
            }
            acc
        })
        .collect()
}

/// Parameters of [`correspondences`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatchParams {
    /// Keep only pairs that are each other's nearest neighbour. Default true.
    pub mutual: bool,
    /// If fewer mutual pairs than this are found, fall back to all one-way
    /// nearest neighbours (source → target). Default 30.
    pub min_mutual: usize,
}

impl Default for MatchParams {
    fn default() -> Self {
        MatchParams {
            mutual: true,
            min_mutual: 30,
        }
    }
}

/// Descriptors' KD-tree over the valid ones (all-zero descriptors of
/// isolated points never match), built once per cloud: a model's serves
/// every region it is matched against.
pub struct FeatureIndex {
    /// Descriptor index of each tree item.
    valid: Vec<usize>,
    tree: Option<kiddo::ImmutableKdTree<f32, FPFH_LEN>>,
}

impl std::fmt::Debug for FeatureIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FeatureIndex")
            .field("valid", &self.valid.len())
            .finish()
    }
}

impl FeatureIndex {
    pub fn build(features: &[Fpfh]) -> FeatureIndex {
        let valid: Vec<usize> = (0..features.len())
            .filter(|&i| features[i].iter().any(|v| *v != 0.0))
            .collect();
        let rows: Vec<Fpfh> = valid.iter().map(|&i| features[i]).collect();
        let tree = if rows.is_empty() {
            None
        } else {
            kiddo::ImmutableKdTree::<f32, FPFH_LEN>::new_from_slice(&rows).ok()
        };
        FeatureIndex { valid, tree }
    }

    /// Tree item nearest to `q` (an index into `valid`).
    fn nearest(&self, q: &Fpfh) -> Option<usize> {
        let t = self.tree.as_ref()?;
        Some(
            t.query(q)
                .nearest_one::<SquaredEuclidean<f32>>()
                .execute()
                .item as usize,
        )
    }
}

/// Feature-space matches `(source index, target index)`, sorted by source index.
/// All-zero descriptors (isolated points) never match.
pub fn correspondences(
    source: &[Fpfh],
    target: &[Fpfh],
    params: &MatchParams,
) -> Vec<(usize, usize)> {
    let (si, ti) = (FeatureIndex::build(source), FeatureIndex::build(target));
    correspondences_indexed(source, &si, target, &ti, params)
}

/// [`correspondences`] with both sides' indexes built already.
pub fn correspondences_indexed(
    source: &[Fpfh],
    source_index: &FeatureIndex,
    target: &[Fpfh],
    target_index: &FeatureIndex,
    params: &MatchParams,
) -> Vec<(usize, usize)> {
    let (src_idx, tgt_idx) = (&source_index.valid, &target_index.valid);
    if source_index.tree.is_none() || target_index.tree.is_none() {
        return Vec::new();
    }
    let forward: Vec<(usize, usize)> = src_idx
        .par_iter()
        .enumerate()
        .filter_map(|(k, &i)| Some((k, target_index.nearest(source.get(i)?)?)))
        .filter(|&(_, j)| j < tgt_idx.len())
        .collect();
    let one_way: Vec<(usize, usize)> = forward
        .iter()
        .map(|&(k, j)| (src_idx[k], tgt_idx[j]))
        .collect();
    if !params.mutual {
        return one_way;
    }
    let mutual: Vec<(usize, usize)> = forward
        .par_iter()
        .filter(|&&(k, j)| target.get(tgt_idx[j]).and_then(|f| source_index.nearest(f)) == Some(k))
        .map(|&(k, j)| (src_idx[k], tgt_idx[j]))
        .collect();
    if mutual.len() < params.min_mutual {
        one_way
    } else {
        mutual
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::icp::tests::{l_shape, transform};
    use crate::fit::prepared::PrepareParams;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    #[test]
    fn fpfh_is_rotation_invariant() {
        let pts = l_shape(8000, 21);
        let pose = Isometry3::from_parts(
            Translation3::new(3.0, -1.0, 0.5),
            UnitQuaternion::from_euler_angles(0.4, -0.7, 1.9),
        );
        let moved = transform(&pts, &pose);
        // Normals face a viewpoint that moves with the object.
        let vp = [1.0f32, -3.0, 4.0];
        let vp_moved = {
            let q = pose * nalgebra::Point3::new(vp[0] as f64, vp[1] as f64, vp[2] as f64);
            [q.x as f32, q.y as f32, q.z as f32]
        };
        let prep = |v| PrepareParams {
            voxel_m: 0.0,
            normals: scan2twin_geom::cloud::normals::NormalParams {
                viewpoint: Some(v),
                ..Default::default()
            },
            ..Default::default()
        };
        let a = PreparedCloud::new(&pts, None, &prep(vp));
        let b = PreparedCloud::new(&moved, None, &prep(vp_moved));
        let params = FpfhParams {
            radius_m: 0.15,
            max_neighbours: 60,
        };
        let fa = fpfh(&a, &params);
        let fb = fpfh(&b, &params);
        assert_eq!(fa.len(), fb.len());
        let mut total = 0.0f64;
        for (x, y) in fa.iter().zip(&fb) {
            total += x
                .iter()
                .zip(y)
                .map(|(a, b)| (a - b).abs() as f64)
                .sum::<f64>();
        }
        let mean_l1 = total / fa.len() as f64;
        assert!(mean_l1 < 1.0, "mean L1 difference {mean_l1} of 300");
        // Mutual matching of identical-but-moved clouds finds mostly the same points.
        let m = correspondences(&fa, &fb, &MatchParams::default());
        let right = m.iter().filter(|(i, j)| i == j).count();
        assert!(
            m.len() > 100 && right * 2 > m.len(),
            "{} of {} right",
            right,
            m.len()
        );
    }

    #[test]
    fn empty_and_isolated_points() {
        let prep = PrepareParams::default();
        let empty = PreparedCloud::new(&[], None, &prep);
        assert!(fpfh(&empty, &FpfhParams::default()).is_empty());
        let lonely = PreparedCloud::new(&[[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]], None, &prep);
        let f = fpfh(&lonely, &FpfhParams::default());
        assert!(f.iter().all(|d| d.iter().all(|v| *v == 0.0)));
        assert!(correspondences(&f, &f, &MatchParams::default()).is_empty());
        assert!(correspondences(&[], &f, &MatchParams::default()).is_empty());
    }
}
