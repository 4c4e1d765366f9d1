//! What stands in a resolved scene besides the hall: the placed models (each
//! optionally scanned as a variant of itself) and the transients of a rescan
//! (people, carts), which are scanned but are no facilities.
//!
//! This module owns these records and their geometry on the floor
//! (footprints, bounds); the scene file and its validation live in `scene`.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use scan2twin_geom::mesh::Mesh;

use super::footprint::Footprint;
use super::pose::{self, RowMajor4};
use super::variant::ScanVariant;

/// A model placed in the scene, its mesh in the model frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacedModel {
    pub facility: String,
    pub model: String,
    /// The model's mesh, as the library holds it.
    pub mesh: Arc<Mesh>,
    pub world_from_model: RowMajor4,
    /// When the scanner sees a variant of the model (an approximate CAD model
    /// in the library), the variant; `None` scans `mesh` itself.
    pub variant: Option<Variant>,
}

/// The mesh really scanned in place of a model, and how it was made.
#[derive(Debug, Clone, PartialEq)]
pub struct Variant {
    pub spec: ScanVariant,
    pub mesh: Arc<Mesh>,
}

impl PlacedModel {
    /// A model scanned as it is.
    pub fn new(
        facility: impl Into<String>,
        model: impl Into<String>,
        mesh: Arc<Mesh>,
        world_from_model: RowMajor4,
    ) -> PlacedModel {
        PlacedModel {
            facility: facility.into(),
            model: model.into(),
            mesh,
            world_from_model,
            variant: None,
        }
    }

    /// This placement scanned as `spec`'s variant of its model.
    pub fn with_variant(mut self, spec: ScanVariant) -> Result<PlacedModel, String> {
        let mesh = Arc::new(spec.apply(&self.mesh)?);
        self.variant = Some(Variant { spec, mesh });
        Ok(self)
    }

    /// The mesh the scanner sees: the variant's, else the model's.
    pub fn scanned_mesh(&self) -> &Arc<Mesh> {
        self.variant.as_ref().map_or(&self.mesh, |v| &v.mesh)
    }

    /// The floor outline at its pose: of the model and of its variant together
    /// (what stands there and what the library model would cover).
    pub fn footprint(&self) -> Footprint {
        self.footprint_at(&self.world_from_model)
    }

    /// [`Self::footprint`] were it placed at `world_from_model`.
    pub fn footprint_at(&self, world_from_model: &RowMajor4) -> Footprint {
        let model = Footprint::of_mesh(&self.mesh, world_from_model);
        match &self.variant {
            None => model,
            Some(v) => {
                let mut corners = model.corners;
                corners.extend(Footprint::of_mesh(&v.mesh, world_from_model).corners);
                Footprint::hull(corners)
            }
        }
    }

    /// World-space bounds `(min, max)` of the placed mesh (with its variant's).
    pub fn world_bounds(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let variant = self.variant.iter().flat_map(|v| &v.mesh.vertices);
        for v in self.mesh.vertices.iter().chain(variant) {
            let w = pose::apply(&self.world_from_model, v.map(f64::from));
            for k in 0..3 {
                lo[k] = lo[k].min(w[k]);
                hi[k] = hi[k].max(w[k]);
            }
        }
        (lo, hi)
    }
}

/// What kind of passer-by a transient is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TransientKind {
    /// A person standing or walking, 1.6–1.9 m tall.
    Person,
    /// A cart or a pallet stack, 0.6–1.2 m.
    Cart,
}

/// Something in a rescan that is gone by the next one: scanned, never a facility.
#[derive(Debug, Clone, PartialEq)]
pub struct Transient {
    pub kind: TransientKind,
    pub mesh: Arc<Mesh>,
    pub world_from_model: RowMajor4,
}

impl Transient {
    /// World-space bounds `(min, max)`.
    pub fn world_bounds(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for v in &self.mesh.vertices {
            let w = pose::apply(&self.world_from_model, v.map(f64::from));
            for k in 0..3 {
                lo[k] = lo[k].min(w[k]);
                hi[k] = hi[k].max(w[k]);
            }
        }
        (lo, hi)
    }
}
