//! Rescans with known changes: the ground truth for `diff` and tracking.
//!
//! From a scene and a seed, [`rescan`] makes the changes a real hall sees between
//! two scans — one machine moved far, one turned in place, one crept a few
//! centimetres, one removed, one new arrival — moves the scanner stations (tripod
//! or AGV-style), and reports the changes as [`Changes`]. Facility ids stay; the
//! arrival gets the next free number.
//!
//! Old places stay occupied while the new ones are drawn, so an arrival never lands
//! where a removed or moved machine stood: that keeps every change unambiguous
//! (no accidental "replaced").

use scan2twin_geom::rng::Rng;

use super::coverage::{covered, Half};
use super::footprint::Footprint;
use super::layout::{
    agv_stations, pick_stations_in, shuffle, Candidate, FloorPlan, LayoutError, LayoutParams,
};
use super::pose::{self, RowMajor4};
use super::scene::{PlacedModel, Scene};
use super::transients::{self, TransientParams};
use super::truth::{ChangeKind, Changes, Motion, TrueChange, TrueTransient};

#[derive(Debug, thiserror::Error)]
pub enum RescanError {
    #[error(transparent)]
    Layout(#[from] LayoutError),
    #[error(
        "facility {facility} ({model}): no free pose for its {motion:?} after {attempts} attempts"
    )]
    Stuck {
        facility: String,
        model: String,
        motion: Motion,
        attempts: usize,
    },
}

/// What a rescan changes, with documented defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct RescanParams {
    /// Stations of the rescan; `None` = as many as the scene had.
    pub stations: Option<usize>,
    /// AGV-style stations along a loop at varying heights instead of tripods.
    pub agv: bool,
    /// Sensor heights of AGV stations, metres (lidar on the chassis up to a mast).
    pub agv_height_m: [f64; 2],
    /// Distance of the AGV loop from the walls.
    pub agv_inset_m: f64,
    /// A large move carries the machine at least this far (origin and outline centre).
    pub min_move_m: f64,
    /// A turn in place turns by an angle drawn from this range, either way.
    pub turn_deg: [f64; 2],
    /// A creep shifts by a distance drawn from this range.
    pub creep_m: [f64; 2],
    pub layout: LayoutParams,
    /// People and carts in the rescan's aisles (none by default).
    pub transients: TransientParams,
    /// Tripod stations in this half of the hall only, and the changes too
    /// (`None`, the default: the whole hall). Ignored for AGV stations.
    pub half: Option<Half>,
}

impl Default for RescanParams {
    fn default() -> Self {
        RescanParams {
            stations: None,
            agv: false,
            agv_height_m: [0.5, 2.0],
            agv_inset_m: 2.0,
            min_move_m: 2.0,
            turn_deg: [10.0, 90.0],
            creep_m: [0.05, 0.10],
            layout: LayoutParams::default(),
            transients: TransientParams::default(),
            half: None,
        }
    }
}

/// The changed scene and what changed.
#[derive(Debug, Clone, PartialEq)]
pub struct Rescan {
    pub scene: Scene,
    pub changes: Changes,
}

/// Tries per motion for a turn or a creep: each try is one cheap outline test.
const MOTION_ATTEMPTS: usize = 200;

/// Changes `scene` as described in the module doc. The machines for the four roles
/// are drawn at random; a scene with fewer than four machines gets the roles in
/// the order large move, turn, creep, removal. The arrival is drawn from
/// `arrivals`, or from the scene's own models when that is empty.
pub fn rescan(
    scene: &Scene,
    arrivals: &[Candidate],
    seed: u64,
    params: &RescanParams,
) -> Result<Rescan, RescanError> {
    let mut rng = Rng::new(seed);
    let mut plan = FloorPlan::of_scene(scene, params.layout);
    let mut objects = scene.objects.clone();
    let mut order: Vec<usize> = (0..objects.len()).collect();
    shuffle(&mut order, &mut rng);
    let size = scene.hall.size_m;
    order.retain(|&k| covered(params.half, size, &objects[k].footprint()));

    let mut changes = Vec::new();
    let mut removed = None;
    for (role, &k) in order.iter().take(4).enumerate() {
        let o = &objects[k];
        let before = o.world_from_model;
        let motion = match role {
            0 => Motion::LargeMove,
            1 => Motion::Turn,
            2 => Motion::Creep,
            _ => {
                // Its outline stays in the plan until the arrival has found its place.
                changes.push(removal(o));
                removed = Some(k);
                continue;
            }
        };
        let (after, outline) = match motion {
            Motion::LargeMove => {
                let after = large_move(&plan, o, &mut rng, params)?;
                // The old place stays taken for the arrival.
                plan.fixed.push(o.footprint());
                after
            }
            Motion::Turn => {
                let pivot = o.footprint().center().unwrap_or([0.0; 2]);
                nudge(&plan, o, k, &mut rng, (motion, params.half), |rng| {
                    turned(&before, pivot, rng, params)
                })?
            }
            Motion::Creep => nudge(&plan, o, k, &mut rng, (motion, params.half), |rng| {
                crept(&before, rng, params)
            })?,
        };
        plan.machines[k] = Some(outline);
        changes.push(moved(motion, before, after, o));
        objects[k].world_from_model = after;
    }

    if let Some(arrived) = arrival(scene, arrivals, &plan, &mut rng, params)? {
        plan.machines.push(Some(arrived.footprint()));
        changes.push(addition(&arrived));
        objects.push(arrived);
    }
    if let Some(k) = removed {
        objects.remove(k);
    }

    let mut new_scene = Scene {
        objects,
        seed,
        ..scene.clone()
    };
    new_scene.stations = new_stations(&new_scene, scene.stations.len(), &mut rng, params)?;
    let mut changes = summary(scene, seed, changes);
    add_transients_and_unseen(&mut new_scene, &mut changes, &plan, seed, params);
    Ok(Rescan {
        scene: new_scene,
        changes,
    })
}

