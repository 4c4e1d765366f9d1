//! The last scan as the workbench measures it: read through the same ingest
//! as [`crate::Twin::process`] (so a box holds the points registration saw)
//! and carried into the site frame with the layout's `site_from_scan`, where
//! the layout's poses are.

use std::path::Path;

use scan2twin_engine::align::into_site;
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::ingest::{ingest, IngestParams};
use scan2twin_geom::layout::{Layout, Pose};

use super::super::Error;

/// The scan at `path` in the site frame of `layout` (which was made from it).
pub fn scan_in_site(
    path: &Path,
    layout: &Layout,
    params: &IngestParams,
) -> Result<PointCloud, Error> {
    let mut cloud = ingest(path, params, None)?.cloud;
    if cloud.is_empty() {
        return Err(Error::NoPoints(path.to_path_buf()));
    }
    if let Some(rows) = &layout.site_from_scan {
        into_site(&mut cloud, &Pose::from_rows(rows));
    }
    Ok(cloud)
}
