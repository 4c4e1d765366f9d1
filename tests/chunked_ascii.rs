//! Issue 14: ascii PLY, PCD (ascii, binary, binary_compressed) and text read
//! in chunks give exactly what the whole-file reader gives — same points,
//! origin, attributes, stations, format, fields and record count — for chunk
//! sizes of 1, a few non-divisors and the default, on generated files with
//! colour, intensity, normals, NaN points and far coordinates, and on every
//! PLY, PCD and text file under tests/data; malformed files give the same
//! errors, naming the file, the line and the problem.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
#[path = "chunked_ascii/compare.rs"]
mod compare;
#[path = "chunked_ascii/files.rs"]
mod files;

use std::path::{Path, PathBuf};

use compare::{agree, assert_same, read_in_chunks, CHUNKS};
use files::{ascii_ply, pcd, points, text, write, Point};
use scan2twin::io;

#[test]
fn ascii_ply_in_chunks_is_the_whole_file_read() {
    let dir = tempfile::tempdir().unwrap();
    let near = points(3001, [0.0; 3], true, 1);
    let far = points(70_001, [512_345.0, 5_403_210.0, 310.0], true, 2);
    for (name, pts, lists, late) in [
        ("near.ply", &near, false, false),
        ("lists_late_stations.ply", &near, true, true),
        ("far.ply", &far, false, true),
    ] {
        let f = assert_same(&write(dir.path(), name, ascii_ply(pts, lists, late)));
        assert_eq!(f.records, pts.len() as u64);
        let finite: Vec<&Point> = pts.iter().filter(|p| p.xyz[0].is_finite()).collect();
        assert_eq!(f.cloud.len(), finite.len());
        let w = f.cloud.world(finite.len() - 1);
        let last = finite[finite.len() - 1].xyz;
        assert!(
            (0..3).all(|k| (w[k] - last[k]).abs() < 1e-3),
            "{w:?} vs {last:?}"
        );
        assert_eq!(f.cloud.sensor_origins.len(), 2);
        assert!(
            f.cloud.colors.is_some() && f.cloud.normals.is_some() && f.cloud.intensity.is_some()
        );
    }
}

#[test]
fn pcd_in_chunks_is_the_whole_file_read() {
    let dir = tempfile::tempdir().unwrap();
    let pts = points(70_001, [512_345.0, 5_403_210.0, 310.0], true, 3);
    for data in ["ascii", "binary", "binary_compressed"] {
        let path = write(dir.path(), &format!("{data}.pcd"), pcd(&pts, data));
        assert_eq!(io::chunks::expected_points(&path), Some(70_001));
        let f = assert_same(&path);
        assert_eq!(f.format, format!("PCD 0.7 {data}"));
        let finite = pts.iter().filter(|p| p.xyz[0].is_finite()).count();
        assert_eq!((f.records, f.cloud.len()), (70_001, finite));
        assert_eq!(f.cloud.sensor_origins.len(), 1);
        assert_eq!(f.cloud.sensor_origins[0].points, 0..finite);
        let c = f.cloud.colors.as_ref().unwrap();
        assert_eq!(c[0], pts[0].rgb, "{data}: packed colour");
        assert_eq!(f.cloud.intensity.as_ref().unwrap()[1], pts[1].intensity);
    }
}

/// A text file case: name, points, header line, extra columns.
type TextCase<'a> = (&'a str, &'a [Point], Option<&'a str>, fn(&Point) -> String);

#[test]
fn text_in_chunks_is_the_whole_file_read() {
    let dir = tempfile::tempdir().unwrap();
    let pts = points(70_001, [0.0; 3], true, 4);
    let far = points(3_001, [512_345.0, 5_403_210.0, 310.0], false, 5);
    let rgbi = |p: &Point| format!("{} {} {} {}", p.rgb[0], p.rgb[1], p.rgb[2], p.intensity);
    let normals = |p: &Point| format!("{} {} {}", p.normal[0], p.normal[1], p.normal[2]);
    let nine = |p: &Point| format!("{} {} {} {}", p.rgb[0], p.rgb[1], p.rgb[2], normals_of(p));
    let cases: [TextCase; 6] = [
        ("rgbi.xyz", &pts, None, rgbi),
        ("normals.txt", &pts, None, normals),
        ("nine.asc", &far, None, nine),
        (
            "named.csv",
            &far,
            Some("X;Y;Z;Red;Green;Blue;Intensity"),
            rgbi,
        ),
        ("plain.xyz", &far, None, |_| String::new()),
        ("scan.pts", &far, Some("3001"), |p| {
            format!("{} 1 2 3", p.intensity)
        }),
    ];
    for (name, pts, header, columns) in cases {
        let path = write(dir.path(), name, text(pts, header, columns));
        let estimate = io::chunks::expected_points(&path).unwrap();
        let n = pts.len() as f64;
        assert!(
            (estimate as f64 - n).abs() < 0.1 * n,
            "{name}: estimate {estimate} for {n}"
        );
        let f = assert_same(&path);
        assert_eq!(f.records, pts.len() as u64, "{name}");
    }
    let f = io::read_cloud(&dir.path().join("rgbi.xyz")).unwrap();
    assert_eq!(
        f.fields,
        ["x", "y", "z", "red", "green", "blue", "intensity"]
    );
    let nine = io::read_cloud(&dir.path().join("nine.asc")).unwrap();
    assert!(nine.cloud.colors.is_some() && nine.cloud.normals.is_some());
    let pts_file = io::read_cloud(&dir.path().join("scan.pts")).unwrap();
    assert_eq!(pts_file.cloud.colors.as_ref().unwrap()[0], [1, 2, 3]);
}

