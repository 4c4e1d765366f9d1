//! What station alignment fits each station to: the last layout's facilities
//! as their library models' surfaces at their last poses (exact, where most of
//! them stayed), and its site map's cells outside every facility — walls,
//! columns, dummies, what the library does not hold.
//!
//! A map cell over a machine holds the centroid of whatever the last scan saw
//! in it, which leans towards the sides that scan saw: a station seeing the
//! other side would be pulled by centimetres. The model is where the machine
//! is; the map is kept only where there is no model.

use super::inputs::centred;
use super::map::site_levelling;
use crate::fit::bank::{Levels, ModelBank};
use crate::fit::prepared::{PrepareParams, PreparedCloud};
use scan2twin_geom::layout::site_map::SiteMap;
use scan2twin_geom::layout::{Layout, Pose, Status};

/// A map cell within this of a facility's model box (in plan) is the facility's (m).
const MARGIN_M: f64 = 0.15;

/// The surface station alignment fits to, local to `origin` (site frame).
pub(super) struct StaticSurface {
    pub origin: [f64; 3],
    pub surface: PreparedCloud,
    /// Height of the highest surface point (site frame, m).
    pub top_z: f64,
}

impl StaticSurface {
    /// The facilities of `site` the bank knows plus `map`'s cells outside them
    /// (module doc), on a `voxel_m` grid; `None` when the map does not decode.
    pub fn of(
        site: &Layout,
        map: &SiteMap,
        bank: &ModelBank,
        map_step_m: f64,
        voxel_m: f32,
    ) -> Option<StaticSurface> {
        let cells = match map.decode() {
            Ok(cells) => cells,
            Err(e) => {
                tracing::warn!(error = %e, "the last layout's site map does not decode");
                return None;
            }
        };
        // A map made of a tilted site holds its cells levelled: back into the site frame.
        let unlevel = site_levelling(map).map(|l| l.inverse());
        let placed = facilities(site, bank);
        let mut world: Vec<[f64; 3]> = map
            .surface_points(&cells, map_step_m)
            .into_iter()
            .map(|p| unlevel.as_ref().map_or(p, |l| l.apply(p)))
            .filter(|p| !placed.iter().any(|f| f.covers(*p)))
            .collect();
        for f in &placed {
            world.extend(f.points.iter().map(|s| f.pose.apply(*s)));
        }
        if world.len() < 100 {
            return None;
        }
        let (origin, local) = centred(&world);
        let top_z = world.iter().map(|p| p[2]).fold(f64::MIN, f64::max);
        let surface = PreparedCloud::new(
            &local,
            None,
            &PrepareParams {
                voxel_m,
                ..Default::default()
            },
        );
        Some(StaticSurface {
            origin,
            surface,
            top_z,
        })
    }
}

/// A facility of the last layout with its model's fine samples and box.
struct Placed {
    pose: Pose,
    inverse: Pose,
    min: [f64; 3],
    max: [f64; 3],
    points: Vec<[f64; 3]>,
}

impl Placed {
    /// Whether the site-frame point `p` lies over this facility's box, give or take [`MARGIN_M`].
    fn covers(&self, p: [f64; 3]) -> bool {
        let q = self.inverse.apply(p);
        (0..2).all(|k| q[k] >= self.min[k] - MARGIN_M && q[k] <= self.max[k] + MARGIN_M)
    }
}

/// The facilities of `site` (not dummies) whose model the bank holds.
fn facilities(site: &Layout, bank: &ModelBank) -> Vec<Placed> {
    let entries = bank.entries();
    let mut out = Vec::new();
    for p in site.placements.iter().filter(|p| p.status != Status::Dummy) {
        let Some(i) = entries.iter().position(|e| e.name == p.model) else {
            continue;
        };
        let Ok(model) = bank.prepared(i, Levels::for_size(entries[i].diagonal_m())) else {
            continue;
        };
        let Some(level) = model.pyramid.levels.last() else {
            continue;
        };
        let pose = p.pose();
        out.push(Placed {
            inverse: pose.inverse(),
            pose,
            min: entries[i].min,
            max: entries[i].max,
            points: level
                .points
                .iter()
                .map(|s| [s[0] as f64, s[1] as f64, s[2] as f64])
                .collect(),
        });
    }
    out
}