/// People and carts on the free floor of `plan` (own generator: no transients,
/// no change to the rescan) and the facilities outside the covered half.
fn add_transients_and_unseen(
    changed: &mut Scene,
    changes: &mut Changes,
    plan: &FloorPlan,
    seed: u64,
    params: &RescanParams,
) {
    let mut rng = Rng::derive(seed ^ 0x7EA4_5135, 0);
    changed.transients = transients::place(plan, &changed.stations, &params.transients, &mut rng);
    changes.transients = changed.transients.iter().map(TrueTransient::of).collect();
    let size = changed.hall.size_m;
    changes.unseen = changed
        .objects
        .iter()
        .filter(|o| !covered(params.half, size, &o.footprint()))
        .map(|o| o.facility.clone())
        .collect();
    changes.unseen.sort();
}

/// A moved machine's true change from `before` to `after`.
fn moved(motion: Motion, before: RowMajor4, after: RowMajor4, o: &PlacedModel) -> TrueChange {
    TrueChange {
        kind: ChangeKind::Moved,
        facility: o.facility.clone(),
        model: o.model.clone(),
        motion: Some(motion),
        translation_m: Some(pose::translation_between_m(&before, &after)),
        rotation_deg: Some(pose::rotation_between_deg(&before, &after)),
        before: Some(before),
        after: Some(after),
    }
}

/// An arrival's true change.
fn addition(o: &PlacedModel) -> TrueChange {
    TrueChange {
        kind: ChangeKind::Added,
        facility: o.facility.clone(),
        model: o.model.clone(),
        motion: None,
        translation_m: None,
        rotation_deg: None,
        before: None,
        after: Some(o.world_from_model),
    }
}

/// A removed machine's true change.
fn removal(o: &PlacedModel) -> TrueChange {
    TrueChange {
        kind: ChangeKind::Removed,
        facility: o.facility.clone(),
        model: o.model.clone(),
        motion: None,
        translation_m: None,
        rotation_deg: None,
        before: Some(o.world_from_model),
        after: None,
    }
}

fn stuck(o: &PlacedModel, motion: Motion, attempts: usize) -> RescanError {
    RescanError::Stuck {
        facility: o.facility.clone(),
        model: o.model.clone(),
        motion,
        attempts,
    }
}

/// A free pose at least `min_move_m` away (origin and outline centre).
fn large_move(
    plan: &FloorPlan,
    o: &PlacedModel,
    rng: &mut Rng,
    params: &RescanParams,
) -> Result<(RowMajor4, Footprint), RescanError> {
    let before = o.world_from_model;
    let old_centre = o.footprint().center().unwrap_or([0.0; 2]);
    let far_enough = |after: &RowMajor4| {
        let outline = o.footprint_at(after);
        let c = outline.center().unwrap_or([0.0; 2]);
        pose::translation_between_m(&before, after) >= params.min_move_m
            && (c[0] - old_centre[0]).hypot(c[1] - old_centre[1]) >= params.min_move_m
            && covered(params.half, plan.hall.size_m, &outline)
    };
    // Not ignoring its own slot: the new place is also clear of the old one.
    let (after, outline) = plan
        .draw_free_pose_where(&o.mesh, rng, None, far_enough)
        .ok_or_else(|| stuck(o, Motion::LargeMove, params.layout.attempts))?;
    match o.variant {
        None => Ok((after, outline)),
        Some(_) => Ok((after, o.footprint_at(&after))),
    }
}

