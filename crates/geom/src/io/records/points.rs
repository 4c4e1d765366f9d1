//! Decoding point records held as typed, strided columns into a [`PointCloud`].
//!
//! Every reader ends here: PLY vertex records, PCD records (interleaved, or
//! field-major after LZF decompression) and text rows (transcoded to binary)
//! are all "value `i` of this attribute lives at `base + i * stride`". This
//! module owns the parallel decode, the choice of the cloud's `f64` origin and
//! the dropping of non-finite points; readers own only their headers.

use rayon::prelude::*;

use super::scalar::{read_bits_u32, read_f32_le, read_f64, ScalarType};
use crate::cloud::PointCloud;

/// Records decoded per parallel work item: large enough to amortise the
/// scheduling, small enough to balance over a few cores.
const CHUNK_RECORDS: usize = 1 << 16;

/// Coordinates beyond this magnitude get a non-zero origin, so the `f32`
/// offsets stay well under a millimetre (the `f32` step at 1 km is 0.06 mm).
const REBASE_ABOVE_M: f64 = 1000.0;

/// Where value `i` of one attribute lives: `base + i * stride` in the buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Column {
    pub base: usize,
    pub stride: usize,
    pub ty: ScalarType,
    pub big_endian: bool,
}

impl Column {
    #[inline(always)]
    fn at(&self, i: usize) -> usize {
        self.base.wrapping_add(i.wrapping_mul(self.stride))
    }

    #[inline(always)]
    fn get(&self, bytes: &[u8], i: usize) -> f64 {
        read_f64(bytes, self.at(i), self.ty, self.big_endian)
    }

    /// True when the last of `count` values ends inside `len` bytes.
    fn fits(&self, count: usize, len: usize) -> bool {
        if count == 0 {
            return true;
        }
        (count - 1)
            .checked_mul(self.stride)
            .and_then(|v| v.checked_add(self.base))
            .and_then(|v| v.checked_add(self.ty.size()))
            .is_some_and(|end| end <= len)
    }

    fn is_f32_le(&self) -> bool {
        self.ty == ScalarType::F32 && !self.big_endian
    }
}

/// How a file stores colour.
#[derive(Debug, Clone, Copy)]
pub(crate) enum ColorSource {
    /// Three channels. 8-bit integers are taken as they are, 16-bit ones
    /// scaled down; floats are `0..=1` when `float_is_unit`, else `0..=255`.
    Channels {
        rgb: [Column; 3],
        float_is_unit: bool,
    },
    /// PCD `rgb`/`rgba`: the 32 bits of one value hold `0xAARRGGBB`.
    Packed(Column),
}

/// Which columns hold which attribute of a point.
#[derive(Debug, Clone)]
pub(crate) struct PointLayout {
    pub position: [Column; 3],
    pub normal: Option<[Column; 3]>,
    pub color: Option<ColorSource>,
    pub intensity: Option<Column>,
}

impl PointLayout {
    /// True when every column's `count` values lie inside `len` bytes.
    pub(crate) fn fits(&self, count: usize, len: usize) -> bool {
        let mut columns: Vec<Column> = self.position.to_vec();
        columns.extend(self.normal.iter().flatten());
        match self.color {
            Some(ColorSource::Channels { rgb, .. }) => columns.extend(rgb),
            Some(ColorSource::Packed(c)) => columns.push(c),
            None => {}
        }
        columns.extend(self.intensity);
        columns.iter().all(|c| c.fits(count, len))
    }
}

/// A decoded cloud and which records survived.
#[derive(Debug)]
pub(crate) struct Decoded {
    /// Finite points only.
    pub cloud: PointCloud,
    /// For each record, whether it was kept; `None` when all were.
    pub kept: Option<Vec<bool>>,
}

/// Records whose bounds choose a file's origin: the first this many. A
/// streamed file is decoded a block at a time, so the origin cannot wait for
/// the whole file's bounds; taking it from a fixed prefix gives whole-file and
/// chunked reads (of any chunk size) the very same origin and offsets.
pub(crate) const ORIGIN_SAMPLE_RECORDS: usize = 1 << 16;

/// Decodes `count` records, the origin chosen from the first
/// [`ORIGIN_SAMPLE_RECORDS`] of them. Callers check [`PointLayout::fits`]
/// first; a value past the end would read as NaN and its point be dropped,
/// never panic.
pub(crate) fn decode(bytes: &[u8], count: usize, layout: &PointLayout) -> Decoded {
    let origin = sample_origin(bytes, count, &layout.position);
    decode_at(bytes, count, layout, origin)
}

