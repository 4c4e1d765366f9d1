//! Generated meshes for tests, benchmarks and the demo: boxes and box-ish machines.
//!
//! Real library models come from `mesh`/`library`; these exist so that a test can
//! ask for "a machine of 2 × 1 × 1.5 m" without a file. All triangles wind
//! counter-clockwise seen from outside. Model frame: footprint centred on the
//! origin, lowest point at z = 0.

use scan2twin_geom::mesh::Mesh;
use scan2twin_geom::rng::Rng;

/// Boxes and closed upright cylinders: the primitives the parametric models use
/// (`box_mesh` is [`cuboid`](scan2twin_geom::mesh::primitives::cuboid), 12 triangles).
pub use scan2twin_geom::mesh::primitives::{cuboid as box_mesh, cylinder, subdivided_box};

/// A box-ish machine of roughly `size_m` = [length, width, height]: a plinth, a
/// housing on top, a vertical tank and a control cabinet, placed by `seed` so that
/// machines of the same size still differ. Between ~1 000 and ~3 000 triangles.
pub fn machine_mesh(seed: u64, size_m: [f64; 3]) -> Mesh {
    let mut rng = Rng::new(seed);
    let [l, w, h] = size_m.map(|v| v.max(0.1));
    let (hl, hw) = (0.5 * l, 0.5 * w);
    let plinth_h = h * rng.range(0.25, 0.45);
    let mut mesh = subdivided_box([-hl, -hw, 0.0], [hl, hw, plinth_h], 6);

    // Housing on the plinth, pushed towards one end.
    let house_l = l * rng.range(0.45, 0.7);
    let house_w = w * rng.range(0.6, 0.9);
    let x0 = rng.range(-hl, hl - house_l);
    let y0 = rng.range(-hw, hw - house_w);
    mesh.append(&subdivided_box(
        [x0, y0, plinth_h],
        [x0 + house_l, y0 + house_w, h],
        5,
    ));

    // A tank at the free end: it makes the outline asymmetric, so a turned machine
    // is distinguishable from itself rotated by 180°.
    let r = 0.18 * w.min(l);
    let tank_x = if x0 + 0.5 * house_l < 0.0 {
        hl - 1.2 * r
    } else {
        -hl + 1.2 * r
    };
    mesh.append(&cylinder(
        [tank_x, hw - 1.2 * r],
        r,
        plinth_h,
        plinth_h + (h - plinth_h) * rng.range(0.5, 0.9),
        48,
    ));

    // Control cabinet standing on the floor beside the plinth.
    let cab = [0.25 * l.min(2.0), 0.2 * w.min(1.5), 0.8 * h];
    let cx = rng.range(-hl + 0.5 * cab[0], hl - 0.5 * cab[0]);
    mesh.append(&subdivided_box(
        [cx - 0.5 * cab[0], -hw - cab[1], 0.0],
        [cx + 0.5 * cab[0], -hw, cab[2]],
        4,
    ));
    mesh
}

/// A person of `height_m` (1.6–1.9 m): legs, torso, arms, neck and head of
/// boxes and cylinders, about 0.5 m across the shoulders, facing +x. Walking,
/// the legs stride and the arms swing; standing, both hang straight.
pub fn person_mesh(height_m: f64, walking: bool) -> Mesh {
    let h = height_m;
    let (hip, shoulder) = (0.47 * h, 0.82 * h);
    let stride = if walking { 0.16 } else { 0.0 };
    let mut m = cylinder([stride, 0.1], 0.075, 0.0, hip, 16);
    m.append(&cylinder([-stride, -0.1], 0.075, 0.0, hip, 16));
    m.append(&box_mesh([-0.12, -0.19, hip], [0.12, 0.19, shoulder]));
    let swing = if walking { 0.12 } else { 0.0 };
    for (side, x) in [(1.0, -swing), (-1.0, swing)] {
        let (y0, y1) = if side > 0.0 {
            (0.19, 0.27)
        } else {
            (-0.27, -0.19)
        };
        m.append(&box_mesh(
            [x - 0.05, y0, 0.5 * h],
            [x + 0.05, y1, shoulder - 0.02],
        ));
    }
    m.append(&cylinder([0.0, 0.0], 0.05, shoulder, 0.87 * h, 12));
    m.append(&cylinder([0.0, 0.0], 0.1, 0.87 * h, h, 16));
    m
}

