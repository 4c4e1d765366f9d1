//! The shape descriptor stored per model ([`scan2twin_geom::model::descriptor`]):
//! all of them read in one query, so a registration run over a 1 000-model
//! library ranks candidates without touching any model's samples.

use super::Library;
use crate::error::Result;
use crate::sql::args;
use scan2twin_geom::model::descriptor::{ShapeDescriptor, FORMAT_VERSION};

impl Library {
    /// Every model's stored descriptor by name (retired versions included),
    /// sorted by name; a model without one, or with one of another format or
    /// unreadable, maps to why, so the caller can compute it again.
    pub fn descriptors(
        &self,
    ) -> Result<Vec<(String, std::result::Result<ShapeDescriptor, String>)>> {
        let rows = self.read(|c| {
            Ok(c.query(
                "SELECT m.name, d.format, d.data FROM models m
                 LEFT JOIN descriptors d ON d.model_id = m.id ORDER BY m.name",
                &[],
            )?)
        })?;
        let mut out = Vec::with_capacity(rows.len());
        for row in rows {
            let (name, format, data) = (row.text(0)?, row.opt_int(1)?, row.opt_blob(2)?);
            let found = match (format, data) {
                (Some(f), Some(d)) if f == i64::from(FORMAT_VERSION) => ShapeDescriptor::decode(&d),
                (Some(f), Some(_)) => Err(format!(
                    "stored descriptor has format {f}, this build writes {FORMAT_VERSION}"
                )),
                _ => Err("no stored descriptor".to_string()),
            };
            out.push((name, found));
        }
        Ok(out)
    }

    /// Stores (or replaces) model `name`'s descriptor (a cache: the library's
    /// version stays).
    pub fn store_descriptor(&self, name: &str, d: &ShapeDescriptor) -> Result<()> {
        let written = self.write(|c| {
            let Some(id) = c.query_opt("SELECT id FROM models WHERE name = ?1", args![name])? else {
                return Ok(0);
            };
            Ok(c.execute(
                "INSERT INTO descriptors (model_id, format, data) VALUES (?1, ?2, ?3)
                 ON CONFLICT (model_id) DO UPDATE SET format = excluded.format, data = excluded.data",
                args![id.int(0)?, FORMAT_VERSION, d.encode()],
            )?)
        })?;
        self.wrote_for(written, name)
    }
}

#[cfg(test)]
mod tests {
    use crate::testing::both::{on_both, Db};

    on_both!(import_stores_a_descriptor_that_reads_back_equal_to_a_fresh_one);

    use crate::{ImportSettings, LibraryParams};
    use scan2twin_geom::model::descriptor::ShapeDescriptor;

    fn import_stores_a_descriptor_that_reads_back_equal_to_a_fresh_one(db: &Db) {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("rack.stl");
        scan2twin_geom::mesh::stl_write::write_stl(
            &file,
            &scan2twin_geom::mesh::parametric::rack(),
        )
        .unwrap();
        let mut lib = db.open(LibraryParams::default());
        for o in lib.import(&[file], &ImportSettings::default(), |_| {}) {
            o.result.unwrap();
        }
        let stored = lib.descriptors().unwrap();
        assert_eq!(stored.len(), 1);
        let (name, d) = &stored[0];
        let d = d.clone().unwrap();
        let spacing = lib.sample_spacings_m(name.as_str()).unwrap()[0];
        let samples = lib.samples(name.as_str(), spacing).unwrap();
        let min_z = lib.get(name.as_str()).unwrap().bounds.min[2];
        assert_eq!(d, ShapeDescriptor::of_points(&samples.points, min_z));
        // Replaced, not duplicated; an unknown model is refused.
        lib.store_descriptor(name, &d).unwrap();
        assert_eq!(lib.descriptors().unwrap().len(), 1);
        assert!(lib.store_descriptor("nothing", &d).is_err());
    }
}
