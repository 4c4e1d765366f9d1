//! A model's prepared data kept in the library, so the first registration
//! after a start costs what a warm one does ("cold = warm", issue 14).
//!
//! What is stored per model and set of levels: every pyramid level's points,
//! normals and surface variation, and the coarse level's FPFH — the voxel
//! downsampling, normal estimation and features that dominate preparing a
//! model. KD-trees are not stored: they are rebuilt from the stored points
//! when the data is read, which costs a small share of preparing from samples.
//! Everything is stored quantised to 16 bits of its range (a point to a
//! 65 535th of its level's box, 0.15 mm on a 10 m model): the bytes a region's
//! candidates read from a large library are what a cold start waits for.
//!
//! Each stored preparation carries [`FORMAT_VERSION`] and the text of the
//! parameters that made it ([`params_text`]); one that does not match the
//! running code is rebuilt (and the bank says so in a log line). The library
//! only keeps the bytes ([`scan2twin_library::PreparedRow`]).

use rayon::prelude::*;

use super::features::{Fpfh, FpfhParams, FPFH_LEN};
use super::prepared::{Levels, PrepareParams, PreparedCloud, Pyramid};
use scan2twin_geom::cloud::kdtree::KdTree;
use scan2twin_geom::cloud::Aabb;

/// The layout of [`encode`]'s bytes. Bump it whenever the layout, or what a
/// pyramid or a feature holds, changes: stored data of another version is rebuilt.
/// 2: point models' normals face outward from their centre, unoriented ones a fixed side.
/// 3: quantised (points as 16-bit offsets in the level's box, normals octahedral,
///    curvature and features 16-bit): 12 bytes a point instead of 28.
pub const FORMAT_VERSION: u32 = 3;

/// Leading bytes of every encoding.
const MAGIC: &[u8; 4] = b"S2TP";

/// Steps of a 16-bit quantity.
const STEPS: f32 = u16::MAX as f32;

/// The parameters a preparation was made with, as stored beside it:
/// `source` names the samples (the model file's hash and sample spacing), so
/// a re-sampled model is prepared again.
pub fn params_text(
    levels: &Levels,
    prep: &PrepareParams,
    fpfh: &FpfhParams,
    source: &str,
) -> String {
    format!(
        "voxels_m={:?} grid_offset_voxels={} normals={:?} fpfh_radius_m={} fpfh_max_neighbours={} {source}",
        levels.voxels_m,
        prep.grid_offset_voxels,
        prep.normals,
        fpfh.radius_m,
        fpfh.max_neighbours
    )
}

fn put_u32(out: &mut Vec<u8>, v: usize) {
    out.extend_from_slice(&(v as u32).to_le_bytes());
}

