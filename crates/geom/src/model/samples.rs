//! Registration samples of a model, computed once on import and stored in the
//! catalogue, so registration never resamples a mesh.
//!
//! A mesh is sampled area-weighted (every square metre of surface gets the same
//! number of candidates), then thinned on a voxel grid of the target spacing:
//! per cell the candidate nearest the cell centre survives, which gives a
//! uniform, Poisson-like density (about one point per `spacing²` of surface).
//! Cells are split by the normal's dominant axis and sign, so both faces of a
//! plate thinner than the spacing keep their samples. Normals are the
//! triangles' normals. Point-cloud models are thinned the same way and carry
//! no normals (registration estimates them). The random stream is seeded from
//! the model's SHA-256, so a file always gives the same samples.

use std::collections::hash_map::Entry;
use std::collections::HashMap;

use crate::mesh::{Mesh, ModelShape};
use crate::rng::Rng;

use super::metadata::{cross, sub};

/// How samples are made. Defaults: spacings 0.01, 0.02 and 0.05 m; 6 candidates
/// per `spacing²` of surface; at most 8 million candidates per spacing. A mesh
/// too large for every spacing is sampled once at [`fallback_spacing_m`].
#[derive(Debug, Clone, PartialEq)]
pub struct SampleParams {
    /// The spacings stored for every model, metres. Empty (the default): chosen
    /// by the model's size with [`spacings_for_size`], so a 4 m machine and a
    /// 25 cm carton both get samples as fine as registration's finest level.
    pub spacings_m: Vec<f64>,
    /// Area-weighted candidates drawn per `spacing²` of surface before thinning.
    pub oversample: f64,
    /// A spacing that would need more candidates is not stored for that model
    /// (a 20 m hall model at 1 cm); registration then uses a coarser one.
    pub max_candidates: usize,
}

impl Default for SampleParams {
    fn default() -> Self {
        SampleParams {
            spacings_m: Vec::new(),
            oversample: 6.0,
            max_candidates: 8_000_000,
        }
    }
}

impl SampleParams {
    /// The spacings to store for a model with box diagonal `diagonal_m`.
    pub fn spacings_for(&self, diagonal_m: f64) -> Vec<f64> {
        if self.spacings_m.is_empty() {
            spacings_for_size(diagonal_m).to_vec()
        } else {
            self.spacings_m.clone()
        }
    }
}

/// Registration's coarse voxel for an object of box diagonal `diagonal_m`:
/// about diagonal / 40, on a factor-of-two ladder from 0.1 m down to 1.5625 mm.
/// Registration's levels are this, a half and a fifth of it.
pub fn coarse_voxel_m(diagonal_m: f64) -> (f64, u8) {
    let mut key = 0u8;
    let mut coarse = 0.1f64;
    while coarse > diagonal_m / 40.0 && key < 6 {
        coarse /= 2.0;
        key += 1;
    }
    (coarse, key)
}

/// Size-relative sample spacings: registration's finest level (a fifth of the
/// coarse voxel: 2 cm for machines) and its middle level (half of it).
pub fn spacings_for_size(diagonal_m: f64) -> [f64; 2] {
    let (coarse, _) = coarse_voxel_m(diagonal_m);
    [coarse / 5.0, coarse / 2.0]
}

/// Points (model frame, metres) with unit normals for meshes, none for point models.
#[derive(Debug, Clone, PartialEq)]
pub struct Samples {
    pub spacing_m: f64,
    pub points: Vec<[f32; 3]>,
    pub normals: Option<Vec<[f32; 3]>>,
}

/// The catalogue key of a spacing: whole micrometres, so lookups never compare floats.
pub fn spacing_key_um(spacing_m: f64) -> i64 {
    (spacing_m * 1e6).round() as i64
}

/// The sampling seed of a model: the first 8 bytes of its SHA-256 (hex).
pub fn seed_from_sha256(sha256_hex: &str) -> u64 {
    u64::from_str_radix(sha256_hex.get(..16).unwrap_or("0"), 16).unwrap_or(0)
}

