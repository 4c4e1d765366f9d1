//! Approximate models: the mesh the scanner sees is a variant of the model the
//! scene places (and the library holds) — stretched along some axes, with one
//! end cut off, or with a part added — as a catalogue model differs from the
//! machine that really stands in a plant.
//!
//! This module owns the variant's description ([`ScanVariant`], the scene
//! file's per-placement `scan_variant`), turning a model's mesh into the
//! variant's ([`ScanVariant::apply`]) and drawing random variants for random
//! halls ([`VariantParams`]). The truth still names the original model at its
//! pose: a right registration is the original model where the variant stands.

use serde::{Deserialize, Serialize};

use scan2twin_geom::mesh::primitives::cuboid;
use scan2twin_geom::mesh::Mesh;
use scan2twin_geom::rng::Rng;

/// A model axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// One end of the model dropped: every triangle whose centroid lies in the
/// last `share` of the model's extent along `axis` (at its maximum end when
/// `at_max`, else its minimum end).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EndCut {
    pub axis: Axis,
    pub at_max: bool,
    /// Share of the extent cut off, in (0, 1).
    pub share: f64,
}

/// How the scanned mesh differs from the placed model (scene file: the
/// placement's `scan_variant`). Applied in the order stretch, cut, added part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScanVariant {
    /// Scale factors along the model's x, y, z about the centre of its bounds
    /// (z about its lowest point, so it still stands on the floor); 1 = as is.
    #[serde(default = "unit_stretch", skip_serializing_if = "is_unit")]
    pub stretch: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cut: Option<EndCut>,
    /// A box of this size (x, y, z, metres) added on top of the model at its
    /// maximum-x end, centred in y: a hood, a cabinet, a light tower.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub add_box_m: Option<[f64; 3]>,
}

fn unit_stretch() -> [f64; 3] {
    [1.0; 3]
}

fn is_unit(s: &[f64; 3]) -> bool {
    *s == [1.0; 3]
}

impl Default for ScanVariant {
    fn default() -> Self {
        ScanVariant {
            stretch: unit_stretch(),
            cut: None,
            add_box_m: None,
        }
    }
}

impl ScanVariant {
    /// What is wrong with the description, if anything.
    pub fn problem(&self) -> Option<String> {
        if self.stretch.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Some(format!(
                "stretch {:?}: every factor must be positive",
                self.stretch
            ));
        }
        if let Some(c) = self.cut.filter(|c| !(c.share > 0.0 && c.share < 1.0)) {
            return Some(format!("cut.share {} is outside (0, 1)", c.share));
        }
        if let Some(b) = self
            .add_box_m
            .filter(|b| b.iter().any(|v| !(v.is_finite() && *v > 0.0)))
        {
            return Some(format!("add_box_m {b:?}: every side must be positive"));
        }
        None
    }

    /// The variant of `mesh`; an error when the description is invalid or the
    /// cut leaves no triangle.
    pub fn apply(&self, mesh: &Mesh) -> Result<Mesh, String> {
        if let Some(p) = self.problem() {
            return Err(p);
        }
        let bounds = mesh.bounds().ok_or("the model has no vertices")?;
        let (lo, hi) = (bounds.min, bounds.max);
        let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2]];
        let mut out = mesh.clone();
        let s = self.stretch;
        out.map_vertices(|v| std::array::from_fn(|k| centre[k] + s[k] * (v[k] - centre[k])));
        if let Some(cut) = self.cut {
            cut_end(&mut out, cut)?;
        }
        if let Some(size) = self.add_box_m {
            let b = out.bounds().ok_or("the model has no vertices")?;
            let x1 = b.max[0];
            let yc = 0.5 * (b.min[1] + b.max[1]);
            out.append(&cuboid(
                [x1 - size[0], yc - 0.5 * size[1], b.max[2]],
                [x1, yc + 0.5 * size[1], b.max[2] + size[2]],
            ));
        }
        Ok(out)
    }
}

/// Drops the triangles of one end (see [`EndCut`]) and the vertices left unused.
fn cut_end(mesh: &mut Mesh, cut: EndCut) -> Result<(), String> {
    let a = cut.axis.index();
    let b = mesh.bounds().ok_or("the model has no vertices")?;
    let (lo, hi) = (b.min[a], b.max[a]);
    let limit = if cut.at_max {
        hi - cut.share * (hi - lo)
    } else {
        lo + cut.share * (hi - lo)
    };
    let vertices = &mesh.vertices;
    mesh.triangles.retain(|t| {
        let c: f64 = t
            .iter()
            .map(|&i| f64::from(vertices[i as usize][a]))
            .sum::<f64>()
            / 3.0;
        if cut.at_max {
            c <= limit
        } else {
            c >= limit
        }
    });
    if mesh.triangles.is_empty() {
        return Err(format!("the cut of {} leaves no triangle", cut.share));
    }
    mesh.remove_unused_vertices();
    Ok(())
}

