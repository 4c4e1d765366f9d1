//! Generated meshes for tests, benchmarks and the demo: boxes and box-ish machines.
//!
//! Real library models come from `mesh`/`library`; these exist so that a test can
//! ask for "a machine of 2 × 1 × 1.5 m" without a file. All triangles wind
//! counter-clockwise seen from outside. Model frame: footprint centred on the
//! origin, lowest point at z = 0.

use crate::mesh::Mesh;
use crate::rng::Rng;

/// An axis-aligned box from `min` to `max`, 12 triangles.
pub fn box_mesh(min: [f64; 3], max: [f64; 3]) -> Mesh {
    subdivided_box(min, max, 1)
}

/// An axis-aligned box whose faces are split into `n × n` quads (2·n² triangles each),
/// for meshes with a realistic triangle count.
pub fn subdivided_box(min: [f64; 3], max: [f64; 3], n: usize) -> Mesh {
    let n = n.max(1);
    let mut mesh = Mesh::default();
    // Each face: a corner and two edge axes whose cross product points outward.
    let faces: [([f64; 3], usize, usize); 6] = [
        ([min[0], min[1], min[2]], 1, 0), // z = min, normal −z
        ([min[0], min[1], max[2]], 0, 1), // z = max, normal +z
        ([min[0], min[1], min[2]], 0, 2), // y = min, normal −y
        ([min[0], max[1], min[2]], 2, 0), // y = max, normal +y
        ([min[0], min[1], min[2]], 2, 1), // x = min, normal −x
        ([max[0], min[1], min[2]], 1, 2), // x = max, normal +x
    ];
    for (corner, u_axis, v_axis) in faces {
        let base = mesh.vertices.len() as u32;
        for j in 0..=n {
            for i in 0..=n {
                let mut p = corner;
                p[u_axis] = min[u_axis] + (max[u_axis] - min[u_axis]) * i as f64 / n as f64;
                p[v_axis] = min[v_axis] + (max[v_axis] - min[v_axis]) * j as f64 / n as f64;
                mesh.vertices.push(p.map(|c| c as f32));
            }
        }
        let row = (n + 1) as u32;
        for j in 0..n as u32 {
            for i in 0..n as u32 {
                let a = base + j * row + i;
                let (b, c, d) = (a + 1, a + row + 1, a + row);
                mesh.triangles.push([a, b, c]);
                mesh.triangles.push([a, c, d]);
            }
        }
    }
    mesh
}

/// Closed upright cylinders: the same primitive the parametric models use.
pub use crate::mesh::primitives::cylinder;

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
