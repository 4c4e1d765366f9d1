//! The floor plan as PNG: the SVG of [`super::svg`] rendered with resvg.
//!
//! Labels need a font: the system's fonts are loaded once per process (the
//! plan asks for DejaVu Sans, then Arial, Helvetica, any sans-serif). Without
//! any font the picture is still written, without its labels, and a warning
//! says so (Debian: `apt-get install fonts-dejavu-core`).

use std::sync::{Arc, OnceLock};

use resvg::{tiny_skia, usvg};

use super::{svg, Error, ExportFile, Format, Prepared};

/// The PNG of a prepared layout.
pub fn write(prepared: &Prepared<'_>, stem: &str) -> Result<ExportFile, Error> {
    Ok(ExportFile {
        name: format!("{stem}.png"),
        media_type: "image/png",
        bytes: rasterise(&svg::document(prepared))?,
    })
}

fn fonts() -> Arc<usvg::fontdb::Database> {
    static FONTS: OnceLock<Arc<usvg::fontdb::Database>> = OnceLock::new();
    FONTS
        .get_or_init(|| {
            let mut db = usvg::fontdb::Database::new();
            db.load_system_fonts();
            if db.is_empty() {
                tracing::warn!("no system fonts found: PNG floor plans are written without labels (install fonts-dejavu-core)");
            }
            Arc::new(db)
        })
        .clone()
}

/// Renders an SVG document to PNG bytes at its own size.
pub fn rasterise(svg_text: &str) -> Result<Vec<u8>, Error> {
    let fail = |detail: String| Error::Write {
        format: Format::Png,
        detail,
    };
    let options = usvg::Options {
        font_family: "DejaVu Sans".into(),
        fontdb: fonts(),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg_text, &options)
        .map_err(|e| fail(format!("the floor plan SVG does not parse: {e}")))?;
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height()).ok_or_else(|| {
        fail(format!(
            "cannot allocate a {}×{} picture",
            size.width(),
            size.height()
        ))
    })?;
    resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| fail(e.to_string()))
}
