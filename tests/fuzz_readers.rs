//! Mutation fuzzing of every reader: every valid sample file in tests/data is
//! bit-flipped, truncated and has its header numbers edited thousands of times in
//! all; no reader may panic or hang. Errors are fine, they are what bad input gets.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use scan2twin::io::read_cloud;
use scan2twin::mesh::{read_model, ImportOptions};
use scan2twin::rng::Rng;

/// Files bigger than this get fewer mutations, so the suite stays quick.
const SMALL_FILE_BYTES: u64 = 300_000;
/// Mutations per small file; large files get a tenth.
const MUTATIONS_PER_FILE: usize = 120;
/// A single read of a mutated file taking longer than this counts as a hang.
const HANG_SECS: u64 = 20;

const MODEL_EXTENSIONS: [&str; 7] = ["stl", "obj", "gltf", "glb", "step", "stp", "dae"];
const SCAN_EXTENSIONS: [&str; 9] = [
    "ply", "pcd", "xyz", "pts", "txt", "csv", "las", "laz", "e57",
];

fn sample_files() -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![common::data("scans"), common::data("models")];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if extension(&path).is_some_and(|e| {
                MODEL_EXTENSIONS.contains(&e.as_str()) || SCAN_EXTENSIONS.contains(&e.as_str())
            }) {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

fn extension(path: &Path) -> Option<String> {
    Some(path.extension()?.to_str()?.to_ascii_lowercase())
}

/// One mutation of `bytes`, chosen by `rng`.
fn mutate(bytes: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut out = bytes.to_vec();
    match rng.below(5) {
        // Flip a few bits anywhere.
        0 => {
            for _ in 0..1 + rng.below(8) {
                let i = rng.below(out.len());
                out[i] ^= 1 << rng.below(8);
            }
        }
        // Truncate.
        1 => out.truncate(rng.below(out.len())),
        // Edit a number in the header: replace a digit run with a huge or odd value.
        2 => {
            let head = out.len().min(4096);
            let starts: Vec<usize> = (0..head)
                .filter(|&i| out[i].is_ascii_digit() && (i == 0 || !out[i - 1].is_ascii_digit()))
                .collect();
            if let Some(&s) = starts.get(rng.below(starts.len().max(1))) {
                let e = (s..out.len())
                    .find(|&i| !out[i].is_ascii_digit())
                    .unwrap_or(out.len());
                let replacement: &[u8] = match rng.below(5) {
                    0 => b"1000000000000",
                    1 => b"0",
                    2 => b"-1",
                    3 => b"4294967295",
                    _ => b"nan",
                };
                out.splice(s..e, replacement.iter().copied());
            }
        }
        // Overwrite a binary word near the start with an extreme value (lying counts and offsets).
        3 => {
            let head = out.len().min(512);
            if head >= 8 {
                let i = rng.below(head - 7);
                let v: u64 = if rng.below(2) == 0 {
                    u64::MAX
                } else {
                    0x7FFF_FFFF
                };
                out[i..i + 8].copy_from_slice(&v.to_le_bytes());
            }
        }
        // Splice random garbage into the middle.
        _ => {
            let i = rng.below(out.len());
            let n = 1 + rng.below(64);
            let garbage: Vec<u8> = (0..n).map(|_| rng.next_u64() as u8).collect();
            out.splice(i..i, garbage);
        }
    }
    out
}

/// Reads `path` the way scan2twin would, on a watchdog thread.
/// Returns Err with a description on panic or hang.
fn read_guarded(path: PathBuf, as_model: bool) -> Result<(), String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            if as_model {
                let _ = read_model(&path, &ImportOptions::default());
            } else {
                let _ = read_cloud(&path);
            }
        }));
        let _ = tx.send(outcome.is_ok());
    });
    match rx.recv_timeout(Duration::from_secs(HANG_SECS)) {
        Ok(true) => Ok(()),
        Ok(false) => Err("panicked".into()),
        Err(_) => Err(format!("did not finish within {HANG_SECS} s")),
    }
}

#[test]
fn mutated_sample_files_never_panic_or_hang() {
    let files = sample_files();
    assert!(
        files.len() > 40,
        "expected the sample data beside the crate, found {} files",
        files.len()
    );
    let scratch = std::env::temp_dir().join(format!("scan2twin-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).expect("scratch dir");
    let mut failures = Vec::new();
    let mut runs = 0usize;
    for (file_index, file) in files.iter().enumerate() {
        let bytes = std::fs::read(file).expect("sample file readable");
        if bytes.is_empty() {
            continue;
        }
        let ext = extension(file).unwrap_or_default();
        let as_model = MODEL_EXTENSIONS.contains(&ext.as_str());
        let count = if (bytes.len() as u64) <= SMALL_FILE_BYTES {
            MUTATIONS_PER_FILE
        } else {
            MUTATIONS_PER_FILE / 10
        };
        // STEP meshing is slow per read; fewer mutations keep the suite quick.
        let count = if ext == "step" || ext == "stp" {
            count / 4
        } else {
            count
        };
        for m in 0..count {
            let mut rng = Rng::derive(0x5EED, (file_index * 100_000 + m) as u64);
            let mutated = mutate(&bytes, &mut rng);
            let target = scratch.join(format!("m{file_index}_{m}.{ext}"));
            std::fs::write(&target, &mutated).expect("write mutated file");
            runs += 1;
            if let Err(what) = read_guarded(target.clone(), as_model) {
                failures.push(format!(
                    "{} mutation {m}: {what} (kept at {})",
                    file.display(),
                    target.display()
                ));
                continue;
            }
            let _ = std::fs::remove_file(&target);
        }
    }
    eprintln!("fuzzed {runs} mutated files from {} samples", files.len());
    assert!(runs >= 2000, "only {runs} mutations ran");
    assert!(
        failures.is_empty(),
        "{} mutated files broke a reader:\n{}",
        failures.len(),
        failures.join("\n")
    );
    let _ = std::fs::remove_dir_all(&scratch);
}
