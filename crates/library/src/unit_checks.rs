//! Warnings about a model's unit: a catalogued file imported again with another
//! unit (the stored one stays), and a model whose size says its unit is wrong.
//! They are logged, never errors: the import goes on.

use std::path::Path;

use super::record::ModelRecord;
use super::settings::ImportSettings;

/// Says so when a file already catalogued is imported with another unit than
/// the one stored (the stored one stays; `force` re-reads the file).
pub(crate) fn warn_if_unit_differs(path: &Path, existing: &ModelRecord, settings: &ImportSettings) {
    let Some(unit) = settings.unit else {
        return;
    };
    if (unit.metres() - existing.unit_m).abs() > 1e-9 * existing.unit_m.abs() {
        tracing::warn!(
            "{}: already in the library as {:?} (id {}) with unit {}; unit {} not applied (re-import with --force to read it again)",
            path.display(),
            existing.name,
            existing.id,
            existing.unit,
            unit.as_str()
        );
    }
}

/// The largest extent a model may have before its unit is suspect, metres.
pub const MAX_PLAUSIBLE_EXTENT_M: f64 = 100.0;
/// The smallest largest extent a model may have before its unit is suspect, metres.
pub const MIN_PLAUSIBLE_EXTENT_M: f64 = 0.005;

/// Warns when a model comes out absurdly large or small: a factory object
/// between 5 mm and 100 m across, else its unit is probably wrong.
pub(crate) fn warn_if_implausible_size(path: &Path, extent_m: [f64; 3], unit: &str) {
    let largest_m = extent_m.iter().copied().fold(0.0_f64, f64::max);
    if !largest_m.is_finite() {
        return;
    }
    let hint = if largest_m > MAX_PLAUSIBLE_EXTENT_M {
        "larger than any factory object"
    } else if largest_m < MIN_PLAUSIBLE_EXTENT_M {
        "smaller than any factory object"
    } else {
        return;
    };
    tracing::warn!(
        "{}: the model is {largest_m:.4} m across with unit {unit}, {hint}: the unit is probably wrong (give --unit mm|cm|m|in|ft)",
        path.display()
    );
}
