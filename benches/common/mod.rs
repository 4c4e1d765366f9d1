//! What the benchmarks share: where the sample data lives and the model library
//! they all build (every machine-like STL of ../shared/data/models).
#![allow(dead_code)]

use std::path::PathBuf;

use scan2twin::library::Library;

/// `../shared/data` beside the crate, or `$SCAN2TWIN_DATA`.
pub fn data() -> PathBuf {
    std::env::var_os("SCAN2TWIN_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"))
}

/// The machine-like model files: the STLs of ariac, aws_warehouse and gazebo (the
/// converted twins of the DAE files, in metres) and the two assembled KUKA arms,
/// not the loose link parts. Sorted, so every run imports them in one order.
pub fn model_files() -> Vec<PathBuf> {
    let mut files = Vec::new();
    for dir in [
        "models/ariac",
        "models/aws_warehouse",
        "models/gazebo",
        "models/robots",
    ] {
        let Ok(entries) = std::fs::read_dir(data().join(dir)) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.extension().and_then(|x| x.to_str()) == Some("stl") {
                files.push(p);
            }
        }
    }
    files.sort();
    files
}

/// A model's finest stored samples (model frame), for ADD-S.
pub fn samples_of(lib: &Library, name: &str) -> Option<Vec<[f32; 3]>> {
    let s = lib.sample_spacings_m(name).ok()?;
    lib.samples(name, *s.first()?).ok().map(|s| s.points)
}
