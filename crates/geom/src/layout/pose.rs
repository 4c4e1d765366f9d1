//! Rigid poses as written in every output: a row-major 4×4 `world_from_model`.

use nalgebra::{Isometry3, Matrix3, Matrix4, Rotation3, Translation3, UnitQuaternion, Vector3};

/// A rigid transform (rotation + translation), metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose(pub Isometry3<f64>);

impl Pose {
    pub fn identity() -> Self {
        Pose(Isometry3::identity())
    }

    /// An upright pose: a turn of `yaw_deg` about z, then a translation.
    pub fn from_xyz_yaw(t: [f64; 3], yaw_deg: f64) -> Self {
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_deg.to_radians());
        Pose(Isometry3::from_parts(
            Translation3::new(t[0], t[1], t[2]),
            rot,
        ))
    }

    /// Reads a row-major 4×4 that must be a rigid transform: a rotation (within
    /// 1e-3, so a few typed decimals pass) with a translation and `0 0 0 1` below.
    /// A reflection, a scale or a shear is refused with what is wrong.
    pub fn parse_rows(rows: &[[f64; 4]; 4]) -> Result<Self, String> {
        if rows.iter().flatten().any(|v| !v.is_finite()) {
            return Err("the matrix holds a value that is not a finite number".into());
        }
        if rows[3] != [0.0, 0.0, 0.0, 1.0] {
            return Err(format!(
                "the last row must be [0, 0, 0, 1], not {:?}",
                rows[3]
            ));
        }
        let m = Matrix3::new(
            rows[0][0], rows[0][1], rows[0][2], rows[1][0], rows[1][1], rows[1][2], rows[2][0],
            rows[2][1], rows[2][2],
        );
        let off = (m.transpose() * m - Matrix3::identity()).abs().max();
        if off > 1e-3 {
            return Err(format!("the rotation part is not orthonormal (RᵀR differs from I by {off:.4}): a scale or shear is not a pose"));
        }
        if m.determinant() < 0.0 {
            return Err(
                "the rotation part is a reflection (determinant −1), not a rotation".into(),
            );
        }
        Ok(Pose::from_rows(rows))
    }

    /// Reads a row-major 4×4. The rotation part is re-orthonormalised, so a
    /// matrix typed with a few decimals still gives a proper rotation.
    pub fn from_rows(rows: &[[f64; 4]; 4]) -> Self {
        let m = Matrix3::new(
            rows[0][0], rows[0][1], rows[0][2], rows[1][0], rows[1][1], rows[1][2], rows[2][0],
            rows[2][1], rows[2][2],
        );
        let rot = Rotation3::from_matrix(&m);
        let t = Translation3::new(rows[0][3], rows[1][3], rows[2][3]);
        Pose(Isometry3::from_parts(
            t,
            UnitQuaternion::from_rotation_matrix(&rot),
        ))
    }

    pub fn from_matrix(m: &Matrix4<f64>) -> Self {
        let mut rows = [[0.0; 4]; 4];
        for (r, row) in rows.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = m[(r, c)];
            }
        }
        Pose::from_rows(&rows)
    }

    /// Row-major 4×4, with values that are zero within 1e-12 written as exact zeros.
    pub fn to_rows(&self) -> [[f64; 4]; 4] {
        let m = self.0.to_homogeneous();
        let mut rows = [[0.0; 4]; 4];
        for (r, row) in rows.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                let x = m[(r, c)];
                *v = if x.abs() < 1e-12 { 0.0 } else { x };
            }
        }
        rows
    }

    pub fn translation(&self) -> [f64; 3] {
        let t = self.0.translation.vector;
        [t.x, t.y, t.z]
    }

    /// Rotation about z in degrees, (−180, 180]: the heading of the model's x axis.
    pub fn yaw_deg(&self) -> f64 {
        let r = self.0.rotation.to_rotation_matrix();
        r[(1, 0)].atan2(r[(0, 0)]).to_degrees()
    }

    /// Applies the pose to a point.
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let q = self
            .0
            .transform_point(&nalgebra::Point3::new(p[0], p[1], p[2]));
        [q.x, q.y, q.z]
    }

    pub fn inverse(&self) -> Pose {
        Pose(self.0.inverse())
    }

    /// `self ∘ other`.
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose(self.0 * other.0)
    }

    /// Distance between the translations, metres.
    pub fn translation_to(&self, other: &Pose) -> f64 {
        (self.0.translation.vector - other.0.translation.vector).norm()
    }

    /// Angle of the relative rotation, degrees in [0, 180].
    pub fn rotation_to_deg(&self, other: &Pose) -> f64 {
        self.0.rotation.angle_to(&other.0.rotation).to_degrees()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_and_yaw() {
        let p = Pose::from_xyz_yaw([1.0, 2.0, 0.5], 30.0);
        let q = Pose::from_rows(&p.to_rows());
        assert!(p.translation_to(&q) < 1e-12);
        assert!(p.rotation_to_deg(&q) < 1e-9);
        assert!((q.yaw_deg() - 30.0).abs() < 1e-9);
        assert!((Pose::from_xyz_yaw([0.0; 3], -170.0).yaw_deg() + 170.0).abs() < 1e-9);
    }

    #[test]
    fn relative_rotation_and_translation() {
        let a = Pose::from_xyz_yaw([0.0, 0.0, 0.0], 10.0);
        let b = Pose::from_xyz_yaw([3.0, 4.0, 0.0], 25.0);
        assert!((a.translation_to(&b) - 5.0).abs() < 1e-12);
        assert!((a.rotation_to_deg(&b) - 15.0).abs() < 1e-9);
    }
}
