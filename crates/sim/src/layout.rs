//! Random factory layouts: upright machines on the floor, apart from each other,
//! from the walls and from the columns; and scanner stations that stand in the aisles.
//!
//! This module owns "where is there room". [`FloorPlan`] keeps the outlines of
//! everything on the floor; [`random_scene`] fills a hall from a list of candidate
//! models; [`pick_stations`] and [`agv_stations`] choose where the scanner stands.
//! Everything is drawn from one seeded [`Rng`], so the same inputs give the same layout.

use std::sync::Arc;

use scan2twin_geom::mesh::Mesh;
use scan2twin_geom::rng::Rng;

use super::footprint::Footprint;
use super::pose::RowMajor4;
use super::scene::{facility_id, Hall, PlacedModel, ScannerParams, Scene};
use super::variant::VariantParams;

pub use super::outline::ModelOutline;

#[derive(Debug, thiserror::Error)]
pub enum LayoutError {
    #[error("no candidate models to place")]
    NoCandidates,
    #[error("candidate model {0:?} has no vertices")]
    EmptyModel(String),
    #[error("no free place for model {model:?} after {attempts} attempts: the hall is too full or too small")]
    NoRoom { model: String, attempts: usize },
    #[error("no free place for scanner station {index}: every spot is inside or beside a machine")]
    NoStationRoom { index: usize },
}

/// A model the generator may place.
#[derive(Debug, Clone)]
pub struct Candidate {
    pub name: String,
    pub mesh: Arc<Mesh>,
}

impl Candidate {
    pub fn new(name: impl Into<String>, mesh: Mesh) -> Candidate {
        Candidate {
            name: name.into(),
            mesh: Arc::new(mesh),
        }
    }
}

/// Spacing rules for machines and stations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayoutParams {
    /// Free floor between any two machines. 0.6 m is a narrow walkway, and enough
    /// for segmentation to see two machines as two clusters.
    pub clearance_m: f64,
    /// Free floor between a machine and a wall.
    pub wall_margin_m: f64,
    /// Free floor between a station and any machine or column.
    pub station_clearance_m: f64,
    /// Scanner height range for tripod stations.
    pub station_height_m: [f64; 2],
    /// Draws per machine before giving up.
    pub attempts: usize,
}

impl Default for LayoutParams {
    fn default() -> Self {
        LayoutParams {
            clearance_m: 0.6,
            wall_margin_m: 1.0,
            station_clearance_m: 0.5,
            station_height_m: [1.5, 1.8],
            attempts: 2000,
        }
    }
}

/// What stands on the floor, as outlines, and the rules for adding more.
#[derive(Debug, Clone)]
pub struct FloorPlan {
    pub hall: Hall,
    pub params: LayoutParams,
    /// Outlines that stay (columns, and anything the caller wants kept free).
    pub fixed: Vec<Footprint>,
    /// Machine outlines, by slot; `None` for a slot that was emptied.
    pub machines: Vec<Option<Footprint>>,
}

impl FloorPlan {
    pub fn new(hall: &Hall, params: LayoutParams) -> FloorPlan {
        FloorPlan {
            hall: hall.clone(),
            params,
            fixed: hall.column_footprints(),
            machines: vec![],
        }
    }

    /// The plan of an existing scene, one machine slot per scene object.
    pub fn of_scene(scene: &Scene, params: LayoutParams) -> FloorPlan {
        let mut plan = FloorPlan::new(&scene.hall, params);
        plan.machines = scene.objects.iter().map(|o| Some(o.footprint())).collect();
        plan
    }

    /// May `outline` stand here? `ignore` names a machine slot not to test against
    /// (the machine being moved).
    pub fn is_free(&self, outline: &Footprint, ignore: Option<usize>) -> bool {
        let Some((lo, hi)) = outline.bounds() else {
            return false;
        };
        let m = self.params.wall_margin_m;
        let [hx, hy, _] = self.hall.size_m;
        if lo[0] < m || lo[1] < m || hi[0] > hx - m || hi[1] > hy - m {
            return false;
        }
        let gap = self.params.clearance_m;
        self.fixed.iter().all(|f| f.clear_of(outline, gap))
            && self
                .machines
                .iter()
                .enumerate()
                .filter(|(i, _)| Some(*i) != ignore)
                .all(|(_, f)| f.as_ref().is_none_or(|f| f.clear_of(outline, gap)))
    }

