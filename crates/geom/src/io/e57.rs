//! ASTM E57 reader and writer, via the `e57` crate.
//!
//! This module owns the mapping between E57's model — a file holds any number of
//! *scans* (`data3D` entries), each with its own pose and its points in the scanner's
//! local frame — and scan2twin's single [`PointCloud`](crate::cloud::PointCloud) with
//! one [`SensorOrigin`](crate::cloud::SensorOrigin) per scan. [`read`] merges every
//! scan into world coordinates; [`write`] splits a cloud back into one scan per
//! station. Images, and attributes scan2twin has no use for (row/column index, time
//! stamps, return index), are left in the file and not read.
//!
//! Every page read checks the page CRC: a corrupt page is an error, never
//! silently wrong points.

mod color;
mod decode;
mod paged;
mod reader;
mod stream;
mod writer;

pub(crate) use reader::claimed_points;
pub use reader::{read, read_chunks};
pub use writer::write;

/// A rigid transform as E57 stores it: unit quaternion plus translation.
/// `world_from_sensor` here, like every pose in scan2twin.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pose {
    /// Row-major 3×3 rotation.
    rotation: [[f64; 3]; 3],
    translation: [f64; 3],
}

impl Pose {
    const IDENTITY: Pose = Pose {
        rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        translation: [0.0; 3],
    };

