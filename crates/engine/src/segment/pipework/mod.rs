//! Pipework is not a facility: what runs overhead (pipes, ducts, cable trays,
//! lamps) and the pipes that rise into it from the units they serve.
//!
//! In a piped plant the 2-D footprint of the object points joins every pump to
//! the pipework overhead and, through it, to the next pump: one region floor to
//! ceiling, far larger than either unit. This step takes that pipework out of
//! the object points before the footprint is built (labelled building, like
//! the walls), so each unit keeps a region of its own size.
//!
//! The object points are cut into horizontal slices (`pipe_slice_m` above the
//! floor); in each slice the occupied cells that touch (within `pipe_link_m`)
//! are one *part*, and a part rests on the parts of the slice below that it
//! touches. Going up from the floor, a part is *thin* — a pipe's cross-section —
//! when it is at most `pipe_max_width_m` wide and at most `pipe_width_share` of
//! the widest part it stands on; a *run* is thin parts resting on each other
//! from the top of a unit (a part that is not thin) upwards. Pipework is then:
//! - a part resting on nothing seen whose lowest slice is `overhead_from_m` or
//!   more above the floor (hung from the ceiling);
//! - a wide part `overhead_from_m` or more above the floor resting on a run
//!   at least `pipe_min_run_m` long that reaches more than `pipe_spread_m`
//!   beyond the unit the run rose from (a pipe that turns along the ceiling; a
//!   machine's head on its column stays within, and a café table's top on its
//!   one leg is too low);
//! - a part resting only on pipework;
//! - a run (or a part no wider than `pipe_max_width_m`) that rises into the
//!   overhead: pipework rests on it, or it ends (nothing that is kept rests on
//!   it) `overhead_from_m` or more above the floor and within `pipe_gap_m`
//!   under a ceiling that was seen or under pipework (and as close across: an
//!   elbow unseen) — the whole run, down to the unit. A thin part that ends lower (a robot's raised
//!   arm, a stack light) stays with its unit;
//! - a part no wider than `pipe_max_width_m` that pipework rests on, and so on
//!   down (a riser whose foot was hidden rises from nothing seen).
//!
//! A rack's uprights between its shelves are runs too, but a shelf rests on
//! them and nothing overhead does: they stay. `overhead_from_m = 0` turns the
//! step off. Pure and deterministic.

mod slices;

use super::{SegmentParams, Structure, LABEL_STRUCTURE};
use slices::{Part, Slices};

/// Takes pipework out of `object` (labelled structure); the number of points taken.
pub(super) fn drop_pipework(
    pts: &[[f32; 3]],
    object: &mut Vec<usize>,
    labels: &mut [u32],
    structure: &Structure,
    params: &SegmentParams,
) -> usize {
    if params.overhead_from_m <= 0.0 || object.is_empty() || structure.floor.is_none() {
        return 0;
    }
    let slices = Slices::of(pts, object, structure, params);
    let pipework = pipework_parts(&slices, params);
    if tracing::enabled!(tracing::Level::DEBUG) {
        log_pipework(&slices, &pipework, params);
    }
    let before = object.len();
    let mut k = 0;
    object.retain(|&i| {
        let part = slices.part_of[slices.cell_of[k] as usize];
        k += 1;
        let pipe = pipework[part as usize];
        if pipe {
            labels[i] = LABEL_STRUCTURE;
        }
        !pipe
    });
    before - object.len()
}

/// One piece of pipework: its points, cell bounds (lo, hi) and slice range.
type Piece = (usize, [i32; 2], [i32; 2], [u32; 2]);