    /// Is a scanner free to stand at `xy`?
    pub fn station_free(&self, xy: [f64; 2]) -> bool {
        let p = Footprint::point(xy);
        let gap = self.params.station_clearance_m;
        let [hx, hy, _] = self.hall.size_m;
        xy[0] > gap
            && xy[1] > gap
            && xy[0] < hx - gap
            && xy[1] < hy - gap
            && self.fixed.iter().all(|f| f.clear_of(&p, gap))
            && self.machines.iter().flatten().all(|f| f.clear_of(&p, gap))
    }

    /// Draws an upright pose for `mesh` at a free spot with a random heading, or
    /// `None` after `params.attempts` draws. The model's lowest point rests on the floor.
    pub fn draw_free_pose(
        &self,
        mesh: &Mesh,
        rng: &mut Rng,
        ignore: Option<usize>,
    ) -> Option<(RowMajor4, Footprint)> {
        self.draw_free_pose_where(mesh, rng, ignore, |_| true)
    }

    /// [`Self::draw_free_pose`] with an extra condition on the pose (e.g. "at least
    /// 2 m from where it stood").
    pub fn draw_free_pose_where(
        &self,
        mesh: &Mesh,
        rng: &mut Rng,
        ignore: Option<usize>,
        accept: impl Fn(&RowMajor4) -> bool,
    ) -> Option<(RowMajor4, Footprint)> {
        let shape = ModelOutline::of(mesh)?;
        let [hx, hy, _] = self.hall.size_m;
        for _ in 0..self.params.attempts {
            let yaw_rad = rng.range(0.0, std::f64::consts::TAU);
            let at = [rng.range(0.0, hx), rng.range(0.0, hy)];
            let (world_from_model, outline) = shape.placed(at, yaw_rad);
            if accept(&world_from_model) && self.is_free(&outline, ignore) {
                return Some((world_from_model, outline));
            }
        }
        None
    }
}

/// What [`random_scene`] should build.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomSceneParams {
    pub hall: Hall,
    pub machines: usize,
    pub stations: usize,
    pub scanner: ScannerParams,
    pub layout: LayoutParams,
    pub library: String,
    /// Machines scanned as a variant of their model (approximate CAD; off by default).
    pub variants: VariantParams,
}

impl Default for RandomSceneParams {
    fn default() -> Self {
        RandomSceneParams {
            hall: Hall::new([30.0, 20.0, 7.0]),
            machines: 8,
            stations: 4,
            scanner: ScannerParams::default(),
            layout: LayoutParams::default(),
            library: String::new(),
            variants: VariantParams::default(),
        }
    }
}

/// A random, non-overlapping, upright layout of `params.machines` models from
/// `candidates`, with stations in the aisles. Each candidate is used once before
/// any is used twice, so small layouts hold distinct models (what registration
/// tests want); the order is shuffled by `seed`.
pub fn random_scene(
    candidates: &[Candidate],
    params: &RandomSceneParams,
    seed: u64,
) -> Result<Scene, LayoutError> {
    if candidates.is_empty() {
        return Err(LayoutError::NoCandidates);
    }
    let mut rng = Rng::new(seed);
    let mut plan = FloorPlan::new(&params.hall, params.layout);
    let mut order: Vec<usize> = Vec::new();
    let mut objects = Vec::with_capacity(params.machines);
    for k in 0..params.machines {
        if order.is_empty() {
            order = (0..candidates.len()).collect();
            shuffle(&mut order, &mut rng);
            order.reverse(); // popped from the back
        }
        let Some(ci) = order.pop() else {
            return Err(LayoutError::NoCandidates);
        };
        let cand = &candidates[ci];
        if cand.mesh.vertices.is_empty() {
            return Err(LayoutError::EmptyModel(cand.name.clone()));
        }
        let (world_from_model, outline) = plan
            .draw_free_pose(&cand.mesh, &mut rng, None)
            .ok_or_else(|| LayoutError::NoRoom {
                model: cand.name.clone(),
                attempts: params.layout.attempts,
            })?;
        let placed = PlacedModel::new(
            facility_id(k + 1),
            cand.name.clone(),
            cand.mesh.clone(),
            world_from_model,
        );
        // A variant that cannot be made (a cut through a tiny model) or that
        // would not keep clear of the others (a stretch is larger) is skipped.
        let variant = params
            .variants
            .draw(seed, k)
            .and_then(|v| placed.clone().with_variant(v).ok())
            .filter(|v| plan.is_free(&v.footprint(), None));
        match variant {
            Some(v) => {
                plan.machines.push(Some(v.footprint()));
                objects.push(v);
            }
            None => {
                plan.machines.push(Some(outline));
                objects.push(placed);
            }
        }
    }
    let stations = pick_stations(&plan, params.stations, &mut rng)?;
    Ok(Scene {
        library: params.library.clone(),
        hall: params.hall.clone(),
        objects,
        stations,
        scanner: params.scanner,
        seed,
        transients: Vec::new(),
    })
}

