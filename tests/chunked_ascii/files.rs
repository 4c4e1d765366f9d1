//! Generated test files: points with colour, intensity, normals, NaNs and
//! far coordinates, written as ascii PLY, PCD (ascii, binary,
//! binary_compressed) and text rows.

#![allow(dead_code)]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use scan2twin::rng::Rng;

/// A point as the generators write it.
pub struct Point {
    pub xyz: [f64; 3],
    pub normal: [f32; 3],
    pub rgb: [u8; 3],
    pub intensity: f32,
}

/// `n` points near `base` (NaN every 97th when `nans`), deterministic.
pub fn points(n: usize, base: [f64; 3], nans: bool, seed: u64) -> Vec<Point> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|i| {
            let mut xyz = [0, 1, 2].map(|k| base[k] + rng.range(-20.0, 20.0));
            if nans && i % 97 == 5 {
                xyz = [f64::NAN; 3];
            }
            let c = rng.range(-1.0, 1.0) as f32;
            Point {
                xyz: xyz.map(|v| (v * 1e4).round() / 1e4),
                normal: [c, (1.0 - c * c).sqrt(), 0.0],
                rgb: [rng.below(256) as u8, rng.below(256) as u8, (i % 256) as u8],
                intensity: rng.below(4096) as f32,
            }
        })
        .collect()
}

/// An ascii PLY of `pts` with two stations (after the vertices when
/// `late_stations`), two faces and, when `lists`, a list among the vertex properties.
pub fn ascii_ply(pts: &[Point], lists: bool, late_stations: bool) -> String {
    let n = pts.len();
    let mut s = format!(
        "ply\nformat ascii 1.0\ncomment generated\nelement vertex {n}\nproperty double x\n\
         property double y\nproperty double z\nproperty float nx\nproperty float ny\nproperty float nz\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\nproperty float intensity\n"
    );
    if lists {
        s.push_str("property list uchar int tags\n");
    }
    let stations = String::from(
        "element station 2\nproperty double x\nproperty double y\nproperty double z\n\
         property uint first\nproperty uint count\n",
    );
    if !late_stations {
        s = s.replacen("element vertex", &format!("{stations}element vertex"), 1);
    }
    s.push_str("element face 2\nproperty list uchar int vertex_indices\n");
    if late_stations {
        s.push_str(&stations);
    }
    s.push_str("end_header\n");
    let station_lines = format!("1.5 2.5 3.5 0 {}\n-4 5 6 {} {}\n", n / 3, n / 3, n - n / 3);
    if !late_stations {
        s.push_str(&station_lines);
    }
    for (i, p) in pts.iter().enumerate() {
        let [x, y, z] = p.xyz;
        let [a, b, c] = p.normal;
        let [r, g, bl] = p.rgb;
        write!(s, "{x} {y} {z} {a} {b} {c} {r} {g} {bl} {}", p.intensity).unwrap();
        if lists {
            write!(s, " {} {}", i % 3, " 9".repeat(i % 3)).unwrap();
        }
        s.push('\n');
    }
    s.push_str("3 0 1 2\n4 0 1 2 3\n");
    if late_stations {
        s.push_str(&station_lines);
    }
    s
}

/// One field of a point as PCD bytes.
type FieldBytes<'a> = dyn Fn(&Point) -> Vec<u8> + 'a;

/// A PCD 0.7 of `pts` (x y z as doubles, normals, packed rgb, intensity) with
/// DATA `data`: ascii, binary or binary_compressed.
pub fn pcd(pts: &[Point], data: &str) -> Vec<u8> {
    let n = pts.len();
    let mut out = format!(
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z normal_x normal_y normal_z rgb intensity\n\
         SIZE 8 8 8 4 4 4 4 4\nTYPE F F F F F F U F\nCOUNT 1 1 1 1 1 1 1 1\nWIDTH {n}\nHEIGHT 1\n\
         VIEWPOINT 1 2 3 0.5 0.5 0.5 0.5\nPOINTS {n}\nDATA {data}\n"
    )
    .into_bytes();
    let rgb = |p: &Point| u32::from_be_bytes([0, p.rgb[0], p.rgb[1], p.rgb[2]]);
    if data == "ascii" {
        for p in pts {
            let [x, y, z] = p.xyz;
            let [a, b, c] = p.normal;
            let line = format!("{x} {y} {z} {a} {b} {c} {} {}\n", rgb(p), p.intensity);
            out.extend_from_slice(line.as_bytes());
        }
        return out;
    }
    // Field-major for binary_compressed, interleaved for binary.
    let fields: [&FieldBytes<'_>; 8] = [
        &|p| p.xyz[0].to_le_bytes().to_vec(),
        &|p| p.xyz[1].to_le_bytes().to_vec(),
        &|p| p.xyz[2].to_le_bytes().to_vec(),
        &|p| p.normal[0].to_le_bytes().to_vec(),
        &|p| p.normal[1].to_le_bytes().to_vec(),
        &|p| p.normal[2].to_le_bytes().to_vec(),
        &|p| rgb(p).to_le_bytes().to_vec(),
        &|p| p.intensity.to_le_bytes().to_vec(),
    ];
    if data == "binary" {
        for p in pts {
            fields.iter().for_each(|f| out.extend(f(p)));
        }
        return out;
    }
    let soa: Vec<u8> = fields.iter().flat_map(|f| pts.iter().flat_map(f)).collect();
    // Valid LZF of literal runs only (32 bytes at most each).
    let lzf: Vec<u8> = soa
        .chunks(32)
        .flat_map(|c| std::iter::once((c.len() - 1) as u8).chain(c.iter().copied()))
        .collect();
    out.extend((lzf.len() as u32).to_le_bytes());
    out.extend((soa.len() as u32).to_le_bytes());
    out.extend(lzf);
    out
}

/// Text rows: `x y z` then what `columns` asks for, with comments and blanks.
pub fn text(pts: &[Point], header: Option<&str>, columns: fn(&Point) -> String) -> String {
    let mut s = String::from("# generated\n\n");
    if let Some(h) = header {
        s.push_str(h);
        s.push('\n');
    }
    for (i, p) in pts.iter().enumerate() {
        let [x, y, z] = p.xyz;
        writeln!(s, "{x} {y} {z} {}", columns(p)).unwrap();
        if i % 500 == 3 {
            s.push_str("// a comment between rows\n\r\n");
        }
    }
    s
}

/// Writes `bytes` to `dir/name`.
pub fn write(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}
