//! Which layouts name a library model: what keeps a model from being removed
//! or silently replaced (the library itself knows nothing of layouts).

use serde::Serialize;

use super::sql::args;
use super::{Result, Store};

/// Where a model is placed.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct ModelUse {
    /// Facilities of a site's current layout placed with the model, by id
    /// (the library is the fleet's: every site's current layout counts).
    pub current_facilities: Vec<String>,
    /// How many layout versions (the current one included) name the model.
    pub versions: i64,
}

impl ModelUse {
    /// Whether any layout, current or past, names the model.
    pub fn in_history(&self) -> bool {
        self.versions > 0
    }
}

impl Store {
    /// Where the model called `model` is placed, now and in the history, at any site.
    pub fn model_use(&mut self, model: &str) -> Result<ModelUse> {
        self.with_conn(|c| {
            let current_facilities = c.query_texts(
                "SELECT facility FROM placements
                     WHERE model = ?1 AND status != 'dummy'
                       AND version IN (SELECT MAX(version) FROM layout_versions GROUP BY site)
                     ORDER BY facility",
                args![model],
            )?;
            let versions = c
                .query_one(
                    "SELECT COUNT(DISTINCT version) FROM placements WHERE model = ?1 AND status != 'dummy'",
                    args![model],
                )?
                .int(0)?;
            Ok(ModelUse {
                current_facilities,
                versions,
            })
        })
    }
}
