//! A model's prepared data kept in the library, so the first registration
//! after a start costs what a warm one does ("cold = warm", issue 14).
//!
//! What is stored per model and set of levels: every pyramid level's points,
//! normals and surface variation, and the coarse level's FPFH — the voxel
//! downsampling, normal estimation and features that dominate preparing a
//! model. KD-trees are not stored: they are rebuilt from the stored points
//! when the data is read, which costs a small share of preparing from samples.
//!
//! Each stored preparation carries [`FORMAT_VERSION`] and the text of the
//! parameters that made it ([`params_text`]); one that does not match the
//! running code is rebuilt (and the bank says so in a log line). The library
//! only keeps the bytes ([`crate::library::PreparedRow`]).

use rayon::prelude::*;

use super::bank::Levels;
use super::features::{Fpfh, FpfhParams, FPFH_LEN};
use super::prepared::{PrepareParams, PreparedCloud, Pyramid};
use crate::cloud::kdtree::KdTree;

/// The layout of [`encode`]'s bytes. Bump it whenever the layout, or what a
/// pyramid or a feature holds, changes: stored data of another version is rebuilt.
/// 2: point models' normals face outward from their centre, unoriented ones a fixed side.
pub const FORMAT_VERSION: u32 = 2;

/// Leading bytes of every encoding.
const MAGIC: &[u8; 4] = b"S2TP";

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

/// A pyramid and its coarse level's features as bytes (little-endian):
/// magic, version, level count, per level voxel size, point count, curvature
/// count, points, normals, curvature; then feature count and features.
pub fn encode(pyramid: &Pyramid, features: &[Fpfh]) -> Vec<u8> {
    let points: usize = pyramid.levels.iter().map(|l| l.len()).sum();
    let mut out = Vec::with_capacity(16 + points * 28 + features.len() * FPFH_LEN * 4);
    out.extend_from_slice(MAGIC);
    put_u32(&mut out, FORMAT_VERSION as usize);
    put_u32(&mut out, pyramid.levels.len());
    for level in &pyramid.levels {
        put_f32s(&mut out, [level.voxel_m]);
        put_u32(&mut out, level.points.len());
        put_u32(&mut out, level.curvature.len());
        put_f32s(&mut out, level.points.iter().flatten().copied());
        put_f32s(&mut out, level.normals.iter().flatten().copied());
        put_f32s(&mut out, level.curvature.iter().copied());
    }
    put_u32(&mut out, features.len());
    put_f32s(&mut out, features.iter().flatten().copied());
    out
}

/// Reads [`encode`]'s bytes in order, refusing anything short or malformed.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or_else(|| {
            format!(
                "ends at byte {} where {n} more bytes were expected",
                self.bytes.len()
            )
        })?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn u32(&mut self) -> Result<usize, String> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    }

    fn f32s(&mut self, n: usize) -> Result<Vec<f32>, String> {
        let len = n.checked_mul(4).ok_or("count too large")?;
        Ok(self
            .take(len)?
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect())
    }

    fn triples(&mut self, n: usize) -> Result<Vec<[f32; 3]>, String> {
        let flat = self.f32s(n.checked_mul(3).ok_or("count too large")?)?;
        Ok(flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
    }
}

/// Inverse of [`encode`], with each level's KD-tree rebuilt (levels in
/// parallel). An error says what is wrong with the bytes.
pub fn decode(bytes: &[u8]) -> Result<(Pyramid, Vec<Fpfh>), String> {
    let mut r = Reader { bytes, at: 0 };
    if r.take(4)? != MAGIC {
        return Err("not prepared registration data (bad magic)".into());
    }
    let version = r.u32()?;
    if version != FORMAT_VERSION as usize {
        return Err(format!(
            "format version {version}, this build reads {FORMAT_VERSION}"
        ));
    }
    let n_levels = r.u32()?;
    let mut raw = Vec::with_capacity(n_levels.min(8));
    for _ in 0..n_levels {
        let voxel_m = r.f32s(1)?[0];
        let (n, n_curvature) = (r.u32()?, r.u32()?);
        let points = r.triples(n)?;
        let normals = r.triples(n)?;
        let curvature = r.f32s(n_curvature)?;
        raw.push((voxel_m, points, normals, curvature));
    }
    let n_features = r.u32()?;
    let flat = r.f32s(n_features.checked_mul(FPFH_LEN).ok_or("count too large")?)?;
    if r.at != bytes.len() {
        return Err(format!("{} bytes left over", bytes.len() - r.at));
    }
    let features = flat
        .chunks_exact(FPFH_LEN)
        .map(|c| std::array::from_fn(|k| c[k]))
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
    use crate::register::features::fpfh;
    use crate::register::icp::tests::l_shape;

    fn prepared() -> (Pyramid, Vec<Fpfh>) {
        let pts = l_shape(3000, 5);
        let pyramid = Pyramid::build(&pts, None, &[0.1, 0.05], &PrepareParams::default());
        let f = fpfh(&pyramid.levels[0], &FpfhParams::default());
        (pyramid, f)
    }

    #[test]
    fn round_trip_keeps_every_level_and_feature() {
        let (pyramid, features) = prepared();
        let (back, back_features) = decode(&encode(&pyramid, &features)).unwrap();
        assert_eq!(back_features, features);
        assert_eq!(back.levels.len(), 2);
        for (a, b) in pyramid.levels.iter().zip(&back.levels) {
            assert_eq!(a.points, b.points);
            assert_eq!(a.normals, b.normals);
            assert_eq!(a.curvature, b.curvature);
            assert_eq!(a.voxel_m, b.voxel_m);
            assert_eq!(b.tree.len(), b.points.len());
            let q = a.points[a.len() / 2];
            assert_eq!(
                a.tree.nearest_within(&q, 1.0).map(|n| n.index),
                b.tree.nearest_within(&q, 1.0).map(|n| n.index)
            );
        }
    }

    #[test]
    fn truncated_or_foreign_bytes_are_refused_saying_why() {
        let (pyramid, features) = prepared();
        let bytes = encode(&pyramid, &features);
        let short = decode(&bytes[..bytes.len() - 3]).unwrap_err();
        assert!(short.contains("more bytes were expected"), "{short}");
        assert!(decode(b"nope").unwrap_err().contains("magic"));
        let mut other = bytes.clone();
        other[4..8].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
        assert!(decode(&other).unwrap_err().contains("format version"));
        let mut longer = bytes;
        longer.push(0);
        assert!(decode(&longer).unwrap_err().contains("left over"));
    }
}