/// Samples a model at one spacing; `None` when that would need more than
/// `params.max_candidates` candidates, or the spacing is not positive.
pub fn sample_shape(
    shape: &ModelShape,
    spacing_m: f64,
    seed: u64,
    params: &SampleParams,
) -> Option<Samples> {
    if !(spacing_m.is_finite() && spacing_m > 0.0) {
        return None;
    }
    match shape {
        ModelShape::Mesh(mesh) => sample_mesh(mesh, spacing_m, seed, params),
        ModelShape::Points(cloud) => {
            let points: Vec<[f64; 3]> = (0..cloud.len()).map(|i| cloud.world(i)).collect();
            let mut grid = Thinning::new(&points, spacing_m);
            for (i, p) in points.iter().enumerate() {
                grid.offer(*p, None, i);
            }
            let (points, _) = grid.finish();
            Some(Samples {
                spacing_m,
                points,
                normals: None,
            })
        }
    }
}

fn sample_mesh(mesh: &Mesh, spacing_m: f64, seed: u64, params: &SampleParams) -> Option<Samples> {
    let verts: Vec<[f64; 3]> = mesh.vertices.iter().map(|v| v.map(f64::from)).collect();
    let mut cumulative = Vec::with_capacity(mesh.triangles.len());
    let mut normals = Vec::with_capacity(mesh.triangles.len());
    let mut total = 0.0;
    for t in &mesh.triangles {
        let (a, b, c) = (
            verts[t[0] as usize],
            verts[t[1] as usize],
            verts[t[2] as usize],
        );
        let n = cross(sub(b, a), sub(c, a));
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        total += 0.5 * len;
        cumulative.push(total);
        normals.push(if len > 0.0 {
            [n[0] / len, n[1] / len, n[2] / len]
        } else {
            [0.0, 0.0, 1.0]
        });
    }
    let wanted = (params.oversample * total / (spacing_m * spacing_m)).ceil();
    if !wanted.is_finite() || wanted > params.max_candidates as f64 {
        return None;
    }
    if total <= 0.0 {
        return Some(Samples {
            spacing_m,
            points: vec![],
            normals: Some(vec![]),
        });
    }
    let mut grid = Thinning::new(&verts, spacing_m);
    let mut rng = Rng::derive(seed, spacing_key_um(spacing_m) as u64);
    for i in 0..wanted as usize {
        let r = rng.uniform() * total;
        let k = cumulative
            .partition_point(|&c| c <= r)
            .min(cumulative.len() - 1);
        let t = mesh.triangles[k];
        let (a, b, c) = (
            verts[t[0] as usize],
            verts[t[1] as usize],
            verts[t[2] as usize],
        );
        // Uniform on the triangle (Osada et al. 2002, eq. 1).
        let r1 = rng.uniform().sqrt();
        let r2 = rng.uniform();
        let (wa, wb, wc) = (1.0 - r1, r1 * (1.0 - r2), r1 * r2);
        let p = [0, 1, 2].map(|d| wa * a[d] + wb * b[d] + wc * c[d]);
        grid.offer(p, Some(normals[k]), i);
    }
    let (points, normals) = grid.finish();
    Some(Samples {
        spacing_m,
        points,
        normals: Some(normals),
    })
}

/// Voxel thinning: per (cell, normal class) the candidate nearest the cell centre.
struct Thinning {
    origin: [f64; 3],
    spacing_m: f64,
    best: HashMap<([i64; 3], u8), Candidate>,
}

struct Candidate {
    dist2: f64,
    index: usize,
    point: [f64; 3],
    normal: [f64; 3],
}

impl Thinning {
    fn new(points: &[[f64; 3]], spacing_m: f64) -> Thinning {
        let mut min = [f64::INFINITY; 3];
        for p in points {
            for d in 0..3 {
                min[d] = min[d].min(p[d]);
            }
        }
        if !min.iter().all(|c| c.is_finite()) {
            min = [0.0; 3];
        }
        // Offset the grid so faces flush with the bounds (a base at z = 0) do not
        // lie on cell boundaries, where rounding would split them over two layers.
        let offset = [0.31, 0.37, 0.43];
        let origin = [0, 1, 2].map(|d| min[d] - offset[d] * spacing_m);
        Thinning {
            origin,
            spacing_m,
            best: HashMap::new(),
        }
    }

