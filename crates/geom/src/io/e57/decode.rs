//! Turning a scan's bit streams into world-frame points: which prototype field
//! is which ([`Layout`]), how a field's raw bits become a number ([`Column`]),
//! and the per-point pass that drops invalid points, applies the scan's pose and
//! maps colours, run in parallel over ranges of points.
//!
//! Values are read straight from the packed streams, never through a per-point
//! record: nothing is allocated per point, and fields the reader does not keep
//! are not decoded at all.

use e57::{RecordDataType, RecordName};
use rayon::prelude::*;

use super::color::ValueRange;
use super::stream::BitStream;
use super::Pose;
use crate::io::chunk::{Colors, PointChunk};

/// How one field's raw bits become its value.
#[derive(Debug, Clone, Copy)]
pub(super) enum Column {
    Double,
    Single,
    Integer { min: i64 },
    Scaled { min: i64, scale: f64, offset: f64 },
}

impl Column {
    pub fn of(data_type: &RecordDataType) -> Column {
        match *data_type {
            RecordDataType::Double { .. } => Column::Double,
            RecordDataType::Single { .. } => Column::Single,
            RecordDataType::Integer { min, .. } => Column::Integer { min },
            RecordDataType::ScaledInteger {
                min, scale, offset, ..
            } => Column::Scaled { min, scale, offset },
        }
    }

    /// Bits a value takes in its stream (the e57 standard's rule: zero when the
    /// range holds one value).
    pub fn bits(data_type: &RecordDataType) -> u64 {
        match *data_type {
            RecordDataType::Double { .. } => 64,
            RecordDataType::Single { .. } => 32,
            RecordDataType::Integer { min, max }
            | RecordDataType::ScaledInteger { min, max, .. } => {
                let range = i128::from(max) - i128::from(min);
                if range <= 0 {
                    0
                } else {
                    u64::from(range.ilog2()) + 1
                }
            }
        }
    }

    fn int(min: i64, raw: u64) -> i64 {
        (i128::from(min) + i128::from(raw)) as i64
    }

    #[inline]
    fn f64_of(self, raw: u64) -> f64 {
        match self {
            Column::Double => f64::from_bits(raw),
            Column::Single => f64::from(f32::from_bits(raw as u32)),
            Column::Integer { min } => Column::int(min, raw) as f64,
            Column::Scaled { min, scale, offset } => Column::int(min, raw) as f64 * scale + offset,
        }
    }

    /// As the `e57` crate reads invalid-state flags: floats (PDAL writes them) truncated.
    #[inline]
    fn i64_of(self, raw: u64) -> i64 {
        match self {
            Column::Integer { min } => Column::int(min, raw),
            other => other.f64_of(raw) as i64,
        }
    }
}

/// Where each attribute sits in a scan's prototype and how to scale it.
#[derive(Debug, Clone)]
pub(super) struct Layout {
    pub columns: Vec<Column>,
    pub cartesian: Option<([usize; 3], Option<usize>)>,
    pub spherical: Option<([usize; 3], Option<usize>)>,
    pub color: Option<([usize; 3], Option<usize>, [ValueRange; 3])>,
    pub intensity: Option<(usize, Option<usize>)>,
    pub normal: Option<[usize; 3]>,
}