/// Random variants for random halls, with documented defaults (off: `share` 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VariantParams {
    /// Share of the machines scanned as a variant, in [0, 1].
    pub share: f64,
    /// A stretch lengthens one or two horizontal axes by a factor drawn from
    /// 1 + this range (5–10 %).
    pub stretch: [f64; 2],
    /// A cut removes this share of the length at one end (15–30 %).
    pub cut_share: [f64; 2],
    /// Of the variants, the share that are cuts (the rest are stretches).
    pub cut_probability: f64,
}

impl Default for VariantParams {
    fn default() -> Self {
        VariantParams {
            share: 0.0,
            stretch: [0.05, 0.10],
            cut_share: [0.15, 0.30],
            cut_probability: 0.5,
        }
    }
}

impl VariantParams {
    /// Object `k`'s variant in a hall of `seed` (its own generator, so the
    /// layout is the same with variants on or off), or `None`.
    pub fn draw(&self, seed: u64, k: usize) -> Option<ScanVariant> {
        let mut rng = Rng::derive(seed ^ 0x5CA4_7A41, k as u64);
        if rng.uniform() >= self.share {
            return None;
        }
        if rng.uniform() < self.cut_probability {
            let cut = EndCut {
                axis: Axis::X,
                at_max: rng.uniform() < 0.5,
                share: rng.range(self.cut_share[0], self.cut_share[1]),
            };
            return Some(ScanVariant {
                cut: Some(cut),
                ..Default::default()
            });
        }
        let mut stretch = [1.0; 3];
        let axes: &[usize] = match rng.below(3) {
            0 => &[0],
            1 => &[1],
            _ => &[0, 1],
        };
        for &a in axes {
            stretch[a] = 1.0 + rng.range(self.stretch[0], self.stretch[1]);
        }
        Some(ScanVariant {
            stretch,
            ..Default::default()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::machine_mesh;

    fn extent(m: &Mesh) -> [f64; 3] {
        m.bounds().unwrap().extent()
    }

    #[test]
    fn a_stretched_variant_has_the_stretched_extent_on_the_same_floor() {
        let m = machine_mesh(2, [3.0, 1.5, 2.0]);
        let v = ScanVariant {
            stretch: [1.08, 1.05, 1.0],
            ..Default::default()
        };
        let out = v.apply(&m).unwrap();
        let (a, b) = (extent(&m), extent(&out));
        for k in 0..3 {
            assert!(
                (b[k] / a[k] - v.stretch[k]).abs() < 1e-5,
                "{k}: {a:?} → {b:?}"
            );
        }
        assert!((out.bounds().unwrap().min[2] - m.bounds().unwrap().min[2]).abs() < 1e-6);
    }

    #[test]
    fn a_cut_removes_one_end_and_an_added_box_raises_the_top() {
        let m = machine_mesh(5, [4.0, 1.5, 2.0]);
        let cut = ScanVariant {
            cut: Some(EndCut {
                axis: Axis::X,
                at_max: true,
                share: 0.25,
            }),
            ..Default::default()
        };
        let out = cut.apply(&m).unwrap();
        let (a, b) = (m.bounds().unwrap(), out.bounds().unwrap());
        assert!(out.triangles.len() < m.triangles.len());
        assert!(b.max[0] < a.max[0] - 0.5, "{b:?} of {a:?}");
        assert!((b.min[0] - a.min[0]).abs() < 1e-6);
        let added = ScanVariant {
            add_box_m: Some([0.5, 0.5, 0.4]),
            ..Default::default()
        };
        let top = added.apply(&m).unwrap().bounds().unwrap().max[2];
        assert!((top - a.max[2] - 0.4).abs() < 1e-5);
        let all = ScanVariant {
            cut: Some(EndCut {
                axis: Axis::Z,
                at_max: false,
                share: 1.0,
            }),
            ..Default::default()
        };
        assert!(all
            .apply(&scan2twin_geom::mesh::primitives::cuboid(
                [0.0; 3], [1.0; 3]
            ))
            .is_err());
    }

    #[test]
    fn random_variants_follow_their_ranges_and_are_off_by_default() {
        assert!((0..50).all(|k| VariantParams::default().draw(1, k).is_none()));
        let p = VariantParams {
            share: 1.0,
            ..Default::default()
        };
        for k in 0..50 {
            let v = p.draw(3, k).unwrap();
            assert!(v.problem().is_none());
            if let Some(c) = v.cut {
                assert!((0.15..=0.30).contains(&c.share));
            } else {
                assert!(
                    v.stretch.iter().any(|&s| (1.05..=1.10).contains(&s)),
                    "{v:?}"
                );
                assert!(v
                    .stretch
                    .iter()
                    .all(|&s| s == 1.0 || (1.05..=1.10).contains(&s)));
            }
            assert_eq!(p.draw(3, k), Some(v));
        }
        let text = serde_json::to_string(&p.draw(3, 0).unwrap()).unwrap();
        let back: ScanVariant = serde_json::from_str(&text).unwrap();
        assert_eq!(back, p.draw(3, 0).unwrap());
    }
}
