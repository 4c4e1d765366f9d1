//! The shape descriptor stored per model ([`scan2twin_geom::model::descriptor`]):
//! all of them read in one query, so a registration run over a 1 000-model
//! library ranks candidates without touching any model's samples.

use rusqlite::params;

use super::Library;
use crate::error::Result;
use scan2twin_geom::model::descriptor::{ShapeDescriptor, FORMAT_VERSION};

impl Library {
    /// Every model's stored descriptor by name (retired versions included),
    /// sorted by name; a model without one, or with one of another format or
    /// unreadable, maps to why, so the caller can compute it again.
    pub fn descriptors(
        &self,
    ) -> Result<Vec<(String, std::result::Result<ShapeDescriptor, String>)>> {
        let mut stmt = self
            .conn
            .prepare(
                "SELECT m.name, d.format, d.data FROM models m
                 LEFT JOIN descriptors d ON d.model_id = m.id ORDER BY m.name",
            )
            .map_err(|e| self.sql_err(e))?;
        let rows = stmt
            .query_map([], |r| {
                Ok((
                    r.get::<_, String>(0)?,
                    r.get::<_, Option<u32>>(1)?,
                    r.get::<_, Option<Vec<u8>>>(2)?,
                ))
            })
            .map_err(|e| self.sql_err(e))?;
        let mut out = Vec::new();
        for row in rows {
            let (name, format, data) = row.map_err(|e| self.sql_err(e))?;
            let found = match (format, data) {
                (Some(f), Some(d)) if f == FORMAT_VERSION => ShapeDescriptor::decode(&d),
                (Some(f), Some(_)) => Err(format!(
                    "stored descriptor has format {f}, this build writes {FORMAT_VERSION}"
                )),
                _ => Err("no stored descriptor".to_string()),
            };
            out.push((name, found));
        }
        Ok(out)
    }

    /// Stores (or replaces) model `name`'s descriptor.
    pub fn store_descriptor(&self, name: &str, d: &ShapeDescriptor) -> Result<()> {
        let written = self
            .conn
            .execute(
                "INSERT OR REPLACE INTO descriptors (model_id, format, data)
                 SELECT id, ?2, ?3 FROM models WHERE name = ?1",
                params![name, FORMAT_VERSION, d.encode()],
            )
            .map_err(|e| self.sql_err(e))?;
        self.wrote_for(written, name)
    }
}

#[cfg(test)]
mod tests {
    use crate::{ImportSettings, Library, LibraryParams};
    use scan2twin_geom::model::descriptor::ShapeDescriptor;

    #[test]
    fn import_stores_a_descriptor_that_reads_back_equal_to_a_fresh_one() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("rack.stl");
        scan2twin_geom::mesh::stl_write::write_stl(
            &file,
            &scan2twin_geom::mesh::parametric::rack(),
        )
        .unwrap();
        let mut lib = Library::open_in_memory(LibraryParams::default()).unwrap();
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