impl Layout {
    pub fn of(scan: &e57::PointCloud) -> Result<Layout, String> {
        let proto = &scan.prototype;
        let find = |name: RecordName| proto.iter().position(|r| r.name == name);
        let find_ext = |tag: &str| {
            proto
                .iter()
                .position(|r| matches!(&r.name, RecordName::Unknown { name, .. } if name == tag))
        };
        let triple = |a: Option<usize>, b: Option<usize>, c: Option<usize>| Some([a?, b?, c?]);
        let cartesian = triple(
            find(RecordName::CartesianX),
            find(RecordName::CartesianY),
            find(RecordName::CartesianZ),
        )
        .map(|xyz| (xyz, find(RecordName::CartesianInvalidState)));
        let spherical = triple(
            find(RecordName::SphericalRange),
            find(RecordName::SphericalAzimuth),
            find(RecordName::SphericalElevation),
        )
        .map(|rae| (rae, find(RecordName::SphericalInvalidState)));
        if cartesian.is_none() && spherical.is_none() {
            return Err(
                "has neither cartesianX/Y/Z nor sphericalRange/Azimuth/Elevation fields".into(),
            );
        }
        let color = triple(
            find(RecordName::ColorRed),
            find(RecordName::ColorGreen),
            find(RecordName::ColorBlue),
        )
        .map(|rgb| {
            let limits = scan.color_limits.as_ref();
            let channel = |i: usize| {
                let (min, max) = match limits {
                    Some(l) => [
                        (&l.red_min, &l.red_max),
                        (&l.green_min, &l.green_max),
                        (&l.blue_min, &l.blue_max),
                    ][i],
                    None => (&None, &None),
                };
                ValueRange::for_channel(min, max, &proto[rgb[i]].data_type)
            };
            (
                rgb,
                find(RecordName::IsColorInvalid),
                [channel(0), channel(1), channel(2)],
            )
        });
        let intensity =
            find(RecordName::Intensity).map(|i| (i, find(RecordName::IsIntensityInvalid)));
        let normal = triple(
            find_ext("normalX"),
            find_ext("normalY"),
            find_ext("normalZ"),
        );
        Ok(Layout {
            columns: proto.iter().map(|r| Column::of(&r.data_type)).collect(),
            cartesian,
            spherical,
            color,
            intensity,
            normal,
        })
    }

    /// The prototype fields this layout reads.
    pub fn used_fields(&self) -> Vec<usize> {
        let mut used = Vec::new();
        let mut add = |i: Option<usize>| used.extend(i);
        if let Some((xyz, s)) = self.cartesian {
            xyz.iter().for_each(|&i| add(Some(i)));
            add(s);
        }
        if let Some((rae, s)) = self.spherical {
            rae.iter().for_each(|&i| add(Some(i)));
            add(s);
        }
        if let Some((rgb, s, _)) = self.color {
            rgb.iter().for_each(|&i| add(Some(i)));
            add(s);
        }
        if let Some((i, s)) = self.intensity {
            add(Some(i));
            add(s);
        }
        if let Some(n) = self.normal {
            n.iter().for_each(|&i| add(Some(i)));
        }
        used.sort_unstable();
        used.dedup();
        used
    }
}

/// The streams of one window and how to read them, shared by the parallel pass.
pub(super) struct Window<'a> {
    pub layout: &'a Layout,
    pub streams: &'a [Option<BitStream>],
    pub world_from_scan: Pose,
    pub station: usize,
}

