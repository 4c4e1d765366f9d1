//! The text formats' part of `read_formats`: peak memory and time of
//! `io::read_chunks` against `io::read_cloud` on large generated ascii PLY,
//! PCD (ascii and binary) and `.xyz` files, each measured in a fresh child
//! process so one reader's memory does not hide the next one's.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use scan2twin::io;

/// The kinds `READ_BENCH_FORMATS` may name for this part.
pub(crate) const ASCII_KINDS: [&str; 4] = ["ply_ascii", "pcd_ascii", "pcd_binary", "text"];

/// Writes (or reuses) one file per kind of `millions` M points and prints a table.
pub(crate) fn bench(dir: &Path, millions: usize, kinds: &[&str]) {
    println!(
        "\n| format | points | MB | read_chunks s | read_chunks peak RSS MB | read_cloud s | read_cloud peak RSS MB |"
    );
    println!("|---|---|---|---|---|---|---|");
    for kind in kinds {
        let path = write_file(dir, millions, kind);
        let size_mb = std::fs::metadata(&path).map_or(0.0, |m| m.len() as f64 / 1e6);
        let (chunks_s, chunks_mb, points) = run_probe("chunks", &path);
        let (whole_s, whole_mb, _) = run_probe("whole", &path);
        println!(
            "| {kind} | {points} | {size_mb:.0} | {chunks_s:.2} | {chunks_mb:.0} | {whole_s:.2} | {whole_mb:.0} |"
        );
    }
}

/// The child's side: reads `path` one way, prints "secs peak_rss_kib points".
pub(crate) fn probe(how: &str, path: &Path) {
    let start = Instant::now();
    let points = match how {
        "chunks" => {
            let mut n = 0usize;
            io::read_chunks(path, 0, &mut |chunk| {
                n += chunk.points.len();
                Ok(())
            })
            .unwrap();
            n
        }
        _ => io::read_cloud(path).unwrap().cloud.len(),
    };
    let secs = start.elapsed().as_secs_f64();
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let peak_kib: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .unwrap_or(0);
    println!("{secs} {peak_kib} {points}");
}

fn run_probe(how: &str, path: &Path) -> (f64, f64, u64) {
    let out = Command::new(std::env::current_exe().unwrap())
        .args(["--probe", how])
        .arg(path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Vec<f64> = text
        .split_whitespace()
        .filter_map(|s| s.parse().ok())
        .collect();
    (v[0], v[1] / 1024.0, v[2] as u64)
}

/// One generated hall in the format `kind`: x y z as float, r g b as bytes,
/// intensity as float (PCD packs the colour into one `rgb` field).
fn write_file(dir: &Path, millions: usize, kind: &str) -> PathBuf {
    let ext = match kind {
        "ply_ascii" => "ply",
        "text" => "xyz",
        _ => "pcd",
    };
    let path = dir.join(format!("hall_{millions}m_{kind}.{ext}"));
    if path.exists() {
        return path;
    }
    let t = Instant::now();
    let n = millions * 1_000_000;
    let cloud = super::simulated_hall(n, 7);
    let mut out = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    match kind {
        "ply_ascii" => write!(
            out,
            "ply\nformat ascii 1.0\nelement vertex {n}\nproperty float x\nproperty float y\n\
             property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
             property float intensity\nend_header\n"
        ),
        "text" => Ok(()),
        _ => write!(
            out,
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb intensity\nSIZE 4 4 4 4 4\nTYPE F F F U F\n\
             COUNT 1 1 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {}\n",
            if kind == "pcd_binary" { "binary" } else { "ascii" }
        ),
    }
    .unwrap();
    for (i, p) in cloud.points.iter().enumerate() {
        let grey = (i * 37 % 256) as u32;
        let intensity = (i % 4096) as f32;
        match kind {
            "pcd_binary" => {
                for v in p {
                    out.write_all(&v.to_le_bytes()).unwrap();
                }
                out.write_all(&(grey * 0x10101).to_le_bytes()).unwrap();
                out.write_all(&intensity.to_le_bytes()).unwrap();
            }
            "pcd_ascii" => writeln!(
                out,
                "{} {} {} {} {intensity}",
                p[0],
                p[1],
                p[2],
                grey * 0x10101
            )
            .unwrap(),
            _ => writeln!(
                out,
                "{} {} {} {grey} {grey} {grey} {intensity}",
                p[0], p[1], p[2]
            )
            .unwrap(),
        }
    }
    out.flush().unwrap();
    eprintln!(
        "wrote {} in {:.1} s",
        path.display(),
        t.elapsed().as_secs_f64()
    );
    path
}
