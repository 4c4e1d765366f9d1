//! One scan written as the containers a plant delivers: a merged PLY (no
//! station origins), an E57 with one posed scan per station (scan2twin's
//! writer), LAS 1.2 and LAZ (the `las` crate, 1 mm scale). The rescan bench
//! reads them back through the daemon's ingest.

use std::path::{Path, PathBuf};

use scan2twin::cloud::PointCloud;

/// The four files of `cloud` in `dir` as `stem.ply`, `.e57`, `.las`, `.laz`.
pub fn write_all(dir: &Path, stem: &str, cloud: &PointCloud) -> Vec<(&'static str, PathBuf)> {
    let path = |ext: &str| dir.join(format!("{stem}.{ext}"));
    let mut merged = cloud.clone();
    merged.sensor_origins.clear();
    scan2twin::io::ply::write(&path("ply"), &merged).expect("write ply");
    scan2twin::io::e57::write(&path("e57"), cloud).expect("write e57");
    write_las(&path("las"), cloud, false);
    write_las(&path("laz"), cloud, true);
    ["ply", "e57", "las", "laz"]
        .into_iter()
        .map(|ext| (ext, path(ext)))
        .collect()
}

/// LAS 1.2 point format 0 (or its LAZ) at 1 mm scale, as a scanner's export.
pub fn write_las(path: &Path, cloud: &PointCloud, compressed: bool) {
    let mut builder = las::Builder::from((1, 2));
    builder.point_format = las::point::Format::new(0).expect("format 0");
    builder.point_format.is_compressed = compressed;
    let t = las::Transform {
        scale: 0.001,
        offset: 0.0,
    };
    builder.transforms = las::Vector { x: t, y: t, z: t };
    let header = builder.into_header().expect("las header");
    let mut writer = las::Writer::from_path(path, header).expect("las writer");
    for p in &cloud.points {
        writer
            .write_point(las::Point {
                x: cloud.origin[0] + f64::from(p[0]),
                y: cloud.origin[1] + f64::from(p[1]),
                z: cloud.origin[2] + f64::from(p[2]),
                return_number: 1,
                number_of_returns: 1,
                ..Default::default()
            })
            .expect("las point");
    }
    writer.close().expect("las close");
}