impl Window<'_> {
    #[inline]
    fn f64(&self, field: usize, i: u64) -> f64 {
        let raw = self.streams[field].as_ref().map_or(0, |s| s.raw(i));
        self.layout.columns[field].f64_of(raw)
    }

    #[inline]
    fn state(&self, field: Option<usize>, i: u64) -> i64 {
        field.map_or(0, |f| {
            let raw = self.streams[f].as_ref().map_or(0, |s| s.raw(i));
            self.layout.columns[f].i64_of(raw)
        })
    }

    /// Point `i`'s position in the world frame, `None` if invalid or not finite.
    #[inline]
    pub fn world(&self, i: u64) -> Option<[f64; 3]> {
        let l = self.layout;
        let mut local = None;
        if let Some((xyz, state)) = l.cartesian {
            if self.state(state, i) == 0 {
                local = Some(xyz.map(|f| self.f64(f, i)));
            }
        }
        if local.is_none() {
            if let Some((rae, state)) = l.spherical {
                if self.state(state, i) == 0 {
                    let [range, azimuth, elevation] = rae.map(|f| self.f64(f, i));
                    let horizontal = range * elevation.cos();
                    local = Some([
                        horizontal * azimuth.cos(),
                        horizontal * azimuth.sin(),
                        range * elevation.sin(),
                    ]);
                }
            }
        }
        let world = self.world_from_scan.apply(local?);
        world.iter().all(|c| c.is_finite()).then_some(world)
    }

    /// Decodes points `0..n` into chunks of at most `chunk_points`, in parallel,
    /// as offsets from `origin`.
    pub fn decode(&self, n: u64, origin: [f64; 3], chunk_points: usize) -> Vec<PointChunk> {
        let step = chunk_points.max(1) as u64;
        let pieces: Vec<u64> = (0..n.div_ceil(step)).collect();
        pieces
            .par_iter()
            .map(|&k| self.decode_range(k * step..((k + 1) * step).min(n), origin))
            .collect()
    }

    /// One field's values for `range`, decoded in one tight loop per field
    /// (byte-aligned doubles and floats straight from the bytes).
    fn column(&self, field: usize, range: &std::ops::Range<u64>) -> Vec<f64> {
        let n = (range.end - range.start) as usize;
        let Some(stream) = self.streams[field].as_ref() else {
            return vec![0.0; n];
        };
        let column = self.layout.columns[field];
        let first_bit = stream.bit_pos + range.start * stream.bits;
        let aligned = |width: u64| {
            (stream.bits == width && first_bit.is_multiple_of(8))
                .then(|| stream.bytes.get((first_bit / 8) as usize..))
                .flatten()
                .filter(|b| b.len() as u64 >= n as u64 * width / 8)
        };
        match column {
            Column::Double => {
                if let Some(bytes) = aligned(64) {
                    return bytes
                        .chunks_exact(8)
                        .take(n)
                        .map(|b| {
                            f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]])
                        })
                        .collect();
                }
            }
            Column::Single => {
                if let Some(bytes) = aligned(32) {
                    return bytes
                        .chunks_exact(4)
                        .take(n)
                        .map(|b| f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])))
                        .collect();
                }
            }
            _ => {}
        }
        range
            .clone()
            .map(|i| column.f64_of(stream.raw(i)))
            .collect()
    }

    fn decode_range(&self, range: std::ops::Range<u64>, origin: [f64; 3]) -> PointChunk {
        let l = self.layout;
        let n = (range.end - range.start) as usize;
        let col = |f: usize| self.column(f, &range);
        // Invalid states as the `e57` crate reads them: truncated to an integer.
        let valid =
            |f: Option<usize>| f.map(|f| col(f).iter().map(|&v| v as i64 == 0).collect::<Vec<_>>());
        let cartesian = l.cartesian.map(|(xyz, state)| (xyz.map(col), valid(state)));
        let spherical = l.spherical.map(|(rae, state)| (rae.map(col), valid(state)));
        let normal = l.normal.map(|n| n.map(col));
        let color = l
            .color
            .as_ref()
            .map(|(rgb, state, ranges)| (rgb.map(col), valid(*state), *ranges));
        let intensity_in = l.intensity.map(|(f, state)| (col(f), valid(state)));
        let is_valid = |v: &Option<Vec<bool>>, j: usize| v.as_ref().is_none_or(|v| v[j]);

        let mut points = Vec::with_capacity(n);
        let mut normals = normal.as_ref().map(|_| Vec::with_capacity(n));
        let mut colors = color.as_ref().map(|_| Vec::with_capacity(n));
        let mut intensity = intensity_in.as_ref().map(|_| Vec::with_capacity(n));
        for j in 0..n {
            let local = match (&cartesian, &spherical) {
                (Some((c, state)), _) if is_valid(state, j) => [c[0][j], c[1][j], c[2][j]],
                (_, Some((s, state))) if is_valid(state, j) => {
                    let (range, azimuth, elevation) = (s[0][j], s[1][j], s[2][j]);
                    let horizontal = range * elevation.cos();
                    [
                        horizontal * azimuth.cos(),
                        horizontal * azimuth.sin(),
                        range * elevation.sin(),
                    ]
                }
                _ => continue,
            };
            let world = self.world_from_scan.apply(local);
            if !world.iter().all(|c| c.is_finite()) {
                continue;
            }
            points.push([0, 1, 2].map(|a| (world[a] - origin[a]) as f32));
            if let (Some(out), Some(nc)) = (normals.as_mut(), normal.as_ref()) {
                let local = [nc[0][j], nc[1][j], nc[2][j]];
                out.push(self.world_from_scan.rotate(local).map(|c| c as f32));
            }
            if let (Some(out), Some((rgb, state, ranges))) = (colors.as_mut(), color.as_ref()) {
                // A point with an invalid colour still has a position; black keeps
                // the colour array aligned with the points.
                out.push(if is_valid(state, j) {
                    [0, 1, 2].map(|c| ranges[c].to_u8(rgb[c][j]))
                } else {
                    [0, 0, 0]
                });
            }
            if let (Some(out), Some((v, state))) = (intensity.as_mut(), intensity_in.as_ref()) {
                out.push(if is_valid(state, j) { v[j] as f32 } else { 0.0 });
            }
        }
        PointChunk {
            origin,
            points,
            intensity,
            colors: colors.map(Colors::Rgb8),
            normals,
            station: Some(self.station),
        }
    }
}