fn normals_of(p: &Point) -> String {
    format!("{} {} {}", p.normal[0], p.normal[1], p.normal[2])
}

#[test]
fn a_colour_column_that_leaves_0_to_255_late_in_the_file_is_still_seen() {
    // The positional rule looks at whole columns: a value of 300 in row 70 000
    // makes the three columns normals, not colour, in chunks as in the whole file.
    let dir = tempfile::tempdir().unwrap();
    let pts = points(70_001, [0.0; 3], false, 6);
    let mut rows = text(&pts, None, |p| {
        format!("{} {} {}", p.rgb[0], p.rgb[1], p.rgb[2])
    });
    rows.push_str("1 2 3 300 0 0\n");
    let path = write(dir.path(), "late.xyz", rows);
    let f = assert_same(&path);
    assert!(f.cloud.colors.is_none() && f.cloud.normals.is_some());
}

/// Every file under `dir` (recursively) whose extension is one of `exts`.
fn files_under(dir: &Path, exts: &[&str]) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for path in entries.map(|e| e.unwrap().path()) {
            if path.is_dir() {
                todo.push(path);
            } else if path
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| exts.contains(&e.to_ascii_lowercase().as_str()))
            {
                found.push(path);
            }
        }
    }
    found.sort();
    found
}

#[test]
fn every_real_ply_pcd_and_text_file_reads_the_same_in_chunks() {
    let data = common::data("scans");
    if !data.exists() {
        eprintln!("{} missing: no real files to read", data.display());
        return;
    }
    // Point clouds: every one must read, whole and in chunks alike.
    let clouds = files_under(&data, &["ply", "pcd"]);
    assert!(
        clouds.len() >= 20,
        "only {} PLY/PCD files under {}",
        clouds.len(),
        data.display()
    );
    for path in &clouds {
        let f = assert_same(path);
        assert!(!f.cloud.is_empty(), "{}", path.display());
        if path.extension().is_some_and(|e| e == "pcd") {
            assert_eq!(io::chunks::expected_points(path), Some(f.records));
        }
    }
    // Text files (READMEs, a 4 × 4 transform): whatever the whole-file reader
    // makes of them, the chunked one makes the same, error or cloud.
    let texts = files_under(&data, &["txt", "xyz", "csv", "asc", "pts"]);
    assert!(!texts.is_empty(), "no text file under {}", data.display());
    let as_clouds = texts.iter().filter(|p| agree(p).is_ok()).count();
    eprintln!(
        "{} PLY/PCD files and {} text files ({as_clouds} read as clouds) agree at chunk sizes {CHUNKS:?}",
        clouds.len(),
        texts.len()
    );
}

/// `text` with line `line_no` (1-based) replaced by `edit` of it.
fn edit_line(text: &str, line_no: usize, edit: impl Fn(&str) -> String) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    lines[line_no - 1] = edit(&lines[line_no - 1]);
    lines.join("\n") + "\n"
}

/// The line of `text` (1-based) that starts with `prefix`.
fn line_starting(text: &str, prefix: &str) -> usize {
    1 + text.lines().position(|l| l.starts_with(prefix)).unwrap()
}

/// `line` with its second value replaced by `value`.
fn second_value(line: &str, value: &str) -> String {
    let mut v: Vec<&str> = line.split(' ').collect();
    v[1] = value;
    v.join(" ")
}

