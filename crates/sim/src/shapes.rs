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
