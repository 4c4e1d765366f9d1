//! Rigid poses as the scene files write them: `world_from_model`, 4×4, row-major.
//!
//! The simulator keeps poses exactly as given (so a scene file round-trips byte
//! for byte) and only converts to nalgebra where it composes new ones (layout,
//! rescan). Nothing here knows about meshes or scenes.

use nalgebra::{Matrix3, Matrix4, Vector3};

/// A 4×4 transform, row-major, as in every scan2twin JSON file.
pub type RowMajor4 = [[f64; 4]; 4];

/// The identity pose.
pub const IDENTITY: RowMajor4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// Why a matrix is not a rigid pose, or `None` when it is one: the layout's
/// own check ([`Pose::parse_rows`](scan2twin_geom::layout::Pose::parse_rows)), so scene
/// files and layout files accept the same matrices.
pub fn rigid_problem(m: &RowMajor4) -> Option<String> {
    scan2twin_geom::layout::Pose::parse_rows(m).err()
}

/// The upper-left 3×3 block.
pub fn rotation(m: &RowMajor4) -> Matrix3<f64> {
    Matrix3::new(
        m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2],
    )
}

/// The translation column.
pub fn translation(m: &RowMajor4) -> [f64; 3] {
    [m[0][3], m[1][3], m[2][3]]
}

/// Applies the pose to a point.
pub fn apply(m: &RowMajor4, p: [f64; 3]) -> [f64; 3] {
    let mut out = [0.0; 3];
    for (i, o) in out.iter_mut().enumerate() {
        *o = m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2] + m[i][3];
    }
    out
}

pub fn to_matrix(m: &RowMajor4) -> Matrix4<f64> {
    Matrix4::from_fn(|i, j| m[i][j])
}

pub fn from_matrix(m: &Matrix4<f64>) -> RowMajor4 {
    let mut out = [[0.0; 4]; 4];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            // Exact zeros instead of 6e-17 residue keep files readable and `-0.0` out of them.
            let x = m[(i, j)];
            *v = if x.abs() < 1e-15 { 0.0 } else { x };
        }
    }
    out[3] = [0.0, 0.0, 0.0, 1.0];
    out
}

/// An upright pose: turn by `yaw_rad` about z, then move to `t`.
pub fn upright(t: [f64; 3], yaw_rad: f64) -> RowMajor4 {
    let (s, c) = yaw_rad.sin_cos();
    [
        [c, -s, 0.0, t[0]],
        [s, c, 0.0, t[1]],
        [0.0, 0.0, 1.0, t[2]],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

/// `world_from_model` turned by `yaw_rad` about the vertical axis through `pivot` (world xy).
pub fn turned_about(world_from_model: &RowMajor4, pivot: [f64; 2], yaw_rad: f64) -> RowMajor4 {
    let to_origin = upright([-pivot[0], -pivot[1], 0.0], 0.0);
    let back = upright([pivot[0], pivot[1], 0.0], yaw_rad);
    from_matrix(&(to_matrix(&back) * to_matrix(&to_origin) * to_matrix(world_from_model)))
}

/// `world_from_model` moved by `d` in world coordinates.
pub fn translated(world_from_model: &RowMajor4, d: [f64; 3]) -> RowMajor4 {
    let mut out = *world_from_model;
    for k in 0..3 {
        out[k][3] += d[k];
    }
    out
}

/// Heading of the model's x axis in the world xy plane, degrees in (−180, 180].
pub fn yaw_deg(m: &RowMajor4) -> f64 {
    m[1][0].atan2(m[0][0]).to_degrees()
}

/// The angle of the rotation that takes pose `a` to pose `b`, degrees in [0, 180].
pub fn rotation_between_deg(a: &RowMajor4, b: &RowMajor4) -> f64 {
    let r = rotation(b) * rotation(a).transpose();
    // trace = 1 + 2 cos θ; clamp against rounding just outside [−1, 1].
    let cos = ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
    cos.acos().to_degrees()
}

/// How far the model origin moved from pose `a` to pose `b`, metres.
pub fn translation_between_m(a: &RowMajor4, b: &RowMajor4) -> f64 {
    let (ta, tb) = (translation(a), translation(b));
    (Vector3::from(tb) - Vector3::from(ta)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn upright_pose_is_rigid_and_reports_its_yaw() {
        let m = upright([1.0, 2.0, 0.5], 30f64.to_radians());
        assert!(rigid_problem(&m).is_none());
        assert!((yaw_deg(&m) - 30.0).abs() < 1e-12);
        assert!((rotation_between_deg(&IDENTITY, &m) - 30.0).abs() < 1e-9);
    }

    #[test]
    fn scale_and_bad_last_row_are_not_rigid() {
        let mut m = IDENTITY;
        m[0][0] = 2.0;
        assert!(rigid_problem(&m).is_some());
        let mut m = IDENTITY;
        m[3][0] = 1.0;
        assert!(rigid_problem(&m).is_some());
    }

    #[test]
    fn turning_about_a_pivot_keeps_the_pivot() {
        let m = upright([3.0, 4.0, 0.0], 0.2);
        let pivot_model = [0.5, -0.25, 0.0];
        let pivot_world = apply(&m, pivot_model);
        let turned = turned_about(&m, [pivot_world[0], pivot_world[1]], 0.7);
        let after = apply(&turned, pivot_model);
        for k in 0..3 {
            assert!((after[k] - pivot_world[k]).abs() < 1e-12);
        }
        assert!((rotation_between_deg(&m, &turned) - 0.7f64.to_degrees()).abs() < 1e-9);
    }
}