    fn offer(&mut self, p: [f64; 3], normal: Option<[f64; 3]>, index: usize) {
        let f = [0, 1, 2].map(|d| (p[d] - self.origin[d]) / self.spacing_m);
        let cell = f.map(|c| c.floor() as i64);
        let dist2: f64 = (0..3).map(|d| (f[d] - cell[d] as f64 - 0.5).powi(2)).sum();
        let class = normal.map_or(0, |n| {
            let d = (0..3).fold(
                0,
                |best, d| if n[d].abs() > n[best].abs() { d } else { best },
            );
            (2 * d + usize::from(n[d] < 0.0)) as u8
        });
        let cand = Candidate {
            dist2,
            index,
            point: p,
            normal: normal.unwrap_or([0.0; 3]),
        };
        match self.best.entry((cell, class)) {
            Entry::Occupied(mut e) => {
                if (cand.dist2, cand.index) < (e.get().dist2, e.get().index) {
                    e.insert(cand);
                }
            }
            Entry::Vacant(e) => {
                e.insert(cand);
            }
        }
    }

    /// Survivors in cell order, so the output does not depend on hashing.
    fn finish(self) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
        let mut kept: Vec<(([i64; 3], u8), Candidate)> = self.best.into_iter().collect();
        kept.sort_by_key(|k| k.0);
        kept.into_iter()
            .map(|(_, c)| (c.point.map(|v| v as f32), c.normal.map(|v| v as f32)))
            .unzip()
    }
}

/// The smallest "round" spacing (1, 2 or 5 × 10ⁿ m) at which a mesh of this
/// surface area fits `params.max_candidates`: the fallback for models too large
/// for every configured spacing, so every model has some samples.
pub fn fallback_spacing_m(surface_area_m2: f64, params: &SampleParams) -> Option<f64> {
    let needed = (params.oversample * surface_area_m2 / params.max_candidates.max(1) as f64).sqrt();
    if !needed.is_finite() || needed <= 0.0 {
        return None;
    }
    let decade = 10f64.powf(needed.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|&s| s >= needed * (1.0 + 1e-9))
}

