//! Voxel-grid downsampling: one point per occupied voxel, at the centroid of
//! the points that fell into it (as PCL's `VoxelGrid` and Open3D's
//! `voxel_down_sample`).
//!
//! Cells are keyed by their integer coordinates in a hash map. The grid origin
//! is shifted by a fraction of a voxel (half by default): scanned floors and
//! walls often sit exactly on round coordinates such as z = 0, and a plane on a
//! cell boundary would straddle two layers of cells and double the output.
//! Output order is the order in which cells are first met in the input, so the
//! same input always gives the same bytes.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use super::PointCloud;

/// Parameters of [`downsample`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoxelParams {
    /// Edge length of a voxel, metres. Default 0.05.
    pub voxel_m: f32,
    /// Shift of the grid origin in voxels along every axis, in [0, 1). Default 0.5:
    /// a plane on a round coordinate then lies in the middle of a cell layer.
    pub grid_offset_voxels: f32,
}

impl Default for VoxelParams {
    fn default() -> Self {
        VoxelParams {
            voxel_m: 0.05,
            grid_offset_voxels: 0.5,
        }
    }
}

impl VoxelParams {
    pub fn new(voxel_m: f32) -> Self {
        VoxelParams {
            voxel_m,
            ..Default::default()
        }
    }
}

/// Downsampled points, with averaged (re-normalised) normals when the input had them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Downsampled {
    pub points: Vec<[f32; 3]>,
    pub normals: Option<Vec<[f32; 3]>>,
}

