//! A compact shape descriptor per model, computed at import and stored in the
//! catalogue, so that preselection can rank a 1 000-model library by shape
//! as well as size without reading any model's samples (issue 14 item 5).
//!
//! The descriptor is the **slice occupancy profile**: the object's height
//! is cut into [`BINS`] equal slices, the footprint into square cells (≈ 1/30
//! of the object's diagonal, 2–15 cm), and each slice counts the cells its
//! surface points touch; the profile is those counts over the largest one.
//! A closed cabinet touches only its outline between floor and top, a rack
//! its four posts between full shelves, a table its legs under a full top.
//! It does not depend on how the object is turned about z, and a scan
//! computes the same thing from the points it saw
//! ([`ShapeDescriptor::of_points`] serves both): a face the scanner did not
//! see drops cells from every slice it spans alike, which leaves the profile
//! nearly as it is. A scaled or stretched copy of a model keeps its profile
//! and is told apart by its size instead.
//!
//! Stored as bytes with [`FORMAT_VERSION`]: a stored descriptor of another
//! version is computed again from the model's samples (the bank does that
//! when it opens the catalogue; see `register::bank`).

/// Height slices of the profile.
pub const BINS: usize = 10;

/// The layout and meaning of a stored descriptor; bump it whenever either
/// changes, so stored ones are recomputed (1 was a column-top profile that
/// could not tell a rack with a top shelf from a closed cabinet).
pub const FORMAT_VERSION: u32 = 2;

/// Leading bytes of every encoding.
const MAGIC: &[u8; 4] = b"S2TD";

/// Column grid cell as a share of the object's diagonal, and its bounds (m).
const CELL_SHARE: f64 = 1.0 / 30.0;
const CELL_MIN_M: f64 = 0.02;
const CELL_MAX_M: f64 = 0.15;

/// A model's (or a region's) shape in a few numbers; see the module doc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapeDescriptor {
    /// Per height slice (bottom first), the footprint cells it touches over
    /// the most any slice touches (0–1; all 0 for an empty or flat object).
    pub slices: [f32; BINS],
}

impl ShapeDescriptor {
    /// The descriptor of surface points standing on `base_z` (same frame).
    pub fn of_points(points: &[[f32; 3]], base_z: f64) -> ShapeDescriptor {
        let mut slices = [0.0f32; BINS];
        let Some((lo, hi)) = bounds(points) else {
            return ShapeDescriptor { slices };
        };
        let height_m = hi[2] - base_z;
        let diagonal_m = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt();
        if height_m <= 1e-6 || diagonal_m <= 1e-6 {
            return ShapeDescriptor { slices };
        }
        let cell_m = (diagonal_m * CELL_SHARE).clamp(CELL_MIN_M, CELL_MAX_M);
        let mut cells: std::collections::BTreeSet<(usize, i64, i64)> = Default::default();
        for p in points {
            let slice = (((p[2] as f64 - base_z) / height_m) * BINS as f64)
                .floor()
                .clamp(0.0, BINS as f64 - 1.0) as usize;
            cells.insert((
                slice,
                ((p[0] as f64 - lo[0]) / cell_m).floor() as i64,
                ((p[1] as f64 - lo[1]) / cell_m).floor() as i64,
            ));
        }
        for (slice, _, _) in &cells {
            slices[*slice] += 1.0;
        }
        let most = slices.iter().copied().fold(0.0f32, f32::max).max(1.0);
        for v in &mut slices {
            *v /= most;
        }
        ShapeDescriptor { slices }
    }

    /// How different two profiles are: the mean difference per slice, 0
    /// (same) to 1.
    pub fn distance(&self, other: &ShapeDescriptor) -> f64 {
        self.slices
            .iter()
            .zip(&other.slices)
            .map(|(a, b)| (a - b).abs() as f64)
            .sum::<f64>()
            / BINS as f64
    }

