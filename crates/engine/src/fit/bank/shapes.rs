//! The bank's shape descriptors ([`scan2twin_geom::model::descriptor`]): given
//! by whoever opens the bank (a library bank reads them stored, in one query),
//! or computed here from the source's samples.

use super::ModelBank;
use scan2twin_geom::model::descriptor::ShapeDescriptor;

impl ModelBank {
    /// Computes every entry's descriptor from the source's samples: for
    /// banks over memory (tests); a library bank reads them stored.
    pub fn with_shapes_from_samples(mut self) -> ModelBank {
        self.shapes = self
            .entries
            .iter()
            .map(|e| {
                let s = self.source.samples(&e.name).ok()?;
                Some(ShapeDescriptor::of_points(&s.points, e.min[2]))
            })
            .collect();
        self
    }
}