    /// From an E57 pose. The quaternion is normalised first: writers round it to a
    /// few digits, and a slightly off-unit quaternion would scale the scan.
    /// `None` if it is zero or not finite (no rotation can be recovered).
    fn from_e57(t: &e57::Transform) -> Option<Pose> {
        let q = &t.rotation;
        let norm = (q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z).sqrt();
        if !norm.is_finite() || norm < 1e-12 {
            return None;
        }
        let (w, x, y, z) = (q.w / norm, q.x / norm, q.y / norm, q.z / norm);
        let rotation = [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - w * z),
                2.0 * (x * z + w * y),
            ],
            [
                2.0 * (x * y + w * z),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - w * x),
            ],
            [
                2.0 * (x * z - w * y),
                2.0 * (y * z + w * x),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ];
        let translation = [t.translation.x, t.translation.y, t.translation.z];
        translation.iter().all(|v| v.is_finite()).then_some(Pose {
            rotation,
            translation,
        })
    }

    /// From a row-major 4×4 `world_from_sensor`; `None` unless its upper-left 3×3 is a
    /// proper rotation (orthonormal, determinant +1) and the last row is `0 0 0 1`,
    /// because an E57 pose cannot hold scale, shear or a mirror.
    fn from_matrix(m: &[[f64; 4]; 4]) -> Option<Pose> {
        const TOLERANCE: f64 = 1e-6;
        let rotation = [0, 1, 2].map(|r| [m[r][0], m[r][1], m[r][2]]);
        let translation = [m[0][3], m[1][3], m[2][3]];
        for i in 0..3 {
            for j in 0..3 {
                let dot: f64 = (0..3).map(|k| rotation[k][i] * rotation[k][j]).sum();
                let expected = if i == j { 1.0 } else { 0.0 };
                let error = (dot - expected).abs();
                if error.is_nan() || error >= TOLERANCE {
                    return None;
                }
            }
        }
        let [a, b, c] = rotation;
        let det = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0]);
        let last_row_ok = m[3] == [0.0, 0.0, 0.0, 1.0];
        (det > 0.0 && last_row_ok && translation.iter().all(|v| v.is_finite())).then_some(Pose {
            rotation,
            translation,
        })
    }

    fn translation_only(translation: [f64; 3]) -> Pose {
        Pose {
            translation,
            ..Pose::IDENTITY
        }
    }

    fn to_matrix(self) -> [[f64; 4]; 4] {
        let r = self.rotation;
        let t = self.translation;
        [
            [r[0][0], r[0][1], r[0][2], t[0]],
            [r[1][0], r[1][1], r[1][2], t[1]],
            [r[2][0], r[2][1], r[2][2], t[2]],
            [0.0, 0.0, 0.0, 1.0],
        ]
    }

    /// The unit quaternion of the rotation (Shepperd's method: branch on the largest
    /// diagonal term so the square root never nears zero).
    fn to_e57(self) -> e57::Transform {
        let r = self.rotation;
        let trace = r[0][0] + r[1][1] + r[2][2];
        let (w, x, y, z) = if trace > 0.0 {
            let s = (trace + 1.0).sqrt() * 2.0;
            (
                0.25 * s,
                (r[2][1] - r[1][2]) / s,
                (r[0][2] - r[2][0]) / s,
                (r[1][0] - r[0][1]) / s,
            )
        } else if r[0][0] > r[1][1] && r[0][0] > r[2][2] {
            let s = (1.0 + r[0][0] - r[1][1] - r[2][2]).sqrt() * 2.0;
            (
                (r[2][1] - r[1][2]) / s,
                0.25 * s,
                (r[0][1] + r[1][0]) / s,
                (r[0][2] + r[2][0]) / s,
            )
        } else if r[1][1] > r[2][2] {
            let s = (1.0 + r[1][1] - r[0][0] - r[2][2]).sqrt() * 2.0;
            (
                (r[0][2] - r[2][0]) / s,
                (r[0][1] + r[1][0]) / s,
                0.25 * s,
                (r[1][2] + r[2][1]) / s,
            )
        } else {
            let s = (1.0 + r[2][2] - r[0][0] - r[1][1]).sqrt() * 2.0;
            (
                (r[1][0] - r[0][1]) / s,
                (r[0][2] + r[2][0]) / s,
                (r[1][2] + r[2][1]) / s,
                0.25 * s,
            )
        };
        // q and -q are the same rotation; keep w ≥ 0 so output is canonical.
        let sign = if w < 0.0 { -1.0 } else { 1.0 };
        e57::Transform {
            rotation: e57::Quaternion {
                w: sign * w,
                x: sign * x,
                y: sign * y,
                z: sign * z,
            },
            translation: e57::Translation {
                x: self.translation[0],
                y: self.translation[1],
                z: self.translation[2],
            },
        }
    }

    /// `world = R · sensor + t`.
    fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + self.translation[i])
    }

    /// `R · v` (directions such as normals).
    fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        [0, 1, 2].map(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
    }

    /// `sensor = Rᵀ · (world − t)`.
    fn apply_inverse(&self, p: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        let d = [0, 1, 2].map(|i| p[i] - self.translation[i]);
        [0, 1, 2].map(|i| r[0][i] * d[0] + r[1][i] * d[1] + r[2][i] * d[2])
    }

    /// `Rᵀ · v`.
    fn rotate_inverse(&self, v: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        [0, 1, 2].map(|i| r[0][i] * v[0] + r[1][i] * v[1] + r[2][i] * v[2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() < 1e-9)
    }

    #[test]
    fn quaternion_round_trip_for_rotations_in_every_branch() {
        // Yaw 30°, a 180° turn about x (trace −1, x branch), about y, about z.
        let c = 30f64.to_radians().cos();
        let s = 30f64.to_radians().sin();
        let rotations = [
            [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
            [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
            [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]],
            [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]],
        ];
        for rotation in rotations {
            let pose = Pose {
                rotation,
                translation: [1.0, -2.0, 3.5],
            };
            let back = Pose::from_e57(&pose.to_e57()).expect("valid quaternion");
            for i in 0..3 {
                assert!(
                    close(back.rotation[i], pose.rotation[i]),
                    "{rotation:?} → {back:?}"
                );
            }
            let p = [0.3, -4.0, 2.0];
            assert!(close(pose.apply_inverse(pose.apply(p)), p));
            assert!(close(pose.rotate_inverse(pose.rotate(p)), p));
            assert_eq!(Pose::from_matrix(&pose.to_matrix()), Some(pose));
        }
    }

    #[test]
    fn non_rigid_matrices_are_not_poses() {
        let mut scaled = Pose::IDENTITY.to_matrix();
        scaled[0][0] = 2.0;
        assert_eq!(Pose::from_matrix(&scaled), None);
        let mut mirrored = Pose::IDENTITY.to_matrix();
        mirrored[2][2] = -1.0;
        assert_eq!(Pose::from_matrix(&mirrored), None);
    }
}