/// A cart (a platform on legs with goods and a push handle) or a pallet stack
/// (a pallet with boxes on it), 0.6–1.2 m long, drawn from `seed`; footprint
/// centred on the origin, standing on z = 0.
pub fn cart_mesh(seed: u64) -> Mesh {
    let mut rng = Rng::new(seed);
    let l = rng.range(0.6, 1.2);
    let w = rng.range(0.6, 0.9_f64.min(l));
    let (hl, hw) = (0.5 * l, 0.5 * w);
    if rng.uniform() < 0.5 {
        // Pallet stack: a 15 cm pallet, then one to three boxes.
        let mut m = box_mesh([-hl, -hw, 0.0], [hl, hw, 0.15]);
        let mut z = 0.15;
        for _ in 0..1 + rng.below(3) {
            let top = z + rng.range(0.25, 0.4);
            let inset = rng.range(0.0, 0.08);
            m.append(&box_mesh(
                [-hl + inset, -hw + inset, z],
                [hl - inset, hw - inset, top],
            ));
            z = top;
        }
        return m;
    }
    let deck = rng.range(0.2, 0.3);
    let mut m = box_mesh([-hl, -hw, deck - 0.04], [hl, hw, deck]);
    for (sx, sy) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
        let (x, y) = (sx * (hl - 0.04), sy * (hw - 0.04));
        m.append(&box_mesh(
            [x - 0.03, y - 0.03, 0.0],
            [x + 0.03, y + 0.03, deck - 0.04],
        ));
    }
    let goods = rng.range(0.2, 0.5);
    m.append(&box_mesh(
        [-hl + 0.05, -hw + 0.05, deck],
        [hl * 0.6, hw - 0.05, deck + goods],
    ));
    // The handle: two posts at the -x end and a bar across, about 1 m high.
    for y in [-hw + 0.03, hw - 0.03] {
        m.append(&box_mesh(
            [-hl, y - 0.015, deck],
            [-hl + 0.03, y + 0.015, 1.0],
        ));
    }
    m.append(&box_mesh([-hl, -hw, 0.97], [-hl + 0.03, hw, 1.0]));
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Signed volume by the divergence theorem: positive iff triangles face outward.
    fn signed_volume(m: &Mesh) -> f64 {
        m.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| m.vertices[i as usize].map(f64::from));
                let cr = [
                    a[1] * b[2] - a[2] * b[1],
                    a[2] * b[0] - a[0] * b[2],
                    a[0] * b[1] - a[1] * b[0],
                ];
                (cr[0] * c[0] + cr[1] * c[1] + cr[2] * c[2]) / 6.0
            })
            .sum()
    }

    #[test]
    fn boxes_are_closed_and_face_outward() {
        let b = box_mesh([0.0, 0.0, 0.0], [2.0, 3.0, 4.0]);
        assert_eq!(b.triangles.len(), 12);
        assert!((signed_volume(&b) - 24.0).abs() < 1e-4);
        let s = subdivided_box([0.0, 0.0, 0.0], [2.0, 3.0, 4.0], 4);
        assert_eq!(s.triangles.len(), 6 * 2 * 16);
        assert!((signed_volume(&s) - 24.0).abs() < 1e-3);
        let c = cylinder([0.0, 0.0], 1.0, 0.0, 2.0, 64);
        assert!((signed_volume(&c) - std::f64::consts::PI * 2.0).abs() < 0.02);
    }

    #[test]
    fn people_are_person_sized_and_carts_cart_sized() {
        for (h, walking) in [(1.6, false), (1.9, true)] {
            let b = person_mesh(h, walking).bounds().unwrap();
            let e = b.extent();
            assert!(
                (b.max[2] - h).abs() < 1e-5 && b.min[2].abs() < 1e-6,
                "{b:?}"
            );
            assert!((0.45..=0.6).contains(&e[1]), "width {e:?}");
            assert!(e[0] < 0.6, "depth {e:?}");
        }
        for seed in 0..20 {
            let e = cart_mesh(seed).bounds().unwrap().extent();
            assert!((0.6..=1.2 + 1e-6).contains(&e[0]), "{seed}: {e:?}");
            assert!(e[2] >= 0.3 && e[2] <= 1.4, "{seed}: {e:?}");
        }
    }

    #[test]
    fn machines_stand_on_the_floor_with_plausible_triangle_counts() {
        let m = machine_mesh(3, [3.0, 1.5, 2.0]);
        let b = m.bounds().unwrap();
        assert!(b.min[2].abs() < 1e-6);
        assert!((b.max[2] - 2.0).abs() < 1e-5);
        assert!(
            (500..5000).contains(&m.triangles.len()),
            "{}",
            m.triangles.len()
        );
        assert_ne!(
            machine_mesh(3, [3.0, 1.5, 2.0]).vertices,
            machine_mesh(4, [3.0, 1.5, 2.0]).vertices
        );
    }
}