/// Logs each connected piece of pipework taken (its points, plan bounds and
/// heights above the floor), largest first: what the step took, to be looked at.
fn log_pipework(slices: &Slices, pipework: &[bool], params: &SegmentParams) {
    let n = slices.parts.len();
    let mut roots: Vec<u32> = (0..n as u32).collect();
    for (p, below) in slices.below.iter().enumerate() {
        for &b in below
            .iter()
            .filter(|&&b| pipework[p] && pipework[b as usize])
        {
            slices::union(&mut roots, p as u32, b);
        }
    }
    let mut points = vec![0usize; n];
    for &c in &slices.cell_of {
        points[slices.part_of[c as usize] as usize] += 1;
    }
    let mut pieces: std::collections::BTreeMap<u32, Piece> = std::collections::BTreeMap::new();
    for (p, part) in slices
        .parts
        .iter()
        .enumerate()
        .filter(|&(p, _)| pipework[p])
    {
        let root = slices::find(&mut roots, p as u32);
        let e = pieces
            .entry(root)
            .or_insert((0, part.lo, part.hi, [part.slice, part.slice]));
        e.0 += points[p];
        e.1 = [e.1[0].min(part.lo[0]), e.1[1].min(part.lo[1])];
        e.2 = [e.2[0].max(part.hi[0]), e.2[1].max(part.hi[1])];
        e.3 = [e.3[0].min(part.slice), e.3[1].max(part.slice)];
    }
    let mut pieces: Vec<_> = pieces.into_values().collect();
    pieces.sort_by_key(|p| std::cmp::Reverse(p.0));
    let (cell_m, slice_m) = (params.cell_m, params.pipe_slice_m.max(0.01));
    for (points, lo, hi, slices_from_to) in pieces.iter().take(20) {
        let plan_m = |c: [i32; 2], up: i32| c.map(|v| f64::from(v + up) * cell_m);
        tracing::debug!(
            points,
            min_m = ?plan_m(*lo, 0),
            max_m = ?plan_m(*hi, 1),
            above_floor_m = ?[f64::from(slices_from_to[0]) * slice_m, f64::from(slices_from_to[1] + 1) * slice_m],
            "pipework piece taken"
        );
    }
}

/// What the climb from the floor knows of one part.
#[derive(Debug, Clone)]
struct Climb {
    /// Hung from the ceiling, turned along it, or resting only on such parts.
    overhead: bool,
    /// The slice its run started in, for a thin part.
    run_from: Option<u32>,
    /// The widest part on the way up to it (m).
    widest_m: f64,
    /// Cell bounds of the unit it rose from (itself, for a part that is not thin).
    unit_lo: [i32; 2],
    unit_hi: [i32; 2],
}

/// Per part: is it pipework?
fn pipework_parts(slices: &Slices, params: &SegmentParams) -> Vec<bool> {
    let climbs = climb(slices, params);
    let slice_m = params.pipe_slice_m.max(0.01);
    let mut above: Vec<Vec<u32>> = vec![Vec::new(); slices.parts.len()];
    for (p, below) in slices.below.iter().enumerate() {
        for &b in below {
            above[b as usize].push(p as u32);
        }
    }
    let mut pipe: Vec<bool> = climbs.iter().map(|c| c.overhead).collect();
    let narrow = |b: usize| slices.parts[b].width_m(params.cell_m) <= params.pipe_max_width_m;
    let top_m = |p: usize| f64::from(slices.parts[p].slice + 1) * slice_m;
    // A pipe that ends high up, just under the ceiling or the pipework, rises into it.
    let ends_high: Vec<bool> = climbs
        .iter()
        .enumerate()
        .map(|(p, c)| {
            let ends = above[p].iter().all(|&a| climbs[a as usize].overhead);
            (c.run_from.is_some() || narrow(p)) && ends && top_m(p) >= params.overhead_from_m
        })
        .collect();
    let under = under_parts(slices, &ends_high, &pipe, params);
    for p in 0..pipe.len() {
        let under_ceiling = top_m(p) >= slices.headroom_m[p] - params.pipe_gap_m;
        if ends_high[p] && (under_ceiling || under[p]) {
            pipe[p] = true;
        }
    }
    // Down every run that pipework rests on (or that rose into it), to its unit,
    // and down every part no wider than a pipe (a riser whose foot was hidden).
    let mut stack: Vec<u32> = (0..pipe.len() as u32)
        .filter(|&p| pipe[p as usize])
        .collect();
    while let Some(p) = stack.pop() {
        for &b in &slices.below[p as usize] {
            let b_at = b as usize;
            if !pipe[b_at] && (climbs[b_at].run_from.is_some() || narrow(b_at)) {
                pipe[b_at] = true;
                stack.push(b);
            }
        }
    }
    pipe
}