/// The origin for records whose first ones are these `count`: zero near zero,
/// else the centre of the first [`ORIGIN_SAMPLE_RECORDS`]' bounds in whole metres.
pub(crate) fn sample_origin(bytes: &[u8], count: usize, cols: &[Column; 3]) -> [f64; 3] {
    let stats = (0..count.min(ORIGIN_SAMPLE_RECORDS))
        .into_par_iter()
        .with_min_len(CHUNK_RECORDS / 4)
        .fold(
            || PositionStats::EMPTY,
            |mut s, i| {
                s.add(cols.map(|c| c.get(bytes, i)));
                s
            },
        )
        .reduce(|| PositionStats::EMPTY, PositionStats::merge);
    choose_origin(&stats)
}

/// Decodes `count` records as offsets from `origin`.
pub(crate) fn decode_at(
    bytes: &[u8],
    count: usize,
    layout: &PointLayout,
    origin: [f64; 3],
) -> Decoded {
    let (mut points, non_finite) = decode_positions(bytes, count, &layout.position, origin);
    let mut normals = layout.normal.map(|cols| {
        (0..count)
            .into_par_iter()
            .map(|i| cols.map(|c| c.get(bytes, i) as f32))
            .collect::<Vec<_>>()
    });
    let mut colors = layout
        .color
        .map(|source| decode_colors(bytes, count, source));
    let mut intensity = layout.intensity.map(|c| {
        (0..count)
            .into_par_iter()
            .map(|i| c.get(bytes, i) as f32)
            .collect::<Vec<_>>()
    });

    let kept = if non_finite == 0 {
        None
    } else {
        let kept: Vec<bool> = points.par_iter().map(is_finite).collect();
        retain_kept(&mut points, &kept);
        normals.iter_mut().for_each(|v| retain_kept(v, &kept));
        colors.iter_mut().for_each(|v| retain_kept(v, &kept));
        intensity.iter_mut().for_each(|v| retain_kept(v, &kept));
        Some(kept)
    };
    let cloud = PointCloud {
        origin,
        points,
        normals,
        colors,
        intensity,
        sensor_origins: Vec::new(),
    };
    Decoded { cloud, kept }
}

fn is_finite(p: &[f32; 3]) -> bool {
    p.iter().all(|v| v.is_finite())
}

/// Keeps the entries whose `kept` flag is set (both in record order).
pub(crate) fn retain_kept<T>(values: &mut Vec<T>, kept: &[bool]) {
    let mut flags = kept.iter();
    values.retain(|_| flags.next().copied().unwrap_or(false));
}

/// Bounds of the finite positions, and how many were not finite.
#[derive(Debug, Clone, Copy)]
struct PositionStats {
    min: [f64; 3],
    max: [f64; 3],
    non_finite: usize,
}

impl PositionStats {
    const EMPTY: PositionStats = PositionStats {
        min: [f64::INFINITY; 3],
        max: [f64::NEG_INFINITY; 3],
        non_finite: 0,
    };

    #[inline(always)]
    fn add(&mut self, p: [f64; 3]) {
        if p.iter().all(|v| v.is_finite()) {
            for (k, v) in p.into_iter().enumerate() {
                self.min[k] = self.min[k].min(v);
                self.max[k] = self.max[k].max(v);
            }
        } else {
            self.non_finite += 1;
        }
    }

    fn merge(a: PositionStats, b: PositionStats) -> PositionStats {
        PositionStats {
            min: [0, 1, 2].map(|k| a.min[k].min(b.min[k])),
            max: [0, 1, 2].map(|k| a.max[k].max(b.max[k])),
            non_finite: a.non_finite + b.non_finite,
        }
    }
}

/// Decodes positions as offsets from `origin` (rounded to `f32` once); returns
/// them (non-finite ones included, also those too far for an `f32`) and how
/// many are not finite.
fn decode_positions(
    bytes: &[u8],
    count: usize,
    cols: &[Column; 3],
    origin: [f64; 3],
) -> (Vec<[f32; 3]>, usize) {
    let f32_le = cols.iter().all(Column::is_f32_le);
    let mut points = vec![[0f32; 3]; count];
    let non_finite = points
        .par_chunks_mut(CHUNK_RECORDS)
        .enumerate()
        .map(|(chunk, out)| {
            let first = chunk * CHUNK_RECORDS;
            let mut non_finite = 0usize;
            for (k, p) in out.iter_mut().enumerate() {
                let i = first + k;
                *p = if f32_le && origin == [0.0; 3] {
                    // The fast path: little-endian f32 straight into place.
                    cols.map(|c| read_f32_le(bytes, c.at(i)))
                } else {
                    let w = cols.map(|c| c.get(bytes, i));
                    [0, 1, 2].map(|k| (w[k] - origin[k]) as f32)
                };
                non_finite += usize::from(!is_finite(p));
            }
            non_finite
        })
        .sum();
    (points, non_finite)
}

