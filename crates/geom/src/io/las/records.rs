//! Decoding raw LAS point records (as stored, or as LAZ decompresses them) into
//! [`PointChunk`]s: only the bytes scan2twin keeps are touched (x, y, z,
//! intensity, colour), straight from the record buffer, in integer arithmetic
//! until the one final `f32` rounding.

use rayon::prelude::*;

use crate::io::chunk::{Colors, PointChunk};

/// Where the kept fields sit in one record of a file's point format.
#[derive(Debug, Clone, Copy)]
pub(super) struct RecordLayout {
    /// Bytes per record, extra bytes included.
    pub record_len: usize,
    /// Byte offset of red (then green, blue), when the format has colour.
    color_at: Option<usize>,
    scale: [f64; 3],
    offset: [f64; 3],
}

/// Bytes every point format starts with: x, y, z (`i32`) and intensity (`u16`).
const XYZ_INTENSITY_BYTES: usize = 14;

impl RecordLayout {
    /// `None` if the header's record length cannot hold the fields its format names.
    pub fn of(header: &las::Header) -> Option<RecordLayout> {
        let f = header.point_format();
        let color_at = f.has_color.then(|| {
            if f.is_extended {
                30
            } else {
                20 + if f.has_gps_time { 8 } else { 0 }
            }
        });
        let record_len = usize::from(f.len());
        let needed = color_at.map_or(XYZ_INTENSITY_BYTES, |c| c + 6);
        if record_len < needed {
            return None;
        }
        let t = header.transforms();
        Some(RecordLayout {
            record_len,
            color_at,
            scale: [t.x.scale, t.y.scale, t.z.scale],
            offset: [t.x.offset, t.y.offset, t.z.offset],
        })
    }

    /// The raw integer coordinates of the first record in `bytes`, if any.
    pub fn first_raw(&self, bytes: &[u8]) -> Option<[i32; 3]> {
        let r = bytes.get(..self.record_len)?;
        Some([0, 1, 2].map(|a| i32_at(r, 4 * a)))
    }

    /// The world position of raw coordinates `raw` (the chunks' origin).
    pub fn world(&self, raw: [i32; 3]) -> [f64; 3] {
        [0, 1, 2].map(|a| self.scale[a] * f64::from(raw[a]) + self.offset[a])
    }

    /// Decodes whole records of `bytes` into chunks of at most `chunk_points`,
    /// in parallel; positions are offsets from the point whose raw coordinates
    /// are `origin_raw`. A trailing partial record is ignored (callers pass whole ones).
    pub fn decode(
        &self,
        bytes: &[u8],
        origin_raw: [i32; 3],
        chunk_points: usize,
    ) -> Vec<PointChunk> {
        let origin = self.world(origin_raw);
        bytes
            .par_chunks(chunk_points.max(1) * self.record_len)
            .map(|part| self.decode_chunk(part, origin_raw, origin))
            .collect()
    }

    fn decode_chunk(&self, bytes: &[u8], origin_raw: [i32; 3], origin: [f64; 3]) -> PointChunk {
        let records = bytes.chunks_exact(self.record_len);
        let n = records.len();
        let mut points = Vec::with_capacity(n);
        let mut intensity = Vec::with_capacity(n);
        let mut colors = self.color_at.map(|_| Vec::with_capacity(n));
        let [sx, sy, sz] = self.scale;
        let [ox, oy, oz] = origin_raw.map(i64::from);
        for r in records {
            // The difference is exact in i64 even across the whole i32 range; the
            // product is the only rounding before the final f32 one.
            let d = |at: usize, o: i64| (i64::from(i32_at(r, at)) - o) as f64;
            points.push([
                (d(0, ox) * sx) as f32,
                (d(4, oy) * sy) as f32,
                (d(8, oz) * sz) as f32,
            ]);
            intensity.push(f32::from(u16_at(r, 12)));
            if let (Some(out), Some(c)) = (colors.as_mut(), self.color_at) {
                out.push([u16_at(r, c), u16_at(r, c + 2), u16_at(r, c + 4)]);
            }
        }
        PointChunk {
            origin,
            points,
            intensity: Some(intensity),
            colors: colors.map(Colors::Rgb16),
            normals: None,
            station: None,
        }
    }
}

/// Callers slice whole records whose length [`RecordLayout::of`] checked covers `at + 4`.
#[inline(always)]
fn i32_at(r: &[u8], at: usize) -> i32 {
    i32::from_le_bytes([r[at], r[at + 1], r[at + 2], r[at + 3]])
}

#[inline(always)]
fn u16_at(r: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([r[at], r[at + 1]])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_offsets_keep_sub_millimetre_precision() {
        // State-plane-like: 0.001 scale, offset in the millions.
        let layout = RecordLayout {
            record_len: 20,
            color_at: None,
            scale: [0.001, 0.001, 0.01],
            offset: [4_000_000.0, 4_000_000.0, 0.0],
        };
        let raw: [[i32; 3]; 2] = [[1_234_567, -7, 10], [1_234_568, 3_000_000, -10]];
        let mut bytes = Vec::new();
        for r in raw {
            for v in r {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
            bytes.extend_from_slice(&[0u8; 8]);
        }
        let origin_raw = layout.first_raw(&bytes).expect("a record");
        let chunks = layout.decode(&bytes, origin_raw, 1);
        assert_eq!(chunks.len(), 2);
        for (chunk, r) in chunks.iter().zip(raw) {
            let exact = layout.world(r);
            for a in 0..3 {
                let got = chunk.origin[a] + f64::from(chunk.points[0][a]);
                assert!((got - exact[a]).abs() < 1e-3, "{got} vs {}", exact[a]);
            }
        }
    }
}
