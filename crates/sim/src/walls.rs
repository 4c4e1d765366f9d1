//! Machines against the walls: dense halls put cabinets, shelves and benches
//! right at a wall, where segmentation must tell the machine from the wall.
//!
//! This module owns moving some machines of a laid-out scene to their nearest
//! wall (a straight slide, heading kept) when the way there is free.

use scan2twin_geom::rng::Rng;

use super::layout::{shuffle, FloorPlan, LayoutParams};
use super::pose;
use super::scene::Scene;

/// Slides up to `count` machines of `scene` (drawn by `seed`) towards their
/// nearest wall until `gap_m` of floor is left, when the new place keeps
/// `layout.clearance_m` from every other machine and column. Returns the
/// facilities moved, in the order they were moved.
pub fn push_to_walls(
    scene: &mut Scene,
    count: usize,
    gap_m: f64,
    layout: LayoutParams,
    seed: u64,
) -> Vec<String> {
    let mut plan = FloorPlan::of_scene(
        scene,
        LayoutParams {
            wall_margin_m: gap_m - 1e-6,
            ..layout
        },
    );
    let mut order: Vec<usize> = (0..scene.objects.len()).collect();
    shuffle(&mut order, &mut Rng::new(seed ^ 0x3A11_5000));
    let [hx, hy, _] = scene.hall.size_m;
    let mut moved = Vec::new();
    for k in order {
        if moved.len() >= count {
            break;
        }
        let o = &scene.objects[k];
        let Some((lo, hi)) = o.footprint().bounds() else {
            continue;
        };
        // Distance to each wall and the slide that leaves `gap_m` to it.
        let walls = [
            (lo[0], [gap_m - lo[0], 0.0]),
            (lo[1], [0.0, gap_m - lo[1]]),
            (hx - hi[0], [hx - gap_m - hi[0], 0.0]),
            (hy - hi[1], [0.0, hy - gap_m - hi[1]]),
        ];
        let Some(&(_, d)) = walls.iter().min_by(|a, b| a.0.total_cmp(&b.0)) else {
            continue;
        };
        let after = pose::translated(&o.world_from_model, [d[0], d[1], 0.0]);
        let outline = o.footprint_at(&after);
        if plan.is_free(&outline, Some(k)) {
            plan.machines[k] = Some(outline);
            moved.push(o.facility.clone());
            scene.objects[k].world_from_model = after;
        }
    }
    moved
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::{random_scene, Candidate, RandomSceneParams};
    use crate::shapes::machine_mesh;

    #[test]
    fn pushed_machines_stand_at_a_wall_and_clear_of_the_rest() {
        let cands: Vec<Candidate> = (0..6)
            .map(|i| Candidate::new(format!("m{i}"), machine_mesh(i, [2.0, 1.2, 1.5])))
            .collect();
        let layout = LayoutParams {
            clearance_m: 0.3,
            ..Default::default()
        };
        let params = RandomSceneParams {
            machines: 10,
            layout,
            ..Default::default()
        };
        let mut scene = random_scene(&cands, &params, 2).unwrap();
        let moved = push_to_walls(&mut scene, 3, 0.05, layout, 9);
        assert_eq!(moved.len(), 3, "{moved:?}");
        let [hx, hy, _] = scene.hall.size_m;
        for f in &moved {
            let o = scene.objects.iter().find(|o| &o.facility == f).unwrap();
            let (lo, hi) = o.footprint().bounds().unwrap();
            let nearest = lo[0].min(lo[1]).min(hx - hi[0]).min(hy - hi[1]);
            assert!((nearest - 0.05).abs() < 1e-6, "{f}: {nearest}");
        }
        for (i, a) in scene.objects.iter().enumerate() {
            for b in &scene.objects[i + 1..] {
                assert!(a.footprint().clear_of(&b.footprint(), 0.3 - 1e-6));
            }
        }
    }
}