/// Per part of `asked`: does a part of `marked` lie within `pipe_gap_m` above
/// one of its cells, and within `pipe_gap_m` across (an elbow hidden)?
fn under_parts(
    slices: &Slices,
    asked: &[bool],
    marked: &[bool],
    params: &SegmentParams,
) -> Vec<bool> {
    let mut under = vec![false; slices.parts.len()];
    let up_slices = (params.pipe_gap_m / params.pipe_slice_m.max(0.01)).ceil() as u32;
    let r = (params.pipe_gap_m / params.cell_m).ceil() as i32;
    for (c, &(s, x, y)) in slices.cells.iter().enumerate() {
        let part = slices.part_of[c] as usize;
        if !asked[part] || under[part] {
            continue;
        }
        under[part] = (s + 1..=s + up_slices).any(|up| {
            (-r..=r).any(|dx| {
                (-r..=r).any(|dy| {
                    slices
                        .index
                        .get(&(up, x + dx, y + dy))
                        .is_some_and(|&n| marked[slices.part_of[n as usize] as usize])
                })
            })
        });
    }
    under
}

/// The climb from the floor, part by part in slice order.
fn climb(slices: &Slices, params: &SegmentParams) -> Vec<Climb> {
    let cell_m = params.cell_m;
    let slice_m = params.pipe_slice_m.max(0.01);
    let spread = (params.pipe_spread_m / cell_m).round() as i32;
    let mut climbs: Vec<Climb> = Vec::with_capacity(slices.parts.len());
    for (p, part) in slices.parts.iter().enumerate() {
        let width_m = part.width_m(cell_m);
        let alone = Climb {
            overhead: false,
            run_from: None,
            widest_m: width_m,
            unit_lo: part.lo,
            unit_hi: part.hi,
        };
        let below: Vec<&Climb> = slices.below[p]
            .iter()
            .map(|&b| &climbs[b as usize])
            .collect();
        if below.is_empty() {
            let hung = f64::from(part.slice) * slice_m >= params.overhead_from_m;
            climbs.push(Climb {
                overhead: hung,
                ..alone
            });
            continue;
        }
        let kept: Vec<&Climb> = below.into_iter().filter(|c| !c.overhead).collect();
        if kept.is_empty() {
            climbs.push(Climb {
                overhead: true,
                ..alone
            });
            continue;
        }
        climbs.push(step_up(part, width_m, &kept, spread, params));
    }
    climbs
}

/// A part resting on the kept parts `below`.
fn step_up(
    part: &Part,
    width_m: f64,
    below: &[&Climb],
    spread: i32,
    params: &SegmentParams,
) -> Climb {
    let widest_m = below.iter().map(|c| c.widest_m).fold(0.0, f64::max);
    let mut unit_lo = below[0].unit_lo;
    let mut unit_hi = below[0].unit_hi;
    for c in below {
        unit_lo = [unit_lo[0].min(c.unit_lo[0]), unit_lo[1].min(c.unit_lo[1])];
        unit_hi = [unit_hi[0].max(c.unit_hi[0]), unit_hi[1].max(c.unit_hi[1])];
    }
    let run_from = below.iter().filter_map(|c| c.run_from).min();
    let thin = width_m
        <= params
            .pipe_max_width_m
            .min(params.pipe_width_share * widest_m);
    if thin {
        return Climb {
            overhead: false,
            run_from: Some(run_from.unwrap_or(part.slice)),
            widest_m,
            unit_lo,
            unit_hi,
        };
    }
    let run_m = run_from.map_or(0.0, |s| f64::from(part.slice - s) * params.pipe_slice_m);
    let beyond =
        (0..2).any(|d| part.lo[d] < unit_lo[d] - spread || part.hi[d] > unit_hi[d] + spread);
    // Along the ceiling: a table's top on its one leg reaches beyond its foot too.
    let high = f64::from(part.slice) * params.pipe_slice_m.max(0.01) >= params.overhead_from_m;
    Climb {
        overhead: run_m >= params.pipe_min_run_m && beyond && high,
        run_from: None,
        widest_m: widest_m.max(width_m),
        unit_lo: part.lo,
        unit_hi: part.hi,
    }
}