    /// The bytes stored in the catalogue: magic, version, bin count, shares (little-endian).
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(12 + 4 * BINS);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(BINS as u32).to_le_bytes());
        for v in self.slices {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out
    }

    /// Inverse of [`ShapeDescriptor::encode`]; the error says what is wrong with the bytes.
    pub fn decode(bytes: &[u8]) -> Result<ShapeDescriptor, String> {
        let word = |i: usize| -> Result<[u8; 4], String> {
            bytes
                .get(4 * i..4 * i + 4)
                .and_then(|b| b.try_into().ok())
                .ok_or_else(|| format!("ends at byte {} inside word {i}", bytes.len()))
        };
        if word(0)? != *MAGIC {
            return Err("not a shape descriptor (bad magic)".into());
        }
        let version = u32::from_le_bytes(word(1)?);
        if version != FORMAT_VERSION {
            return Err(format!(
                "format version {version}, this build reads {FORMAT_VERSION}"
            ));
        }
        let bins = u32::from_le_bytes(word(2)?) as usize;
        if bins != BINS || bytes.len() != 12 + 4 * BINS {
            return Err(format!(
                "{bins} bins in {} bytes, expected {BINS} bins in {} bytes",
                bytes.len(),
                12 + 4 * BINS
            ));
        }
        let mut slices = [0.0f32; BINS];
        for (k, v) in slices.iter_mut().enumerate() {
            *v = f32::from_le_bytes(word(3 + k)?);
        }
        Ok(ShapeDescriptor { slices })
    }
}

fn bounds(points: &[[f32; 3]]) -> Option<([f64; 3], [f64; 3])> {
    let first = points.first()?.map(f64::from);
    Some(points.iter().fold((first, first), |(lo, hi), p| {
        (
            std::array::from_fn(|k| lo[k].min(p[k] as f64)),
            std::array::from_fn(|k| hi[k].max(p[k] as f64)),
        )
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{parametric, ModelShape};
    use crate::model::samples::{sample_shape, SampleParams};

    fn points_of(mesh: crate::mesh::Mesh) -> Vec<[f32; 3]> {
        let shape = ModelShape::Mesh(mesh);
        sample_shape(&shape, 0.02, 7, &SampleParams::default())
            .unwrap()
            .points
    }

    #[test]
    fn same_model_gives_the_same_descriptor_and_a_turn_barely_changes_it() {
        let a = ShapeDescriptor::of_points(&points_of(parametric::rack()), 0.0);
        let b = ShapeDescriptor::of_points(&points_of(parametric::rack()), 0.0);
        assert_eq!(a, b);
        assert_eq!(a.slices.iter().copied().fold(0.0, f32::max), 1.0);
        let mut turned = parametric::rack();
        let (s, c) = 0.5f64.sin_cos();
        turned.map_vertices(|p| [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]]);
        let t = ShapeDescriptor::of_points(&points_of(turned), 0.0);
        assert!(a.distance(&t) < 0.1, "{}", a.distance(&t));
    }

    #[test]
    fn a_stretched_variant_and_another_shape_differ() {
        let rack = ShapeDescriptor::of_points(&points_of(parametric::rack()), 0.0);
        // Stretched upwards from 1 m: the shelves stay where they were, the top rises.
        let mut stretched = parametric::rack();
        stretched.map_vertices(|p| {
            [
                p[0],
                p[1],
                if p[2] > 1.0 {
                    1.0 + 1.6 * (p[2] - 1.0)
                } else {
                    p[2]
                },
            ]
        });
        let s = ShapeDescriptor::of_points(&points_of(stretched), 0.0);
        assert_ne!(rack, s);
        assert!(rack.distance(&s) > 0.05, "{}", rack.distance(&s));
        // A closed cabinet of exactly the rack's box, and a machine tool.
        let cabinet = crate::mesh::primitives::cuboid([-1.5, -0.5, 0.0], [1.5, 0.5, 2.5]);
        let cabinet = ShapeDescriptor::of_points(&points_of(cabinet), 0.0);
        assert!(rack.distance(&cabinet) > 0.1, "{}", rack.distance(&cabinet));
        let tool = ShapeDescriptor::of_points(&points_of(parametric::machine_tool()), 0.0);
        assert!(rack.distance(&tool) > 0.1, "{}", rack.distance(&tool));
    }

    #[test]
    fn encoding_round_trips_and_refuses_foreign_bytes() {
        let d = ShapeDescriptor::of_points(&points_of(parametric::workbench()), 0.0);
        assert_eq!(ShapeDescriptor::decode(&d.encode()).unwrap(), d);
        let bytes = d.encode();
        assert!(ShapeDescriptor::decode(&bytes[..20]).is_err());
        assert!(ShapeDescriptor::decode(b"nope")
            .unwrap_err()
            .contains("magic"));
        let mut other = bytes;
        other[4..8].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
        assert!(ShapeDescriptor::decode(&other)
            .unwrap_err()
            .contains("format version"));
    }

    #[test]
    fn empty_or_flat_points_give_an_empty_profile() {
        assert_eq!(ShapeDescriptor::of_points(&[], 0.0).slices, [0.0; BINS]);
        let flat = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        assert_eq!(ShapeDescriptor::of_points(&flat, 0.0).slices, [0.0; BINS]);
    }
}
