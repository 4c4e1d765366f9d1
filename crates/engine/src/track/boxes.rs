//! A model's box placed in the world: its axis-aligned world bounds and the
//! exact (turned) box to test points against. Every tracking step uses it —
//! step 1 crops around a last pose, the search explains clusters with tracked
//! boxes, the visibility test reads the floor inside a former place.

use nalgebra::Isometry3;

use crate::register::bank::ModelEntry;
use scan2twin_geom::cloud::Aabb;
use scan2twin_geom::layout::Pose;

/// The world box of `entry` placed at `world_from_model`.
pub fn world_box(entry: &ModelEntry, world_from_model: &Pose) -> Aabb {
    let (lo, hi) = (entry.min, entry.max);
    let mut out_lo = [f64::INFINITY; 3];
    let mut out_hi = [f64::NEG_INFINITY; 3];
    for k in 0..8 {
        let c = [
            if k & 1 == 0 { lo[0] } else { hi[0] },
            if k & 2 == 0 { lo[1] } else { hi[1] },
            if k & 4 == 0 { lo[2] } else { hi[2] },
        ];
        let w = world_from_model.apply(c);
        for a in 0..3 {
            out_lo[a] = out_lo[a].min(w[a]);
            out_hi[a] = out_hi[a].max(w[a]);
        }
    }
    Aabb {
        min: out_lo,
        max: out_hi,
    }
}

/// A placed model's box, to test points against (model frame).
#[derive(Debug, Clone)]
pub struct PlacedBox {
    pub model_from_world: Isometry3<f64>,
    pub min: [f64; 3],
    pub max: [f64; 3],
    /// World bounds, for a cheap first test.
    pub world: Aabb,
}

impl PlacedBox {
    /// `entry`'s box at `world_from_model`, grown by `grow_m` on every side.
    pub fn new(entry: &ModelEntry, world_from_model: &Pose, grow_m: f64) -> PlacedBox {
        PlacedBox {
            model_from_world: world_from_model.0.inverse(),
            min: entry.min.map(|v| v - grow_m),
            max: entry.max.map(|v| v + grow_m),
            world: world_box(entry, world_from_model).expanded(grow_m),
        }
    }

    /// Whether the world point lies inside the (turned) box.
    pub fn contains(&self, world: [f64; 3]) -> bool {
        if !self.world.contains(world) {
            return false;
        }
        let q = self
            .model_from_world
            .transform_point(&nalgebra::Point3::new(world[0], world[1], world[2]));
        (0..3).all(|k| q[k] >= self.min[k] && q[k] <= self.max[k])
    }
}
