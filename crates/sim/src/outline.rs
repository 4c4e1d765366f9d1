//! A model's floor outline in its own frame, prepared for many trial
//! placements: the layout and rescan generators turn and move it instead of
//! re-projecting the mesh for every draw.

use scan2twin_geom::mesh::Mesh;

use super::footprint::Footprint;
use super::pose::{self, RowMajor4};

/// A model's outline in its own frame, prepared for many trial placements.
#[derive(Debug, Clone)]
pub struct ModelOutline {
    /// Hull of the vertices' xy, model frame.
    pub hull: Footprint,
    /// Centre of the hull's bounds, model frame: this point goes where the draw says.
    pub center: [f64; 2],
    /// Lowest z of the model, so it can rest on the floor.
    pub min_z: f64,
}

impl ModelOutline {
    pub fn of(mesh: &Mesh) -> Option<ModelOutline> {
        let bounds = mesh.bounds()?;
        let hull = Footprint::hull(
            mesh.vertices
                .iter()
                .map(|v| [f64::from(v[0]), f64::from(v[1])])
                .collect(),
        );
        let center = hull.center()?;
        Some(ModelOutline {
            hull,
            center,
            min_z: bounds.min[2],
        })
    }

    /// The pose that turns the model by `yaw_rad` and puts its outline centre at `at`,
    /// resting on the floor; and the outline there.
    pub fn placed(&self, at: [f64; 2], yaw_rad: f64) -> (RowMajor4, Footprint) {
        let (s, c) = yaw_rad.sin_cos();
        let rotated_center = [
            c * self.center[0] - s * self.center[1],
            s * self.center[0] + c * self.center[1],
        ];
        let t = [at[0] - rotated_center[0], at[1] - rotated_center[1]];
        // `+ 0.0` turns the −0.0 of a model already on the floor into 0.0, which files print plainly.
        (
            pose::upright([t[0], t[1], -self.min_z + 0.0], yaw_rad),
            self.hull.transformed(yaw_rad, t),
        )
    }
}
