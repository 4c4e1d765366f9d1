//! The upright rigid motion (a turn about the vertical, then a shift) that best
//! takes one set of points onto another: what settling an alignment fits to the
//! footprint corners of facilities, once for the whole scan ([`super::settle`])
//! and once per neighbourhood ([`super::local`]).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use scan2twin_geom::layout::Pose;

/// The upright rigid motion (yaw about z, then x, y, z) taking points `a` onto
/// `b` in the least-squares sense (2-D Kabsch; height by the mean difference).
pub fn fit_upright(a: &[[f64; 3]], b: &[[f64; 3]]) -> Pose {
    fit_upright_weighted(a, b, &vec![1.0; a.len()])
}

/// [`fit_upright`] with a weight per pair of points (non-negative; all zero
/// gives the identity).
pub fn fit_upright_weighted(a: &[[f64; 3]], b: &[[f64; 3]], w: &[f64]) -> Pose {
    let total: f64 = w.iter().sum();
    if total <= 0.0 {
        return Pose(Isometry3::identity());
    }
    let mean = |v: &[[f64; 3]]| {
        let s = v.iter().zip(w).fold([0.0; 3], |s, (p, wi)| {
            [s[0] + wi * p[0], s[1] + wi * p[1], s[2] + wi * p[2]]
        });
        s.map(|x| x / total)
    };
    let (ma, mb) = (mean(a), mean(b));
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for ((p, q), wi) in a.iter().zip(b).zip(w) {
        let (ax, ay) = (p[0] - ma[0], p[1] - ma[1]);
        let (bx, by) = (q[0] - mb[0], q[1] - mb[1]);
        sxx += wi * (ax * bx + ay * by);
        sxy += wi * (ax * by - ay * bx);
    }
    let yaw = sxy.atan2(sxx);
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    let ra = rot * Vector3::from(ma);
    let t = Vector3::from(mb) - ra;
    Pose(Isometry3::from_parts(Translation3::from(t), rot))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_upright_fit_recovers_a_motion() {
        let truth = Pose::from_xyz_yaw([0.3, -0.2, 0.01], 1.5);
        let a: Vec<[f64; 3]> = (0..8)
            .map(|i| [i as f64 * 3.0, (i % 3) as f64 * 2.0, 0.0])
            .collect();
        let b: Vec<[f64; 3]> = a.iter().map(|p| truth.apply(*p)).collect();
        let got = fit_upright(&a, &b);
        assert!(got.translation_to(&truth) < 1e-9 && got.rotation_to_deg(&truth) < 1e-9);
    }

    #[test]
    fn weights_choose_whose_motion_counts() {
        let (near, far) = (
            Pose::from_xyz_yaw([0.05, 0.0, 0.0], 0.2),
            Pose::from_xyz_yaw([-0.3, 0.4, 0.0], -3.0),
        );
        let a: Vec<[f64; 3]> = (0..8).map(|i| [i as f64, (i % 2) as f64, 0.0]).collect();
        let b: Vec<[f64; 3]> = a
            .iter()
            .enumerate()
            .map(|(i, p)| if i < 4 { near.apply(*p) } else { far.apply(*p) })
            .collect();
        let w: Vec<f64> = (0..8).map(|i| if i < 4 { 1.0 } else { 0.0 }).collect();
        let got = fit_upright_weighted(&a, &b, &w);
        assert!(got.translation_to(&near) < 1e-9 && got.rotation_to_deg(&near) < 1e-9);
        assert_eq!(
            fit_upright_weighted(&a, &b, &[0.0; 8]),
            Pose(Isometry3::identity())
        );
    }
}