/// A fast, deterministic hasher for integer voxel keys (FxHash's multiply-rotate).
#[derive(Default)]
pub struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    /// Eight bytes per round: a key `[i64; 3]` hashes its bytes in one call, so
    /// a byte per round would cost 24 rounds instead of 3.
    fn write(&mut self, bytes: &[u8]) {
        let mut words = bytes.chunks_exact(8);
        for w in &mut words {
            let mut b = [0u8; 8];
            b.copy_from_slice(w);
            self.write_u64(u64::from_le_bytes(b));
        }
        for b in words.remainder() {
            self.write_u64(*b as u64);
        }
    }
    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }
    fn write_i64(&mut self, v: i64) {
        self.write_u64(v as u64);
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

pub(crate) type KeyMap<V> = HashMap<[i64; 3], V, BuildHasherDefault<KeyHasher>>;

/// The integer cell of `p` in a grid of `voxel_m` shifted by `offset_voxels`.
pub(crate) fn cell_of(p: &[f32; 3], voxel_m: f32, offset_voxels: f32) -> [i64; 3] {
    let inv = 1.0 / voxel_m as f64;
    let off = offset_voxels as f64;
    [0, 1, 2].map(|a| floor_i64(p[a] as f64 * inv + off))
}

/// `x.floor() as i64`, bit for bit (saturating, NaN to 0), without the libm
/// call that `floor` becomes on x86-64 without SSE4.1: the grids of the
/// segmentation and the voxel filters take it for every point of a scan.
#[inline]
pub fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    // `t` is `x` truncated (exactly representable: |x| < 2⁵² or x is integral);
    // below zero a fraction truncates upwards.
    if (t as f64) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// Centroid per occupied voxel. A non-positive or non-finite `voxel_m` returns the
/// input unchanged (nothing to merge); non-finite points are dropped.
pub fn downsample(
    points: &[[f32; 3]],
    normals: Option<&[[f32; 3]]>,
    params: &VoxelParams,
) -> Downsampled {
    let normals = normals.filter(|n| n.len() == points.len());
    if !(params.voxel_m > 0.0 && params.voxel_m.is_finite()) {
        let keep: Vec<usize> = (0..points.len())
            .filter(|&i| points[i].iter().all(|c| c.is_finite()))
            .collect();
        return Downsampled {
            points: keep.iter().map(|&i| points[i]).collect(),
            normals: normals.map(|n| keep.iter().map(|&i| n[i]).collect()),
        };
    }
    // Per cell: position sum (f64 for precision), normal sum, count.
    struct Acc {
        sum: [f64; 3],
        normal: [f32; 3],
        count: u32,
    }
    let mut index: KeyMap<usize> = KeyMap::default();
    index.reserve(points.len() / 4);
    let mut cells: Vec<Acc> = Vec::new();
    for (i, p) in points.iter().enumerate() {
        if !p.iter().all(|c| c.is_finite()) {
            continue;
        }
        let key = cell_of(p, params.voxel_m, params.grid_offset_voxels);
        let slot = *index.entry(key).or_insert_with(|| {
            cells.push(Acc {
                sum: [0.0; 3],
                normal: [0.0; 3],
                count: 0,
            });
            cells.len() - 1
        });
        let acc = &mut cells[slot];
        for a in 0..3 {
            acc.sum[a] += p[a] as f64;
        }
        if let Some(n) = normals {
            // Average normals of one orientation: flip those facing against the first.
            let s = if acc.count > 0 && dot(&acc.normal, &n[i]) < 0.0 {
                -1.0
            } else {
                1.0
            };
            for a in 0..3 {
                acc.normal[a] += s * n[i][a];
            }
        }
        acc.count += 1;
    }
    let out_points = cells
        .iter()
        .map(|c| c.sum.map(|s| (s / c.count as f64) as f32))
        .collect();
    let out_normals = normals.map(|_| cells.iter().map(|c| normalized(c.normal)).collect());
    Downsampled {
        points: out_points,
        normals: out_normals,
    }
}

/// [`downsample`] on a whole cloud: keeps the origin and sensor positions (the
/// per-station index ranges no longer apply and are cleared), drops colour and intensity.
pub fn downsample_cloud(cloud: &PointCloud, params: &VoxelParams) -> PointCloud {
    let d = downsample(&cloud.points, cloud.normals.as_deref(), params);
    PointCloud {
        origin: cloud.origin,
        points: d.points,
        normals: d.normals,
        colors: None,
        intensity: None,
        sensor_origins: cloud
            .sensor_origins
            .iter()
            .map(|s| super::SensorOrigin {
                points: 0..0,
                ..s.clone()
            })
            .collect(),
    }
}

fn dot(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `v` at unit length; +z when it has none (a voxel whose normals cancel) or
/// is not finite. Shared by the streamed voxel grid (`ingest::voxels`).
pub(crate) fn normalized(v: [f32; 3]) -> [f32; 3] {
    let n = dot(&v, &v).sqrt();
    if n > 0.0 && n.is_finite() {
        v.map(|c| c / n)
    } else {
        [0.0, 0.0, 1.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_at_zero_gives_one_layer() {
        // A floor sampled exactly on z = 0 with jitter of ±1 mm either side.
        let pts: Vec<[f32; 3]> = (0..1000)
            .map(|i| {
                [
                    (i % 100) as f32 * 0.01,
                    (i / 100) as f32 * 0.01,
                    if i % 2 == 0 { 0.001 } else { -0.001 },
                ]
            })
            .collect();
        let d = downsample(&pts, None, &VoxelParams::new(0.1));
        let flat: Vec<[f32; 3]> = pts.iter().map(|p| [p[0], p[1], 0.0]).collect();
        let one_layer = downsample(&flat, None, &VoxelParams::new(0.1)).points.len();
        assert_eq!(
            d.points.len(),
            one_layer,
            "the jitter about z = 0 must not split the layer"
        );
        let unshifted = VoxelParams {
            voxel_m: 0.1,
            grid_offset_voxels: 0.0,
        };
        let flat_unshifted = downsample(&flat, None, &unshifted).points.len();
        assert_eq!(
            downsample(&pts, None, &unshifted).points.len(),
            2 * flat_unshifted,
            "unshifted, it doubles"
        );
        assert!(d.points.iter().all(|p| p[2].abs() < 1e-3));
    }

    #[test]
    fn centroids_and_normals_and_order() {
        let pts = [[0.01, 0.01, 0.01], [0.03, 0.01, 0.01], [1.0, 1.0, 1.0]];
        let nrm = [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]];
        let d = downsample(&pts, Some(&nrm), &VoxelParams::new(0.1));
        assert_eq!(d.points.len(), 2);
        assert!((d.points[0][0] - 0.02).abs() < 1e-6);
        let n = d.normals.unwrap();
        assert!((n[0][2].abs() - 1.0).abs() < 1e-6);
        assert_eq!(n[1], [1.0, 0.0, 0.0]);
    }

    #[test]
    fn floor_i64_is_floor_as_i64() {
        let mut rng = crate::rng::Rng::new(9);
        let mut xs: Vec<f64> = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            -1.0 - f64::EPSILON,
            1e-300,
            -1e-300,
            4503599627370495.5,
            -4503599627370495.5,
            9.3e18,
            -9.3e18,
            i64::MIN as f64,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MAX,
            f64::MIN,
        ];
        xs.extend((0..10_000).map(|_| rng.range(-1e4, 1e4)));
        xs.extend((0..1000).map(|k| k as f64 * 0.1 - 50.0));
        for x in xs {
            assert_eq!(floor_i64(x), x.floor() as i64, "{x:e}");
        }
    }

    #[test]
    fn empty_and_degenerate_inputs() {
        assert!(downsample(&[], None, &VoxelParams::default())
            .points
            .is_empty());
        let pts = [[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0]];
        assert_eq!(
            downsample(&pts, None, &VoxelParams::new(0.0)).points.len(),
            1
        );
        assert_eq!(
            downsample(&pts, None, &VoxelParams::new(0.1)).points.len(),
            1
        );
    }
}
