//! A catalogued model's geometry, read again from its file with the unit and up
//! axis it was imported with (for the simulator, exports and viewers; registration
//! uses the stored samples instead).

use scan2twin_geom::mesh::{read_model, ImportOptions, ModelShape};

use super::{ModelRecord, Result};

/// Reads the model's file and applies the record's unit and up axis.
pub fn read_shape(record: &ModelRecord) -> Result<ModelShape> {
    let file = read_model(
        &record.path,
        &ImportOptions {
            unit: None,
            up: Some(record.up),
        },
    )?;
    let scale = if file.unit_m > 0.0 {
        record.unit_m / file.unit_m
    } else {
        1.0
    };
    let mut shape = file.shape;
    if (scale - 1.0).abs() > 1e-12 {
        match &mut shape {
            ModelShape::Mesh(m) => m.map_vertices(|p| p.map(|c| c * scale)),
            ModelShape::Points(c) => {
                for p in &mut c.points {
                    *p = p.map(|v| (v as f64 * scale) as f32);
                }
            }
        }
    }
    Ok(shape)
}