fn put_f32s(out: &mut Vec<u8>, values: impl IntoIterator<Item = f32>) {
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

fn put_u16s(out: &mut Vec<u8>, values: impl IntoIterator<Item = u16>) {
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// `v` in `[0, scale]` as a 16-bit step (0 for a zero scale).
fn quantise(v: f32, scale: f32) -> u16 {
    if scale > 0.0 {
        ((v / scale).clamp(0.0, 1.0) * STEPS).round() as u16
    } else {
        0
    }
}

fn dequantise(q: u16, scale: f32) -> f32 {
    q as f32 / STEPS * scale
}

/// A unit normal as two 16-bit octahedral coordinates (Cigolle et al. 2014,
/// "A survey of efficient representations for independent unit vectors"):
/// at most ~0.003° off.
fn octahedral(n: &[f32; 3]) -> [u16; 2] {
    let l1 = n[0].abs() + n[1].abs() + n[2].abs();
    let (mut x, mut y) = if l1 > 0.0 {
        (n[0] / l1, n[1] / l1)
    } else {
        (0.0, 0.0)
    };
    if l1 > 0.0 && n[2] < 0.0 {
        (x, y) = ((1.0 - y.abs()) * x.signum(), (1.0 - x.abs()) * y.signum());
    }
    [x, y].map(|c| quantise((c + 1.0) * 0.5, 1.0))
}

fn from_octahedral(q: [u16; 2]) -> [f32; 3] {
    let [x, y] = q.map(|c| dequantise(c, 1.0) * 2.0 - 1.0);
    let z = 1.0 - x.abs() - y.abs();
    let (x, y) = if z < 0.0 {
        ((1.0 - y.abs()) * x.signum(), (1.0 - x.abs()) * y.signum())
    } else {
        (x, y)
    };
    let len = (x * x + y * y + z * z).sqrt();
    [x / len, y / len, z / len]
}

/// The largest of `values` (0 for none).
fn top(values: impl IntoIterator<Item = f32>) -> f32 {
    values.into_iter().fold(0.0f32, f32::max)
}

/// A pyramid and its coarse level's features as bytes (little-endian):
/// magic, version, level count; per level voxel size, point count, curvature
/// count, the points' box (corner, extent), the curvature's maximum, points
/// (three u16 offsets in the box), normals (two u16 octahedral), curvature
/// (u16 of the maximum); then feature count, the features' maximum and the
/// features (u16 of it). What [`decode`] gives back is within 1/65535 of each
/// range of what was encoded.
pub fn encode(pyramid: &Pyramid, features: &[Fpfh]) -> Vec<u8> {
    let points: usize = pyramid.levels.iter().map(|l| l.len()).sum();
    let mut out = Vec::with_capacity(16 + points * 12 + features.len() * FPFH_LEN * 2);
    out.extend_from_slice(MAGIC);
    put_u32(&mut out, FORMAT_VERSION as usize);
    put_u32(&mut out, pyramid.levels.len());
    for level in &pyramid.levels {
        let (lo, extent) = Aabb::of_points(&level.points).map_or(([0.0; 3], [0.0; 3]), |b| {
            (b.min.map(|v| v as f32), b.extent().map(|v| v as f32))
        });
        let curvature_max = top(level.curvature.iter().copied());
        put_f32s(&mut out, [level.voxel_m]);
        put_u32(&mut out, level.points.len());
        put_u32(&mut out, level.curvature.len());
        put_f32s(
            &mut out,
            lo.into_iter().chain(extent).chain([curvature_max]),
        );
        put_u16s(
            &mut out,
            level.points.iter().flat_map(|p| {
                std::array::from_fn::<u16, 3, _>(|k| quantise(p[k] - lo[k], extent[k]))
            }),
        );
        put_u16s(&mut out, level.normals.iter().flat_map(octahedral));
        put_u16s(
            &mut out,
            level.curvature.iter().map(|&c| quantise(c, curvature_max)),
        );
    }
    let features_max = top(features.iter().flatten().copied());
    put_u32(&mut out, features.len());
    put_f32s(&mut out, [features_max]);
    put_u16s(
        &mut out,
        features
            .iter()
            .flatten()
            .map(|&v| quantise(v, features_max)),
    );
    out
}

/// Reads [`encode`]'s bytes in order, refusing anything short or malformed.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or(DecodeError::Truncated {
            len: self.bytes.len(),
            wanted: n,
        })?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn u32(&mut self) -> Result<usize, DecodeError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    }

    fn f32s<const N: usize>(&mut self) -> Result<[f32; N], DecodeError> {
        let b = self.take(4 * N)?;
        Ok(std::array::from_fn(|k| {
            f32::from_le_bytes([b[4 * k], b[4 * k + 1], b[4 * k + 2], b[4 * k + 3]])
        }))
    }

    /// `n` groups of `G` u16 values.
    fn u16s<const G: usize>(&mut self, n: usize) -> Result<Vec<[u16; G]>, DecodeError> {
        let len = n.checked_mul(2 * G).ok_or(DecodeError::CountTooLarge)?;
        Ok(self
            .take(len)?
            .chunks_exact(2 * G)
            .map(|b| std::array::from_fn(|k| u16::from_le_bytes([b[2 * k], b[2 * k + 1]])))
            .collect())
    }
}

/// What is wrong with stored bytes.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecodeError {
    /// They end early.
    #[error("ends at byte {len} where {wanted} more bytes were expected")]
    Truncated { len: usize, wanted: usize },
    /// A count whose bytes overflow.
    #[error("count too large")]
    CountTooLarge,
    /// They are not this format.
    #[error("not prepared registration data (bad magic)")]
    BadMagic,
    /// Another version of the format.
    #[error("format version {0}, this build reads {FORMAT_VERSION}")]
    Version(usize),
    /// Bytes after the end.
    #[error("{0} bytes left over")]
    LeftOver(usize),
}