/// A proposed turn in place about `pivot` (the outline's centre), either way.
fn turned(before: &RowMajor4, pivot: [f64; 2], rng: &mut Rng, params: &RescanParams) -> RowMajor4 {
    let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
    let yaw_rad = sign
        * rng
            .range(params.turn_deg[0], params.turn_deg[1])
            .to_radians();
    pose::turned_about(before, pivot, yaw_rad)
}

/// A proposed shift of a few centimetres in a random heading.
fn crept(before: &RowMajor4, rng: &mut Rng, params: &RescanParams) -> RowMajor4 {
    let heading = rng.range(0.0, std::f64::consts::TAU);
    let d = rng.range(params.creep_m[0], params.creep_m[1]);
    pose::translated(before, [d * heading.cos(), d * heading.sin(), 0.0])
}

/// The first of [`MOTION_ATTEMPTS`] proposed poses whose outline is free
/// (ignoring the machine's own slot `k`) and in the covered half, if any.
fn nudge(
    plan: &FloorPlan,
    o: &PlacedModel,
    k: usize,
    rng: &mut Rng,
    (motion, half): (Motion, Option<Half>),
    mut propose: impl FnMut(&mut Rng) -> RowMajor4,
) -> Result<(RowMajor4, Footprint), RescanError> {
    (0..MOTION_ATTEMPTS)
        .find_map(|_| {
            let after = propose(rng);
            let outline = o.footprint_at(&after);
            (plan.is_free(&outline, Some(k)) && covered(half, plan.hall.size_m, &outline))
                .then_some((after, outline))
        })
        .ok_or_else(|| stuck(o, motion, MOTION_ATTEMPTS))
}

/// The new machine, drawn from `arrivals` (or the scene's own models), at a free
/// pose; `None` when there is nothing to draw from.
fn arrival(
    scene: &Scene,
    arrivals: &[Candidate],
    plan: &FloorPlan,
    rng: &mut Rng,
    params: &RescanParams,
) -> Result<Option<PlacedModel>, LayoutError> {
    let own: Vec<Candidate> = scene
        .objects
        .iter()
        .map(|o| Candidate {
            name: o.model.clone(),
            mesh: o.mesh.clone(),
        })
        .collect();
    let pool = if arrivals.is_empty() {
        &own[..]
    } else {
        arrivals
    };
    if pool.is_empty() {
        return Ok(None);
    }
    let cand = &pool[rng.below(pool.len())];
    let size = plan.hall.size_m;
    let in_half = |p: &RowMajor4| {
        params.half.is_none() || covered(params.half, size, &Footprint::of_mesh(&cand.mesh, p))
    };
    let (after, _) = plan
        .draw_free_pose_where(&cand.mesh, rng, None, in_half)
        .ok_or_else(|| LayoutError::NoRoom {
            model: cand.name.clone(),
            attempts: params.layout.attempts,
        })?;
    Ok(Some(PlacedModel::new(
        next_facility_id(scene),
        cand.name.clone(),
        cand.mesh.clone(),
        after,
    )))
}

/// Stations of the changed scene (`default_n` unless the params say how many).
fn new_stations(
    changed: &Scene,
    default_n: usize,
    rng: &mut Rng,
    params: &RescanParams,
) -> Result<Vec<[f64; 3]>, LayoutError> {
    // Stations see the hall as it is now: no ghosts of old places.
    let now = FloorPlan::of_scene(changed, params.layout);
    let n = params.stations.unwrap_or(default_n);
    if params.agv {
        agv_stations(&now, n, params.agv_inset_m, params.agv_height_m, rng)
    } else {
        let size = now.hall.size_m;
        let (lo, hi) = params
            .half
            .map_or(([0.0, 0.0], [size[0], size[1]]), |h| h.rect(size));
        pick_stations_in(&now, n, lo, hi, rng)
    }
}

/// The changes sorted by facility, with the facilities that did not change.
fn summary(scene: &Scene, seed: u64, mut changes: Vec<TrueChange>) -> Changes {
    changes.sort_by(|a, b| a.facility.cmp(&b.facility));
    let mut unchanged: Vec<String> = scene
        .objects
        .iter()
        .map(|o| o.facility.clone())
        .filter(|f| !changes.iter().any(|c| &c.facility == f))
        .collect();
    unchanged.sort();
    Changes {
        from: format!("scene seed {}", scene.seed),
        to: format!("rescan seed {seed}"),
        changes,
        unchanged,
        transients: Vec::new(),
        unseen: Vec::new(),
    }
}

/// One past the highest `F-nnnn` in the scene (ids of another shape are skipped).
fn next_facility_id(scene: &Scene) -> String {
    scan2twin_geom::layout::FacilityId::next_after(
        scene.objects.iter().map(|o| o.facility.as_str()),
    )
    .to_string()
}