/// Little-endian `f32` triples, as stored in the catalogue's BLOBs.
pub fn encode(points: &[[f32; 3]]) -> Vec<u8> {
    let mut out = Vec::with_capacity(points.len() * 12);
    for p in points {
        for c in p {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    out
}

/// Inverse of [`encode`]; `None` when the length is not a multiple of 12 bytes.
pub fn decode(bytes: &[u8]) -> Option<Vec<[f32; 3]>> {
    if !bytes.len().is_multiple_of(12) {
        return None;
    }
    let f = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    Some(
        bytes
            .chunks_exact(12)
            .map(|c| [f(&c[0..4]), f(&c[4..8]), f(&c[8..12])])
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::PointCloud;
    use crate::mesh::primitives::corner_box as box_mesh;

    fn nearest_dist(points: &[[f32; 3]], i: usize) -> f32 {
        let p = points[i];
        points
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(_, q)| {
                ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
            })
            .fold(f32::INFINITY, f32::min)
    }

    #[test]
    fn cube_samples_are_uniform_on_the_surface_with_outward_normals() {
        let cube = ModelShape::Mesh(box_mesh([1.0, 1.0, 1.0]));
        let s = sample_shape(&cube, 0.1, 7, &SampleParams::default()).unwrap();
        let normals = s.normals.as_ref().unwrap();
        assert_eq!(s.points.len(), normals.len());
        // Six faces of 10 × 10 cells (11 × 11 with the offset grid): 600 to 726 points.
        assert!(
            (550..=726).contains(&s.points.len()),
            "{} points",
            s.points.len()
        );
        for (p, n) in s.points.iter().zip(normals) {
            // On the surface, and the normal points out of the face it lies on.
            let on_face = (0..3)
                .find(|&d| (p[d] - 0.0).abs() < 1e-5 || (p[d] - 1.0).abs() < 1e-5)
                .unwrap();
            let outward = if p[on_face] > 0.5 { 1.0 } else { -1.0 };
            assert!(
                (n[on_face] - outward).abs() < 1e-5,
                "point {p:?} normal {n:?}"
            );
        }
        // Uniform: no two samples nearly coincide, none is far from a neighbour.
        let dists: Vec<f32> = (0..s.points.len())
            .map(|i| nearest_dist(&s.points, i))
            .collect();
        let mean = dists.iter().sum::<f32>() / dists.len() as f32;
        assert!(
            mean > 0.05 && mean < 0.12,
            "mean nearest-neighbour distance {mean}"
        );
        assert!(dists.iter().all(|&d| d < 0.2));
    }

    #[test]
    fn same_seed_same_samples_other_seed_other_samples() {
        let cube = ModelShape::Mesh(box_mesh([1.0, 2.0, 0.5]));
        let p = SampleParams::default();
        let a = sample_shape(&cube, 0.05, 1, &p).unwrap();
        assert_eq!(a, sample_shape(&cube, 0.05, 1, &p).unwrap());
        assert_ne!(a, sample_shape(&cube, 0.05, 2, &p).unwrap());
    }

    #[test]
    fn thin_plate_keeps_both_faces() {
        // 1 × 1 m plate, 5 mm thick, sampled at 5 cm: both faces must survive.
        let plate = ModelShape::Mesh(box_mesh([1.0, 1.0, 0.005]));
        let s = sample_shape(&plate, 0.05, 3, &SampleParams::default()).unwrap();
        let normals = s.normals.unwrap();
        let up = normals.iter().filter(|n| n[2] > 0.9).count();
        let down = normals.iter().filter(|n| n[2] < -0.9).count();
        assert!(up > 300 && down > 300, "up {up} down {down}");
    }

    #[test]
    fn too_many_candidates_is_refused_not_attempted() {
        let big = ModelShape::Mesh(box_mesh([100.0, 100.0, 10.0]));
        assert_eq!(sample_shape(&big, 0.001, 1, &SampleParams::default()), None);
        assert_eq!(sample_shape(&big, 0.0, 1, &SampleParams::default()), None);
    }

    #[test]
    fn huge_models_get_a_round_fallback_spacing_that_fits() {
        let p = SampleParams::default();
        let area = 757_149.0; // a model imported 100× too large
        let s = fallback_spacing_m(area, &p).unwrap();
        assert_eq!(s, 1.0);
        assert!(p.oversample * area / (s * s) <= p.max_candidates as f64);
        assert_eq!(fallback_spacing_m(0.0, &p), None);
    }

    #[test]
    fn point_models_are_thinned_without_normals() {
        let pts: Vec<[f32; 3]> = (0..1000)
            .map(|i| {
                [
                    (i % 10) as f32 * 0.001,
                    (i / 10 % 10) as f32 * 0.001,
                    (i / 100) as f32 * 0.001,
                ]
            })
            .collect();
        let s = sample_shape(
            &ModelShape::Points(PointCloud::from_points([0.0; 3], pts)),
            0.005,
            0,
            &SampleParams::default(),
        )
        .unwrap();
        assert_eq!(s.normals, None);
        assert!(
            s.points.len() >= 8 && s.points.len() <= 27,
            "{}",
            s.points.len()
        );
    }

    #[test]
    fn blob_round_trip() {
        let pts = vec![[1.0, -2.5, 3.25], [0.0, f32::MIN_POSITIVE, 1e9]];
        assert_eq!(decode(&encode(&pts)).unwrap(), pts);
        assert_eq!(decode(&[0u8; 13]), None);
        assert_eq!(seed_from_sha256("00000000000000ffabc"), 255);
    }
}