/// Inverse of [`encode`], with each level's KD-tree rebuilt (levels in
/// parallel). An error says what is wrong with the bytes.
pub fn decode(bytes: &[u8]) -> Result<(Pyramid, Vec<Fpfh>), DecodeError> {
    let mut r = Reader { bytes, at: 0 };
    if r.take(4)? != MAGIC {
        return Err(DecodeError::BadMagic);
    }
    let version = r.u32()?;
    if version != FORMAT_VERSION as usize {
        return Err(DecodeError::Version(version));
    }
    let n_levels = r.u32()?;
    let mut raw = Vec::with_capacity(n_levels.min(8));
    for _ in 0..n_levels {
        let [voxel_m] = r.f32s::<1>()?;
        let (n, n_curvature) = (r.u32()?, r.u32()?);
        let [x, y, z, dx, dy, dz, curvature_max] = r.f32s::<7>()?;
        let (lo, extent) = ([x, y, z], [dx, dy, dz]);
        let points: Vec<[f32; 3]> = r
            .u16s::<3>(n)?
            .into_iter()
            .map(|q| std::array::from_fn(|k| lo[k] + dequantise(q[k], extent[k])))
            .collect();
        let normals = r.u16s::<2>(n)?.into_iter().map(from_octahedral).collect();
        let curvature = r
            .u16s::<1>(n_curvature)?
            .into_iter()
            .map(|[q]| dequantise(q, curvature_max))
            .collect();
        raw.push((voxel_m, points, normals, curvature));
    }
    let n_features = r.u32()?;
    let [features_max] = r.f32s::<1>()?;
    let flat = r.u16s::<FPFH_LEN>(n_features)?;
    if r.at != bytes.len() {
        return Err(DecodeError::LeftOver(bytes.len() - r.at));
    }
    let features = flat
        .into_iter()
        .map(|q| q.map(|v| dequantise(v, features_max)))
        .collect();
    let levels = raw
        .into_par_iter()
        .map(|(voxel_m, points, normals, curvature)| PreparedCloud {
            tree: KdTree::build(&points),
            points,
            normals,
            curvature,
            voxel_m,
        })
        .collect();
    Ok((Pyramid { levels }, features))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::features::fpfh;
    use crate::fit::icp::tests::l_shape;

    fn prepared() -> (Pyramid, Vec<Fpfh>) {
        let pts = l_shape(3000, 5);
        let pyramid = Pyramid::build(&pts, None, &[0.1, 0.05], &PrepareParams::default());
        let f = fpfh(&pyramid.levels[0], &FpfhParams::default());
        (pyramid, f)
    }

    fn close(a: &[f32], b: &[f32], tolerance: f32) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tolerance)
    }

    #[test]
    fn round_trip_keeps_every_level_and_feature_within_a_step() {
        let (pyramid, features) = prepared();
        let bytes = encode(&pyramid, &features);
        let points: usize = pyramid.levels.iter().map(|l| l.len()).sum();
        assert!(bytes.len() < points * 13 + features.len() * FPFH_LEN * 2 + 200);
        let (back, back_features) = decode(&bytes).unwrap();
        let top = features.iter().flatten().fold(0.0f32, |m, &v| m.max(v));
        assert_eq!(back_features.len(), features.len());
        for (a, b) in features.iter().zip(&back_features) {
            assert!(close(a, b, top / 65535.0));
        }
        assert_eq!(back.levels.len(), 2);
        for (a, b) in pyramid.levels.iter().zip(&back.levels) {
            // The L-shape spans a few metres: a step is well under 0.1 mm.
            assert!(close(
                a.points.as_flattened(),
                b.points.as_flattened(),
                1e-4
            ));
            assert!(close(
                a.normals.as_flattened(),
                b.normals.as_flattened(),
                1e-4
            ));
            assert!(close(&a.curvature, &b.curvature, 1e-5));
            assert_eq!(a.voxel_m, b.voxel_m);
            assert_eq!(b.tree.len(), b.points.len());
            let q = b.points[b.len() / 2];
            let hit = b.tree.nearest_within(&q, 1.0).unwrap();
            assert_eq!(hit.index, b.len() / 2);
        }
    }

    #[test]
    fn every_direction_survives_the_octahedral_code() {
        let angle_deg = |n: [f32; 3]| {
            let back = from_octahedral(octahedral(&n));
            let (a, b) = (n.map(f64::from), back.map(f64::from));
            let dot: f64 = (0..3).map(|k| a[k] * b[k]).sum();
            let cross = [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ];
            let sin = cross.iter().map(|c| c * c).sum::<f64>().sqrt();
            sin.atan2(dot).to_degrees()
        };
        let mut worst = 0.0f64;
        for i in 0..2000 {
            let (u, v) = (i as f32 * 0.618_034 % 1.0, i as f32 / 2000.0);
            let (phi, z) = (u * std::f32::consts::TAU, 2.0 * v - 1.0);
            let r = (1.0 - z * z).sqrt();
            worst = worst.max(angle_deg([r * phi.cos(), r * phi.sin(), z]));
        }
        for n in [
            [0.0, 0.0, -1.0],
            [0.0, 0.0, 1.0],
            [-1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
        ] {
            worst = worst.max(angle_deg(n));
        }
        // Far finer than any normal estimate.
        assert!(worst < 0.01, "{worst}°");
    }

    #[test]
    fn truncated_or_foreign_bytes_are_refused_saying_why() {
        let (pyramid, features) = prepared();
        let bytes = encode(&pyramid, &features);
        let short = decode(&bytes[..bytes.len() - 3]).unwrap_err().to_string();
        assert!(short.contains("more bytes were expected"), "{short}");
        assert!(decode(b"nope").unwrap_err().to_string().contains("magic"));
        let mut other = bytes.clone();
        other[4..8].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
        assert!(decode(&other)
            .unwrap_err()
            .to_string()
            .contains("format version"));
        let mut longer = bytes;
        longer.push(0);
        assert!(decode(&longer)
            .unwrap_err()
            .to_string()
            .contains("left over"));
    }
}
