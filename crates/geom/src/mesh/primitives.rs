//! Closed primitive meshes (boxes, cylinders) to build parametric models and test scenes from.

use super::Mesh;

/// An axis-aligned closed box of `size_m` with one corner at the origin.
pub fn corner_box(size_m: [f32; 3]) -> Mesh {
    cuboid([0.0; 3], size_m.map(f64::from))
}

/// An axis-aligned closed box between `min` and `max`, outward-facing triangles.
pub fn cuboid(min: [f64; 3], max: [f64; 3]) -> Mesh {
    let v = |x: usize, y: usize, z: usize| {
        [
            if x == 0 { min[0] } else { max[0] } as f32,
            if y == 0 { min[1] } else { max[1] } as f32,
            if z == 0 { min[2] } else { max[2] } as f32,
        ]
    };
    let vertices = vec![
        v(0, 0, 0),
        v(1, 0, 0),
        v(1, 1, 0),
        v(0, 1, 0),
        v(0, 0, 1),
        v(1, 0, 1),
        v(1, 1, 1),
        v(0, 1, 1),
    ];
    let triangles = vec![
        [0, 2, 1],
        [0, 3, 2], // bottom (−z)
        [4, 5, 6],
        [4, 6, 7], // top (+z)
        [0, 1, 5],
        [0, 5, 4], // −y
        [2, 3, 7],
        [2, 7, 6], // +y
        [1, 2, 6],
        [1, 6, 5], // +x
        [3, 0, 4],
        [3, 4, 7], // −x
    ];
    Mesh {
        vertices,
        triangles,
    }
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

/// A closed upright cylinder (axis along z) with `segments` sides.
pub fn cylinder(center_xy: [f64; 2], radius_m: f64, z0: f64, z1: f64, segments: usize) -> Mesh {
    let n = segments.max(3);
    let mut vertices = Vec::with_capacity(2 * n + 2);
    for k in 0..n {
        let a = std::f64::consts::TAU * k as f64 / n as f64;
        let (x, y) = (
            center_xy[0] + radius_m * a.cos(),
            center_xy[1] + radius_m * a.sin(),
        );
        vertices.push([x as f32, y as f32, z0 as f32]);
        vertices.push([x as f32, y as f32, z1 as f32]);
    }
    let bottom = vertices.len() as u32;
    vertices.push([center_xy[0] as f32, center_xy[1] as f32, z0 as f32]);
    vertices.push([center_xy[0] as f32, center_xy[1] as f32, z1 as f32]);
    let top = bottom + 1;
    let mut triangles = Vec::with_capacity(4 * n);
    for k in 0..n as u32 {
        let (b0, t0) = (2 * k, 2 * k + 1);
        let (b1, t1) = (2 * ((k + 1) % n as u32), 2 * ((k + 1) % n as u32) + 1);
        triangles.push([b0, b1, t1]);
        triangles.push([b0, t1, t0]);
        triangles.push([bottom, b1, b0]);
        triangles.push([top, t0, t1]);
    }
    Mesh {
        vertices,
        triangles,
    }
}

/// Several meshes as one.
pub fn union(parts: &[Mesh]) -> Mesh {
    let mut out = Mesh::default();
    for p in parts {
        out.append(p);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Signed volume by the divergence theorem: positive for outward-facing closed meshes.
    fn signed_volume(m: &Mesh) -> f64 {
        m.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| m.vertices[i as usize].map(f64::from));
                (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0]))
                    / 6.0
            })
            .sum()
    }

    #[test]
    fn cuboid_is_closed_and_outward() {
        let m = cuboid([0.0, 0.0, 0.0], [2.0, 3.0, 4.0]);
        assert!((signed_volume(&m) - 24.0).abs() < 1e-9);
    }

    #[test]
    fn cylinder_volume_approaches_pi_r2_h() {
        let m = cylinder([1.0, 1.0], 0.5, 0.0, 2.0, 64);
        let exact = std::f64::consts::PI * 0.25 * 2.0;
        let v = signed_volume(&m);
        assert!(v > 0.0 && (v - exact).abs() / exact < 0.01, "{v}");
    }
}