#[test]
fn malformed_files_fail_the_same_way_in_chunks() {
    let dir = tempfile::tempdir().unwrap();
    let pts = points(200, [0.0; 3], false, 7);
    let ply = ascii_ply(&pts, false, false);
    let pcd_ascii = String::from_utf8(pcd(&pts, "ascii")).unwrap();
    let pcd_binary = pcd(&pts, "binary");
    let xyz = text(&pts, None, |p| format!("{}", p.intensity));
    // Vertex 100 of the PLY: after the header and the two station lines.
    let ply_v100 = line_starting(&ply, "end_header") + 3 + 100;
    // Point 100 of the PCD: after its 11 header lines.
    let pcd_p100 = 12 + 100;
    let xyz_rows = xyz.lines().count();
    let cases: Vec<(&str, Vec<u8>, Vec<String>)> = vec![
        (
            "bad_value.ply",
            edit_line(&ply, ply_v100, |l| second_value(l, "2.5e")).into_bytes(),
            vec![
                format!("line {ply_v100}:"),
                "'vertex' record 100 property 'y'".into(),
                "'2.5e' is not a valid".into(),
            ],
        ),
        (
            "bad_station.ply",
            ply.replacen("\n1.5 2.5", "\n1.5 oops", 1).into_bytes(),
            vec![format!("line {}:", ply_v100 - 102), "'oops' is not".into()],
        ),
        (
            "short.ply",
            ply.as_bytes()[..ply.len() - 40].to_vec(),
            vec!["file ends in element".into()],
        ),
        (
            "short_in_vertices.ply",
            ply.lines()
                .take(ply_v100)
                .collect::<Vec<_>>()
                .join("\n")
                .into_bytes(),
            vec![
                format!("line {ply_v100}:"),
                "file ends in element 'vertex' record 101 of 200".into(),
            ],
        ),
        (
            "face_index.ply",
            ply.replace("3 0 1 2\n", "3 0 1 999\n").into_bytes(),
            vec!["out of range".into()],
        ),
        (
            "station_range.ply",
            ply.replacen("-4 5 6 66 134", "-4 5 6 66 135", 1)
                .into_bytes(),
            vec!["station 1".into()],
        ),
        (
            "no_header_end.ply",
            b"ply\nformat ascii 1.0\nelement vertex 1\n".to_vec(),
            vec!["end_header".into()],
        ),
        (
            "bad_value.pcd",
            edit_line(&pcd_ascii, 12, |l| format!("x{l}")).into_bytes(),
            vec![
                "line 12:".into(),
                "point 0 field 'x'".into(),
                "is not a valid".into(),
            ],
        ),
        (
            "bad_value_later.pcd",
            edit_line(&pcd_ascii, pcd_p100, |l| second_value(l, "--1")).into_bytes(),
            vec![
                format!("line {pcd_p100}:"),
                "point 100 field 'y'".into(),
                "'--1'".into(),
            ],
        ),
        (
            "short_ascii.pcd",
            pcd_ascii.as_bytes()[..pcd_ascii.len() - 30].to_vec(),
            vec![
                format!("line {}:", 11 + 200),
                "file ends at point 199 of 200 (POINTS)".into(),
            ],
        ),
        (
            "short_binary.pcd",
            pcd_binary[..pcd_binary.len() - 3].to_vec(),
            vec!["only".into()],
        ),
        (
            "bad_data.pcd",
            pcd_ascii.replace("DATA ascii", "DATA zip").into_bytes(),
            vec!["unknown DATA".into()],
        ),
        (
            "ragged.xyz",
            format!("{xyz}1 2\n").into_bytes(),
            vec![
                format!("line {}:", xyz_rows + 1),
                "expected 4 values, found 2".into(),
            ],
        ),
        (
            "cut_row.xyz",
            format!("{xyz}1.5 2.5 3.5").into_bytes(),
            vec![
                format!("line {}:", xyz_rows + 1),
                "expected 4 values, found 3".into(),
            ],
        ),
        (
            "not_a_number.xyz",
            format!("{xyz}1 2 x 4\n").into_bytes(),
            vec![
                format!("line {} column 3:", xyz_rows + 1),
                "'x' is not a number".into(),
            ],
        ),
        (
            "comments_only.xyz",
            b"# nothing\n\n".to_vec(),
            vec!["no data rows".into()],
        ),
        (
            "one_long_line.xyz",
            vec![b'7'; (1 << 20) + 10],
            vec!["line 1 is longer than".into()],
        ),
    ];
    for (name, bytes, expect) in cases {
        let path = write(dir.path(), name, bytes);
        let whole = io::read_cloud(&path).expect_err(name).to_string();
        assert!(
            whole.starts_with(&path.display().to_string()),
            "{name}: {whole}"
        );
        for e in &expect {
            assert!(whole.contains(e.as_str()), "{name}: '{e}' not in: {whole}");
        }
        for chunk_points in CHUNKS {
            let chunked = read_in_chunks(&path, chunk_points).expect_err(name);
            assert_eq!(whole, chunked, "{name} at chunk size {chunk_points}");
        }
    }
}