/// `n` tripod stations spread over the hall: one per cell of a grid shaped like
/// the hall, jittered inside its cell, never inside or beside a machine.
pub fn pick_stations(
    plan: &FloorPlan,
    n: usize,
    rng: &mut Rng,
) -> Result<Vec<[f64; 3]>, LayoutError> {
    let [hx, hy, _] = plan.hall.size_m;
    pick_stations_in(plan, n, [0.0, 0.0], [hx, hy], rng)
}

/// [`pick_stations`] within the floor rectangle `lo`–`hi` (part of the hall).
pub fn pick_stations_in(
    plan: &FloorPlan,
    n: usize,
    lo: [f64; 2],
    hi: [f64; 2],
    rng: &mut Rng,
) -> Result<Vec<[f64; 3]>, LayoutError> {
    let hz = plan.hall.size_m[2];
    let (hx, hy) = (hi[0] - lo[0], hi[1] - lo[1]);
    let cols = ((n as f64 * hx / hy).sqrt().ceil() as usize).clamp(1, n.max(1));
    let rows = n.div_ceil(cols).max(1);
    let (cw, ch) = (hx / cols as f64, hy / rows as f64);
    let [h_lo, h_hi] = plan.params.station_height_m;
    let mut stations = Vec::with_capacity(n);
    for index in 0..n {
        let (ci, ri) = (index % cols, index / cols);
        let centre = [
            lo[0] + (ci as f64 + 0.5) * cw,
            lo[1] + (ri as f64 + 0.5) * ch,
        ];
        // First inside the middle half of the cell, then anywhere in the hall.
        let xy = (0..plan.params.attempts)
            .map(|a| {
                if a < plan.params.attempts / 2 {
                    [
                        centre[0] + rng.range(-0.25, 0.25) * cw,
                        centre[1] + rng.range(-0.25, 0.25) * ch,
                    ]
                } else {
                    [rng.range(lo[0], hi[0]), rng.range(lo[1], hi[1])]
                }
            })
            .find(|&xy| plan.station_free(xy))
            .ok_or(LayoutError::NoStationRoom { index })?;
        stations.push([xy[0], xy[1], rng.range(h_lo, h_hi).min(hz - 0.1)]);
    }
    Ok(stations)
}

/// `n` stations along an AGV's round trip: a loop `inset_m` inside the walls,
/// stations evenly spaced along it (shifted forward when one would stand in a
/// machine), the sensor at a height drawn from `height_m` (AGV lidar to mast).
pub fn agv_stations(
    plan: &FloorPlan,
    n: usize,
    inset_m: f64,
    height_m: [f64; 2],
    rng: &mut Rng,
) -> Result<Vec<[f64; 3]>, LayoutError> {
    let [hx, hy, hz] = plan.hall.size_m;
    // min/max rather than clamp: clamp panics when a tiny hall makes the bounds cross.
    let inset = inset_m.min(0.5 * hx.min(hy) - 0.1).max(0.5);
    let (w, h) = (hx - 2.0 * inset, hy - 2.0 * inset);
    let perimeter = 2.0 * (w + h);
    let point_at = |d: f64| -> [f64; 2] {
        let d = d.rem_euclid(perimeter);
        if d < w {
            [inset + d, inset]
        } else if d < w + h {
            [hx - inset, inset + d - w]
        } else if d < 2.0 * w + h {
            [hx - inset - (d - w - h), hy - inset]
        } else {
            [inset, hy - inset - (d - 2.0 * w - h)]
        }
    };
    let start = rng.range(0.0, perimeter);
    let spacing = perimeter / n.max(1) as f64;
    let mut stations = Vec::with_capacity(n);
    for index in 0..n {
        let base = start + index as f64 * spacing;
        // Walk forward along the path in 10 cm steps, at most one spacing.
        let steps = (spacing / 0.1).ceil().max(1.0) as usize;
        let xy = (0..steps)
            .map(|k| point_at(base + k as f64 * 0.1))
            .find(|&xy| plan.station_free(xy))
            .ok_or(LayoutError::NoStationRoom { index })?;
        stations.push([
            xy[0],
            xy[1],
            rng.range(height_m[0], height_m[1]).min(hz - 0.1),
        ]);
    }
    Ok(stations)
}

