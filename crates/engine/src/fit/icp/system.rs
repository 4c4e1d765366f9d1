//! The Gauss–Newton system of one ICP iteration: built in parallel over
//! chunks of the source at the current pose ([`linearise`]) and solved in the
//! free coordinates ([`solve`]).

use nalgebra::{Isometry3, Matrix3, Matrix4, Matrix6, Vector3, Vector6};
use rayon::prelude::*;

use super::{Dof, IcpParams, Method, CHUNK};
use crate::fit::prepared::PreparedCloud;

/// Per-chunk sums of the Gauss–Newton system.
#[derive(Clone, Copy)]
pub(super) struct Sums {
    h: Matrix6<f64>,
    b: Vector6<f64>,
    pub(super) count: usize,
}

impl Sums {
    fn zero() -> Self {
        Sums {
            h: Matrix6::zeros(),
            b: Vector6::zeros(),
            count: 0,
        }
    }
    fn add(mut self, o: &Sums) -> Self {
        self.h += o.h;
        self.b += o.b;
        self.count += o.count;
        self
    }
}

pub(super) fn to_v(p: &[f32; 3]) -> Vector3<f64> {
    Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Builds the linear system at `pose`.
pub(super) fn linearise(
    source: &PreparedCloud,
    target: &PreparedCloud,
    pose: &Isometry3<f64>,
    p: &IcpParams,
) -> Sums {
    let rot = pose.rotation.to_rotation_matrix().into_inner();
    let t = pose.translation.vector;
    let max_d = p.max_distance_m as f32;
    let eps = p.gicp_epsilon;
    let partial: Vec<Sums> = source
        .points
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut s = Sums::zero();
            for (k, sp) in chunk.iter().enumerate() {
                let i = c * CHUNK + k;
                let q = rot * to_v(sp) + t;
                let qf = [q.x as f32, q.y as f32, q.z as f32];
                let Some(nb) = target.tree.nearest_within(&qf, max_d) else {
                    continue;
                };
                let y = to_v(&target.points[nb.index]);
                let d = y - q;
                let w = p.kernel.weight(d.norm(), p.max_distance_m);
                let nt = to_v(&target.normals[nb.index]);
                match p.method {
                    Method::PointToPlane => {
                        // r = nᵀ(q − y), J = [(q × n)ᵀ, nᵀ]
                        let r = -nt.dot(&d);
                        let qxn = q.cross(&nt);
                        let j = Vector6::new(qxn.x, qxn.y, qxn.z, nt.x, nt.y, nt.z);
                        s.h += w * j * j.transpose();
                        s.b += w * r * j;
                    }
                    Method::Gicp => {
                        // r = y − q; dr/dξ = [[q]×, −I]; M = (C_y + R C_p Rᵀ)⁻¹
                        let ns = rot * to_v(&source.normals[i]);
                        let c = Matrix3::identity() * 2.0
                            - (1.0 - eps) * (nt * nt.transpose() + ns * ns.transpose());
                        let Some(m) = c.try_inverse() else { continue };
                        let qx = skew(&q);
                        let mut j = nalgebra::Matrix3x6::<f64>::zeros();
                        j.fixed_view_mut::<3, 3>(0, 0).copy_from(&qx);
                        j.fixed_view_mut::<3, 3>(0, 3)
                            .copy_from(&(-Matrix3::identity()));
                        let jt_m = j.transpose() * m;
                        s.h += w * jt_m * j;
                        s.b += w * jt_m * d;
                    }
                }
                s.count += 1;
            }
            s
        })
        .collect();
    partial.iter().fold(Sums::zero(), |a, b| a.add(b))
}

/// Solves H δ = −b in the free coordinates; `None` when singular.
pub(super) fn solve(sums: &Sums, dof: Dof) -> Option<Vector6<f64>> {
    match dof {
        Dof::Six => {
            let h = sums.h + Matrix6::identity() * 1e-9 * sums.h.trace().max(1e-12);
            let x = h.cholesky()?.solve(&(-sums.b));
            x.iter().all(|v| v.is_finite()).then_some(x)
        }
        Dof::Four => {
            let idx = [2usize, 3, 4, 5];
            let h4 = nalgebra::Matrix4::from_fn(|r, c| sums.h[(idx[r], idx[c])]);
            let b4 = nalgebra::Vector4::from_fn(|r, _| sums.b[idx[r]]);
            let h4 = h4 + Matrix4::identity() * 1e-9 * h4.trace().max(1e-12);
            let x4 = h4.cholesky()?.solve(&(-b4));
            let x = Vector6::new(0.0, 0.0, x4[0], x4[1], x4[2], x4[3]);
            x.iter().all(|v| v.is_finite()).then_some(x)
        }
    }
}