/// Zero when the cloud lies near zero; otherwise the centre of its bounds
/// rounded to whole metres, so offsets are small and the origin is readable.
fn choose_origin(stats: &PositionStats) -> [f64; 3] {
    let far = (0..3).any(|k| {
        stats.min[k] <= stats.max[k] && stats.min[k].abs().max(stats.max[k].abs()) > REBASE_ABOVE_M
    });
    if !far {
        return [0.0; 3];
    }
    [0, 1, 2].map(|k| ((stats.min[k] + stats.max[k]) * 0.5).round())
}

fn decode_colors(bytes: &[u8], count: usize, source: ColorSource) -> Vec<[u8; 3]> {
    match source {
        ColorSource::Packed(col) => (0..count)
            .into_par_iter()
            .map(|i| {
                let bits = read_bits_u32(bytes, col.at(i));
                [(bits >> 16) as u8, (bits >> 8) as u8, bits as u8]
            })
            .collect(),
        ColorSource::Channels { rgb, float_is_unit } => (0..count)
            .into_par_iter()
            .map(|i| rgb.map(|c| channel_to_u8(c.get(bytes, i), c.ty, float_is_unit)))
            .collect(),
    }
}

/// One colour channel as 8 bits: 16-bit values scaled by 255/65535, unit
/// floats by 255, anything else clamped (NaN becomes 0).
fn channel_to_u8(value: f64, ty: ScalarType, float_is_unit: bool) -> u8 {
    let scaled = match ty {
        ScalarType::U16 => value / 257.0,
        ScalarType::F32 | ScalarType::F64 if float_is_unit => value * 255.0,
        _ => value,
    };
    // `as` saturates and maps NaN to 0, which is what a broken channel should be.
    scaled.round().clamp(0.0, 255.0) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    fn col(base: usize, stride: usize, ty: ScalarType) -> Column {
        Column {
            base,
            stride,
            ty,
            big_endian: false,
        }
    }

    #[test]
    fn far_double_coordinates_get_an_origin_and_keep_millimetres() {
        let mut bytes = Vec::new();
        for p in [
            [500_000.123_4f64, 5_400_000.987_6, 101.5],
            [500_010.0, 5_400_020.0, 99.0],
            [f64::NAN, 0.0, 0.0],
        ] {
            for v in p {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
        let ty = ScalarType::F64;
        let layout = PointLayout {
            position: [col(0, 24, ty), col(8, 24, ty), col(16, 24, ty)],
            normal: None,
            color: None,
            intensity: None,
        };
        let decoded = decode(&bytes, 3, &layout);
        assert_eq!(decoded.cloud.len(), 2);
        assert_eq!(decoded.kept, Some(vec![true, true, false]));
        assert_eq!(decoded.cloud.origin, [500_005.0, 5_400_010.0, 100.0]);
        let w = decoded.cloud.world(0);
        assert!((w[0] - 500_000.123_4).abs() < 1e-5 && (w[1] - 5_400_000.987_6).abs() < 1e-5);
    }

    #[test]
    fn colours_scale_by_type() {
        assert_eq!(channel_to_u8(65535.0, ScalarType::U16, true), 255);
        assert_eq!(channel_to_u8(0.5, ScalarType::F32, true), 128);
        assert_eq!(channel_to_u8(200.0, ScalarType::F32, false), 200);
        assert_eq!(channel_to_u8(f64::NAN, ScalarType::F32, true), 0);
        assert_eq!(channel_to_u8(-5.0, ScalarType::I8, true), 0);
    }

    #[test]
    fn column_bounds_checks_do_not_overflow() {
        assert!(!col(usize::MAX, 4, ScalarType::F32).fits(2, 100));
        assert!(col(0, 12, ScalarType::F32).fits(2, 16));
        assert!(!col(0, 12, ScalarType::F32).fits(2, 15));
    }
}