/// Fisher–Yates with our own generator (reproducible across crate versions).
pub(crate) fn shuffle<T>(v: &mut [T], rng: &mut Rng) {
    for i in (1..v.len()).rev() {
        v.swap(i, rng.below(i + 1));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::machine_mesh;

    fn candidates() -> Vec<Candidate> {
        (0..5)
            .map(|i| {
                Candidate::new(
                    format!("m{i}"),
                    machine_mesh(i, [1.5 + 0.5 * i as f64, 1.2, 1.5]),
                )
            })
            .collect()
    }

    #[test]
    fn random_layout_is_apart_upright_and_reproducible() {
        let params = RandomSceneParams {
            machines: 8,
            ..Default::default()
        };
        let scene = random_scene(&candidates(), &params, 42).unwrap();
        assert_eq!(scene.objects.len(), 8);
        let outlines: Vec<Footprint> = scene.objects.iter().map(|o| o.footprint()).collect();
        for i in 0..outlines.len() {
            for j in i + 1..outlines.len() {
                assert!(
                    outlines[i].clear_of(&outlines[j], 0.6 - 1e-6),
                    "{i} and {j} are too close"
                );
            }
            let (lo, hi) = scene.objects[i].world_bounds();
            assert!(lo[2].abs() < 1e-5, "machine {i} floats or sinks: {}", lo[2]);
            assert!(
                lo[0] >= 1.0 - 1e-6
                    && lo[1] >= 1.0 - 1e-6
                    && hi[0] <= 29.0 + 1e-6
                    && hi[1] <= 19.0 + 1e-6
            );
            assert!(crate::pose::rigid_problem(&scene.objects[i].world_from_model).is_none());
            assert_eq!(scene.objects[i].world_from_model[2][2], 1.0, "upright");
        }
        // The first five use each candidate once.
        let mut first: Vec<&str> = scene.objects[..5]
            .iter()
            .map(|o| o.model.as_str())
            .collect();
        first.sort();
        assert_eq!(first, ["m0", "m1", "m2", "m3", "m4"]);
        let plan = FloorPlan::of_scene(&scene, LayoutParams::default());
        assert_eq!(scene.stations.len(), 4);
        for s in &scene.stations {
            assert!(plan.station_free([s[0], s[1]]));
            assert!((1.5..=1.8).contains(&s[2]));
        }
        assert_eq!(random_scene(&candidates(), &params, 42).unwrap(), scene);
        assert_ne!(
            random_scene(&candidates(), &params, 43).unwrap().objects,
            scene.objects
        );
    }

    #[test]
    fn a_full_hall_says_so() {
        let params = RandomSceneParams {
            hall: Hall::new([6.0, 6.0, 4.0]),
            machines: 10,
            ..Default::default()
        };
        let e = random_scene(&candidates(), &params, 1).unwrap_err();
        assert!(matches!(e, LayoutError::NoRoom { .. }), "{e}");
    }

    #[test]
    fn agv_stations_follow_the_loop_at_varying_heights() {
        let scene = random_scene(&candidates(), &RandomSceneParams::default(), 5).unwrap();
        let plan = FloorPlan::of_scene(&scene, LayoutParams::default());
        let st = agv_stations(&plan, 6, 2.0, [0.5, 2.0], &mut Rng::new(9)).unwrap();
        assert_eq!(st.len(), 6);
        for s in &st {
            assert!(plan.station_free([s[0], s[1]]));
            assert!((0.5..=2.0).contains(&s[2]));
            let on_loop = (s[0] - 2.0).abs() < 1e-9
                || (s[0] - 28.0).abs() < 1e-9
                || (s[1] - 2.0).abs() < 1e-9
                || (s[1] - 18.0).abs() < 1e-9;
            assert!(on_loop, "{s:?}");
        }
    }
}
